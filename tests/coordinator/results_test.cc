#include "coordinator/analysis/results.h"

#include <algorithm>
#include <sstream>

#include <gtest/gtest.h>

#include "sim/base/error.h"
#include "sim/base/rng.h"

namespace tom::coord {
namespace {

using nlohmann::json;

json descriptor() {
  return json{{"kind", "train"},
              {"train_dataset", "d5"},
              {"test_datasets", {"t1"}},
              {"training", json::object()},
              {"arch", "bel"},
              {"lr", 0.0005},
              {"maps", 25},
              {"seed", 7},
              {"min_history", 2},
              {"agent", 250},
              {"rollout", "toward-sample"},
              {"augment", true},
              {"milestones", json::array({30, 60})},
              {"data", {{"path", "x"}}}};
}

json train_run() {
  return json{{"epochs_run", 3},
              {"best_epoch", 2},
              {"best_val_target_accuracy", 0.41},
              {"history", json::array({{{"epoch", 2}, {"val_target_accuracy", 0.41}, {"loss", 1.2}},
                                       {{"epoch", 1}, {"val_target_accuracy", 0.30}},
                                       {{"epoch", 3}, {"val_target_accuracy", 0.39}}})}};
}

json metrics() {
  return json{{"conditions",
               {{"global", {{"target_accuracy", 0.375}, {"samples", 3000}, {"skipped", 0}}},
                {"hidden", {{"target_accuracy", 0.5}, {"samples", 120}, {"skipped", 4}}},
                {"aligned-3-unseen", {{"target_accuracy", 0.0}, {"samples", 0}, {"skipped", 9}}},
                {"agent-25", {{"target_accuracy", 0.3125}, {"samples", 800}, {"skipped", 0}}}}},
              {"next_action_accuracy", 0.27},
              {"next_position_accuracy", 0.33},
              {"belief_kl", nullptr}};
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const tom::InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

TEST(Results, RecordFromJsonKeepsEveryScalarAxisExceptSeed) {
  const RunRecord r = record_from_json("job-1", descriptor(), train_run(), metrics());
  EXPECT_EQ(r.job_id, "job-1");
  EXPECT_EQ(r.arch, "bel");
  EXPECT_DOUBLE_EQ(r.lr, 0.0005);
  EXPECT_EQ(r.maps, 25);
  EXPECT_EQ(r.seed, 7);
  const std::map<std::string, std::string> want = {
      {"agent", "250"},       {"arch", "bel"},      {"augment", "true"},          {"lr", "0.0005"},
      {"maps", "25"},         {"min_history", "2"}, {"rollout", "toward-sample"}, {"kind", "train"},
      {"train_dataset", "d5"}};
  EXPECT_EQ(r.params, want);  // no seed, no array, no object
  EXPECT_EQ(r.epochs_run, 3);
  EXPECT_DOUBLE_EQ(r.val_accuracy, 0.41);
  EXPECT_EQ(r.val_curve, (std::vector<double>{0.30, 0.41, 0.39}));  // sorted by epoch
}

TEST(Results, RecordFromJsonDropsTheAccuracyOfAConditionWithoutSamples) {
  const RunRecord r = record_from_json("job-1", descriptor(), train_run(), metrics());
  EXPECT_EQ(r.accuracy.size(), 3u);
  EXPECT_DOUBLE_EQ(r.accuracy.at("global"), 0.375);
  EXPECT_DOUBLE_EQ(r.accuracy.at("agent-25"), 0.3125);
  EXPECT_EQ(r.accuracy.count("aligned-3-unseen"), 0u);
  EXPECT_EQ(r.samples.at("aligned-3-unseen"), 0);
  EXPECT_EQ(r.samples.at("hidden"), 120);
  EXPECT_DOUBLE_EQ(r.extras.at("next_action_accuracy"), 0.27);
  EXPECT_EQ(r.extras.count("belief_kl"), 0u);  // null: not measured (nobel)
}

TEST(Results, RecordFromJsonNamesTheJobAndPathOfABadField) {
  json d = descriptor();
  d.erase("arch");
  EXPECT_EQ(error_of([&] { record_from_json("j9", d, train_run(), metrics()); }),
            "job j9: descriptor.arch: missing");
  d = descriptor();
  d["arch"] = "transformer";
  EXPECT_NE(error_of([&] {
              record_from_json("j9", d, train_run(), metrics());
            }).find("expected \"bel\" or \"nobel\""),
            std::string::npos);
  json m = metrics();
  m["conditions"]["global"]["target_accuracy"] = 37.5;  // percent, not a share
  EXPECT_NE(error_of([&] {
              record_from_json("j9", descriptor(), train_run(), m);
            }).find("job j9: metrics.conditions.global.target_accuracy: accuracy 37.5"),
            std::string::npos);
  json t = train_run();
  t["history"][1].erase("val_target_accuracy");
  EXPECT_EQ(error_of([&] { record_from_json("j9", descriptor(), t, metrics()); }),
            "job j9: train_run.history[1].val_target_accuracy: missing");
  d = descriptor();
  d["maps"] = 2.5;
  EXPECT_EQ(error_of([&] { record_from_json("j9", d, train_run(), metrics()); }),
            "job j9: descriptor.maps: expected an integer");
}

TEST(Results, ConditionsSortInPaperOrder) {
  std::vector<std::string> names = {
      "agent-25",  "zeta",   "aligned-1-seen",     "neglected-2-seen", "hidden",
      "agent-250", "global", "neglected-1-unseen", "neglected-1-seen", "agent-150"};
  std::sort(names.begin(), names.end(), condition_less);
  const std::vector<std::string> want = {
      "global",         "hidden",    "neglected-1-seen", "neglected-1-unseen", "neglected-2-seen",
      "aligned-1-seen", "agent-250", "agent-150",        "agent-25",           "zeta"};
  EXPECT_EQ(names, want);
}

// Records with awkward values: shortest round-trip doubles, a comma and a quote.
std::vector<RunRecord> synthetic(uint64_t seed) {
  tom::sim::Rng rng(seed);
  std::vector<RunRecord> out;
  for (int i = 0; i < 6; ++i) {
    RunRecord r;
    r.job_id = "run-" + std::to_string(i);
    r.arch = i % 2 ? "nobel" : "bel";
    r.lr = i < 3 ? 0.00015 : 1.0 / 3000.0;
    r.maps = 5 * (i + 1);
    r.seed = i;
    r.params = {{"arch", r.arch},
                {"lr", format_double(r.lr)},
                {"maps", std::to_string(r.maps)},
                {"note", i == 2 ? "a, \"quoted\" value" : "plain"}};
    r.epochs_run = 10 + i;
    r.val_accuracy = rng.uniform();
    for (const char* c : {"global", "hidden", "agent-50"})
      if (!(i == 4 && std::string(c) == "hidden")) {
        r.accuracy[c] = rng.uniform();
        r.samples[c] = rng.range(0, 5000);
      }
    for (int e = 0; e < i; ++e) r.val_curve.push_back(rng.uniform());
    if (i != 1) r.extras["next_action_accuracy"] = rng.uniform();
    out.push_back(r);
  }
  return out;
}

void expect_same(const RunRecord& a, const RunRecord& b) {
  EXPECT_EQ(a.job_id, b.job_id);
  EXPECT_EQ(a.params, b.params);
  EXPECT_EQ(a.arch, b.arch);
  EXPECT_EQ(a.lr, b.lr);  // bit for bit
  EXPECT_EQ(a.maps, b.maps);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.epochs_run, b.epochs_run);
  EXPECT_EQ(a.val_accuracy, b.val_accuracy);
  EXPECT_EQ(a.accuracy, b.accuracy);
  EXPECT_EQ(a.samples, b.samples);
  EXPECT_EQ(a.bound, b.bound);
  EXPECT_EQ(a.bound_history, b.bound_history);
  EXPECT_EQ(a.val_curve, b.val_curve);
  EXPECT_EQ(a.extras, b.extras);
}

TEST(Results, CsvRoundTripGivesTheSameRecordsBitForBit) {
  const std::vector<RunRecord> recs = synthetic(11);
  std::stringstream io;
  write_results_csv(recs, io);
  const std::vector<RunRecord> back = read_results_csv(io, "mem.csv");
  ASSERT_EQ(back.size(), recs.size());
  for (size_t i = 0; i < recs.size(); ++i) expect_same(recs[i], back[i]);
}

TEST(Results, CsvColumnsComeInAStableDocumentedOrder) {
  std::ostringstream out;
  write_results_csv(synthetic(3), out);
  const std::string header = out.str().substr(0, out.str().find('\n'));
  EXPECT_EQ(header,
            "job_id,arch,maps,lr,note,seed,epochs_run,val_accuracy,accuracy:global,"
            "samples:global,bound:global,bound_history:global,ceiling:global,accuracy:hidden,"
            "samples:hidden,bound:hidden,bound_history:hidden,ceiling:hidden,accuracy:agent-50,"
            "samples:agent-50,bound:agent-50,bound_history:agent-50,ceiling:agent-50,"
            "next_action_accuracy,next_position_accuracy,belief_kl,val_curve");
  std::ostringstream again;
  write_results_csv(synthetic(3), again);
  EXPECT_EQ(out.str(), again.str());
}

TEST(Results, RecordFromJsonSurvivesTheCsv) {
  const RunRecord r = record_from_json("job-1", descriptor(), train_run(), metrics());
  std::stringstream io;
  write_results_csv({r}, io);
  const auto back = read_results_csv(io, "x.csv");
  ASSERT_EQ(back.size(), 1u);
  expect_same(r, back[0]);
}

std::string csv_error(const std::string& text) {
  std::istringstream in(text);
  return error_of([&] { read_results_csv(in, "r.csv"); });
}

const char* const kHead = "job_id,arch,maps,lr,seed,epochs_run,val_accuracy,accuracy:global\n";

TEST(Results, BadCsvIsRefusedWithFileAndLine) {
  EXPECT_EQ(csv_error(""), "r.csv:1: empty file, expected a header row");
  EXPECT_EQ(csv_error(kHead), "r.csv:2: no result rows");
  EXPECT_EQ(csv_error(std::string(kHead) + "a,bel,5,0.001,1,3,0.4,0.3\nb,bel,5,0.001,2,3,0.4\n"),
            "r.csv:3: 7 fields, the header has 8");
  EXPECT_EQ(csv_error(std::string(kHead) + "a,bel,five,0.001,1,3,0.4,0.3\n"),
            "r.csv:2: column maps: \"five\" is not an integer");
  EXPECT_EQ(csv_error(std::string(kHead) + "a,bel,5,0.001,1,3,0.4,40\n"),
            "r.csv:2: column accuracy:global: 40 is not a share in [0, 1]");
  EXPECT_EQ(csv_error(std::string(kHead) + "a,cnn,5,0.001,1,3,0.4,0.3\n"),
            "r.csv:2: arch is \"cnn\", expected \"bel\" or \"nobel\"");
  EXPECT_EQ(
      csv_error(std::string(kHead) + "a,bel,5,0.001,1,3,0.4,0.3\na,bel,5,0.001,2,3,0.4,0.3\n"),
      "r.csv:3: job_id a appears twice");
  EXPECT_EQ(csv_error("job_id,arch,maps,seed,epochs_run,val_accuracy\na,bel,5,1,3,0.4\n"),
            "r.csv:1: missing column \"lr\"");
  EXPECT_EQ(csv_error(std::string(kHead) + "a,bel,5,0.001,1,3,0.4,\"0.3\n"),
            "r.csv:2: unterminated quoted field");
  EXPECT_EQ(csv_error("job_id,arch,arch\n"), "r.csv:1: duplicate column \"arch\"");
  // An infinite lr passed "> 0" and then fell out of every table.
  EXPECT_EQ(csv_error(std::string(kHead) + "a,bel,5,inf,1,3,0.4,0.3\n"),
            "r.csv:2: column lr: \"inf\" is not a finite number");
  EXPECT_EQ(csv_error(std::string(kHead) + "a,bel,5,0.001,4294967297,3,0.4,0.3\n"),
            "r.csv:2: column seed: expected an integer in [0, 2147483647]");
  EXPECT_EQ(csv_error(std::string(kHead) + "a,bel,5,0.001,1,99999999999999,0.4,0.3\n"),
            "r.csv:2: column epochs_run: expected 0..1000000, got 99999999999999");
}

TEST(Results, LineNumbersCountNewlinesInsideQuotedFields) {
  const std::string text = std::string("job_id,arch,maps,lr,seed,epochs_run,val_accuracy,note\n") +
                           "a,bel,5,0.001,1,3,0.4,\"two\nlines\"\n" + "b,bel,5,0.001,x,3,0.4,z\n";
  EXPECT_EQ(csv_error(text), "r.csv:4: column seed: \"x\" is not an integer");
}

TEST(Results, WindowsLineEndsAndABlankLastLineAreAccepted) {
  std::istringstream in(
      "job_id,arch,maps,lr,seed,epochs_run,val_accuracy,accuracy:global\r\n"
      "a,bel,5,0.001,1,3,0.4,0.3\r\n"
      "b,nobel,5,0.001,1,3,0.4,\r\n\r\n");
  const auto recs = read_results_csv(in, "crlf.csv");
  ASSERT_EQ(recs.size(), 2u);
  EXPECT_DOUBLE_EQ(recs[0].accuracy.at("global"), 0.3);
  EXPECT_TRUE(recs[1].accuracy.empty());  // empty cell: not measured
  EXPECT_EQ(recs[1].arch, "nobel");
}

TEST(Results, MissingFileIsAnInputError) {
  EXPECT_EQ(error_of([] { read_results_csv("/nonexistent/results.csv"); }),
            "/nonexistent/results.csv: cannot open");
}

TEST(Results, ParamNamedLikeAFixedColumnIsRefused) {
  std::vector<RunRecord> recs = synthetic(1);
  recs[0].params["val_curve"] = "x";
  std::ostringstream out;
  EXPECT_THROW(write_results_csv(recs, out), std::invalid_argument);
}

}  // namespace
}  // namespace tom::coord

namespace tom::coord {
namespace {

// Metrics as sps::evaluate writes them since bounds and phases (sps/api.h).
json phased_metrics() {
  json m = metrics();
  m["conditions"]["global"]["bound"] = 0.55;
  m["conditions"]["global"]["bound_history"] = 0.625;
  m["conditions"]["global"]["phases"] = {
      {"unseen",
       {{"target_accuracy", 0.25}, {"samples", 2000}, {"bound", 0.4}, {"bound_history", 0.5}}},
      {"sighting",
       {{"target_accuracy", 0.75}, {"samples", 500}, {"bound", 0.875}, {"bound_history", 0.9}}},
      {"final",
       {{"target_accuracy", nullptr},
        {"samples", 0},
        {"bound", nullptr},
        {"bound_history", nullptr}}}};
  return m;
}

TEST(Results, RecordFromJsonReadsBoundsAndPhasesUnderConditionAtPhaseKeys) {
  const RunRecord r = record_from_json("j1", descriptor(), train_run(), phased_metrics());
  EXPECT_EQ(r.accuracy.at("global"), 0.375);
  EXPECT_EQ(r.bound.at("global"), 0.55);
  EXPECT_EQ(r.bound_history.at("global"), 0.625);
  EXPECT_EQ(r.accuracy.at("global@unseen"), 0.25);
  EXPECT_EQ(r.samples.at("global@sighting"), 500);
  EXPECT_EQ(r.bound.at("global@sighting"), 0.875);
  // A phase without samples: counted, but no mean (null is not a number).
  EXPECT_EQ(r.samples.at("global@final"), 0);
  EXPECT_EQ(r.accuracy.count("global@final"), 0u);
  EXPECT_EQ(r.bound.count("global@final"), 0u);
  // Conditions of an older build carry no bound: absent, not zero.
  EXPECT_EQ(r.bound.count("hidden"), 0u);
}

TEST(Results, ANullMeanOverSamplesIsRefusedWithItsPath) {
  json m = phased_metrics();
  m["conditions"]["global"]["phases"]["unseen"]["bound"] = nullptr;
  EXPECT_EQ(error_of([&] { record_from_json("j2", descriptor(), train_run(), m); }),
            "job j2: metrics.conditions.global.phases.unseen.bound: null although 2000 samples "
            "were evaluated");
  json bad = phased_metrics();
  bad["conditions"]["global"]["bound"] = 1.5;
  EXPECT_NE(error_of([&] {
              record_from_json("j3", descriptor(), train_run(), bad);
            }).find("metrics.conditions.global.bound: accuracy 1.5 is not a share"),
            std::string::npos);
}

TEST(Results, PhaseKeysSortRightAfterTheirConditionInPhaseOrder) {
  std::vector<std::string> names = {
      "hidden", "global@final",   "global@unseen",   "viewed-1-seen",
      "global", "hidden-history", "global@sighting", "neglected-1-seen@later"};
  std::sort(names.begin(), names.end(), condition_less);
  const std::vector<std::string> want = {
      "global", "global@unseen",  "global@sighting",        "global@final",
      "hidden", "hidden-history", "neglected-1-seen@later", "viewed-1-seen"};
  EXPECT_EQ(names, want);
  EXPECT_EQ(split_key("aligned-2-seen@sighting"),
            (std::pair<std::string, std::string>{"aligned-2-seen", "sighting"}));
  EXPECT_EQ(split_key("global"), (std::pair<std::string, std::string>{"global", ""}));
}

TEST(Results, BoundsAndPhasesSurviveTheCsvBitForBit) {
  const RunRecord r = record_from_json("job-1", descriptor(), train_run(), phased_metrics());
  std::stringstream io;
  write_results_csv({r}, io);
  const std::string header = io.str().substr(0, io.str().find('\n'));
  EXPECT_NE(header.find("accuracy:global,samples:global,bound:global,bound_history:global,"
                        "ceiling:global,accuracy:global@unseen,samples:global@unseen,"
                        "bound:global@unseen,bound_history:global@unseen,ceiling:global@unseen,"
                        "accuracy:global@sighting"),
            std::string::npos)
      << header;
  const auto back = read_results_csv(io, "x.csv");
  ASSERT_EQ(back.size(), 1u);
  expect_same(r, back[0]);
}

TEST(Results, ADivergedRunBecomesARecordWithoutMetrics) {
  json run = train_run();
  run["best_val_target_accuracy"] = -1.0;  // diverged in its first epoch
  run["diverged"] = {{"epoch", 1}, {"loss", "l2"}};
  const RunRecord r =
      record_from_json("j1", descriptor(), run, json{{"conditions", json::object()}});
  EXPECT_EQ(r.diverged, "epoch 1, l2 loss");
  EXPECT_TRUE(r.accuracy.empty());
  run["diverged"] = {{"epoch", "one"}, {"loss", "l2"}};
  EXPECT_NE(error_of([&] {
              record_from_json("j1", descriptor(), run, json::object());
            }).find("train_run.diverged.epoch"),
            std::string::npos);
}

}  // namespace

// A run of descriptor() (seed `seed`) whose trainer reported `settings`.
RunRecord run_with(int seed, const json& settings) {
  json d = descriptor();
  d["seed"] = seed;
  json run = train_run();
  run["settings"] = settings;
  return record_from_json("job-" + std::to_string(seed), d, run, metrics());
}

TEST(Results, RecordFromJsonKeepsTheSettingsTheRunUsedWithoutSeedAndThreads) {
  const RunRecord r = run_with(3, {{"patience", 8}, {"seed", 3}, {"threads", 1}, {"gamma", 0.5}});
  EXPECT_EQ(json::parse(r.settings), (json{{"patience", 8}, {"gamma", 0.5}}));
  EXPECT_TRUE(record_from_json("j", descriptor(), train_run(), metrics()).settings.empty())
      << "a result of a build that sent no settings";
}

TEST(Results, MixedSettingsNameEachSettingThatDiffersWithinAGridPoint) {
  std::vector<RunRecord> runs;
  for (int seed = 1; seed <= 4; ++seed)
    runs.push_back(run_with(
        seed,
        {{"patience", seed <= 3 ? 15 : 8}, {"gamma", 0.5}, {"seed", seed}, {"threads", seed}}));
  const auto mixed = mixed_settings(runs);
  ASSERT_EQ(mixed.size(), 1u);
  EXPECT_EQ(
      mixed[0],
      "maps=25 arch=bel lr=0.0005 agent=250 augment=true min_history=2 rollout=toward-sample: "
      "patience 15 (3 runs), 8 (1 run)");
}

TEST(Results, MixedSettingsIgnoreSeedsThreadsOtherGridPointsAndRunsWithoutSettings) {
  std::vector<RunRecord> runs;
  for (int seed = 1; seed <= 3; ++seed)
    runs.push_back(run_with(seed, {{"patience", 8}, {"seed", seed}, {"threads", seed}}));
  RunRecord other = run_with(9, {{"patience", 15}, {"seed", 9}});
  other.params["lr"] = "0.001";  // another grid point may differ in anything
  runs.push_back(other);
  runs.push_back(record_from_json("old", descriptor(), train_run(), metrics()));
  EXPECT_TRUE(mixed_settings(runs).empty());
  EXPECT_TRUE(mixed_settings({}).empty());
}

}  // namespace tom::coord
