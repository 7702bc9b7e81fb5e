// Bad input that every command shares: numbers CLI11 would wrap or let
// through (negative or overflowing unsigned values, NaN and infinity),
// counts past what the machine can hold, paths that are folders, devices or
// pipes, a damaged ledger, a diverged run's model. Each exits 2 with a
// message saying what and where, at once: real tomsweep processes.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <future>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "coordinator/campaign/campaign.h"
#include "coordinator/ledger/ledger.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"

namespace tom {
namespace {

constexpr tom::test_domains::Range kDomains = tom::test_domains::kCliInput;

struct Case {
  std::string args;    // after `tomsweep`
  std::string expect;  // in the output
};

struct Outcome {
  int code = -1;
  std::string out;
};

// Runs every case, four at a time (each is a process start), under a timeout
// so that a regression to a hang fails instead of stalling the suite.
std::vector<Outcome> run_all(const std::vector<Case>& cases) {
  std::vector<Outcome> out(cases.size());
  for (size_t first = 0; first < cases.size(); first += 4) {
    std::vector<std::future<void>> running;
    for (size_t i = first; i < std::min(cases.size(), first + 4); ++i)
      running.push_back(std::async(std::launch::async, [&, i] {
        out[i].code = e2e::sh("timeout 60 " + e2e::kTomsweep + " " + cases[i].args, &out[i].out);
      }));
    for (auto& r : running) r.get();
  }
  return out;
}

void expect_all_refused(const std::vector<Case>& cases) {
  const std::vector<Outcome> got = run_all(cases);
  for (size_t i = 0; i < cases.size(); ++i) {
    EXPECT_EQ(got[i].code, 2) << "tomsweep " << cases[i].args << "\n" << got[i].out;
    EXPECT_NE(got[i].out.find(cases[i].expect), std::string::npos)
        << "tomsweep " << cases[i].args << "\n"
        << got[i].out;
  }
}

TEST(CliInput, NumbersThatWouldWrapOverflowOrBeNotFiniteAreRefusedNamingTheOption) {
  const std::string dir = e2e::fresh_dir("cli_numbers");
  const std::string o = " -o " + dir + "/x.tsds";
  const std::string run =
      "run " + e2e::kTiny + " --no-report --out " + dir + "/run --domain " + kDomains.arg(0);
  expect_all_refused({
      {"plan --maps 1 --seed -1" + o, "--seed: expected a non-negative integer in decimal digits"},
      {"plan --maps 1 --seed 18446744073709551616" + o, "--seed: expected a non-negative integer"},
      // CLI11 reads unsigned text in base 0: 010 would be seed 8.
      {"plan --maps 1 --seed 010" + o, "--seed: expected a non-negative integer in decimal digits"},
      // An option with a range validator of its own is checked too.
      {"report --csv " + dir + "/r.csv --out " + dir + "/rep --alpha nan",
       "--alpha: expected a finite number, got 'nan'"},
      {"plan --maps 1 --seed 1 --threads 100000" + o, "--threads must be in [0, 256]"},
      {"plan --maps 2000000 --seed 1" + o, "maps must be in [1, 1000000]"},
      {"plan --maps 1 --seed 1 --simulations 10000001" + o, "--simulations 10000001: must be <="},
      {"plan --maps 1 --seed 1 --step-cap 2147483648" + o, "--step-cap 2147483648: must be <="},
      {"plan --maps 1 --seed 1 --radius 1001" + o, "--radius 1001: must be <="},
      {run + " --workers 100000", "--workers must be in [0, 256]"},
      {run + " --lease nan", "--lease: expected a finite number, got 'nan'"},
      {"monitor --once --seconds inf --domain " + kDomains.arg(0), "--seconds: expected a finite"},
      {"status --db " + dir + "/none.sqlite --events -1",
       "--events: expected a non-negative integer"},
      {"train --data " + dir + "/x.tsds --seed -3 -o " + dir + "/r.json", "--seed -3: must be >="},
  });
}

TEST(CliInput, OutputsThatAreFoldersDevicesOrFilesInTheWayAreRefusedBeforeAnyWork) {
  const std::string dir = e2e::fresh_dir("cli_paths");
  std::ofstream(dir + "/file") << "x";
  expect_all_refused({
      {"plan --maps 1 --seed 1 -o " + dir, "is a folder; give a file name"},
      // Written by rename, an output onto /dev/null would replace the device.
      {"plan --maps 1 --seed 1 -o /dev/null", "'/dev/null' is not a regular file"},
      {"plan --maps 1 --seed 1 -o ''", "output path is empty"},
      {"run " + e2e::kTiny + " --no-report --out " + dir + "/file --domain " + kDomains.arg(0),
       "--out '" + dir + "/file': cannot create the folder"},
      {"worker --cache " + dir + "/file --domain " + kDomains.arg(0), "--cache '" + dir + "/file'"},
      {"worker --log-file " + dir + " --domain " + kDomains.arg(0), "--log-file: cannot write"},
      {"report --csv " + dir + " --out " + dir + "/rep", "is a folder, not a results.csv"},
      {"coordinator " + e2e::kTiny + " --db " + dir + "/none/l.sqlite --domain " + kDomains.arg(0),
       "cannot create the ledger there"},
      {"topics --seconds 0.1 --dds-config " + dir + "/file --domain " + kDomains.arg(0),
       "not a Cyclone XML configuration"},
  });
}

TEST(CliInput, CommaListsWithAnEmptyItemAreRefusedInsteadOfShortened) {
  const std::string dir = e2e::fresh_dir("cli_lists");
  const std::string o = " -o " + dir + "/x.tsds";
  const std::string why = "an empty item in the list";
  expect_all_refused({
      // CLI11 drops empty items: "5,,6" would have run two counts.
      {"plan --maps 1 --seed 1 --simulations 5,,6" + o, "plan --simulations '5,,6': " + why},
      {"plan --maps 1 --seed 1 --simulations ,5" + o, "--simulations ',5': " + why},
      {"plan --maps 1 --seed 1 --simulations=5," + o, "--simulations '5,': " + why},
      {"plan --maps 1 --seed 1 --simulations 5 6,," + o, "--simulations '6,,': " + why},
      {"plan --maps 1 --seed 1 --simulations=5 6,,7" + o, "--simulations '6,,7': " + why},
      {"plan --maps 1 --seed 1 --simulations [,5]" + o, "--simulations '[,5]': " + why},
      {"bound --data " + dir + "/x.tsds --conditions global,,hidden",
       "--conditions 'global,,hidden'"},
      {"eval --model m.json --data d.tsds --phases ''", "--phases '': an empty list"},
      {"worker --roles plan, --domain " + kDomains.arg(0), "worker --roles 'plan,': " + why},
  });
  std::string out;  // --help still wins
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " plan --simulations 5,, --help", &out), 0) << out;
  EXPECT_NE(out.find("--simulations"), std::string::npos) << out;
}

TEST(CliInput, SettingsThatContradictEachOtherOrCannotBeMetAreRefusedBeforeAnyWork) {
  const std::string dir = e2e::fresh_dir("cli_contradict");
  std::ofstream(dir + "/r.csv") << "job_id,arch,maps,lr,seed,epochs_run,val_accuracy,window\n"
                                << "j1,bel,25,0.001,1,3,0.5,5\n";
  expect_all_refused({
      {"train --data " + dir + "/x.tsds --min-epochs 20 --max-epochs 5 -o " + dir + "/r.json",
       "--min-epochs 20: must be <= max_epochs (5)"},
      {"train --data " + dir + "/x.tsds --min-epochs 101 -o " + dir + "/r.json",
       "--min-epochs 101: must be <= max_epochs (100, its default)"},
      // Segments of length >= 2 leave at most 79 of 81 cells free: 10,000 maps would be drawn.
      {"plan --maps 1 --seed 1 --min-free-fraction 0.99 -o " + dir + "/x.tsds",
       "min free fraction 0.990000 cannot be met"},
      {"report --csv " + dir + "/r.csv --out " + dir + "/rep --ignore-param windw",
       "--ignore-param 'windw': no run has that param (params: lr, window)"},
      {"report --csv " + dir + "/r.csv --out " + dir + "/rep --ignore-param maps",
       "the tables are always split by arch and maps"},
      {"coordinator " + e2e::kTiny + " --db " + dir + "/" + std::string(300, 'l') +
           ".sqlite --domain " + kDomains.arg(0),
       "cannot create the ledger there"},
  });
}

TEST(CliInput, SettingsThatFailEveryAttemptAreRefusedBeforeAnyWork) {
  const std::string dir = e2e::fresh_dir("cli_every_attempt");
  const std::string train = "train --data " + dir + "/x.tsds -o " + dir + "/r.json";
  const std::string too_big = ": must be at most 3.4028234663852886e+38 in magnitude";
  expect_all_refused({
      // The trainer computes in single precision: "value cannot be converted
      // to type float without overflow" on every attempt (issue 28).
      {train + " --l1 1e308", "--l1 1e308" + too_big},
      {train + " --l2 1e39", "--l2 1e39" + too_big},
      // No 11x11 map holds 1000 walls of each kind.
      {"plan --maps 1 --seed 1 --min-segments 1000 --max-segments 1000 --min-columns 1000 "
       "--max-columns 1000 -o " +
           dir + "/x.tsds",
       "min segments and columns cannot be met"},
  });
}

TEST(CliInput, InputsThatAreDevicesOrPipesAreRefusedInsteadOfReadForever) {
  const std::string dir = e2e::fresh_dir("cli_devices");
  ASSERT_EQ(mkfifo((dir + "/pipe.tsds").c_str(), 0600), 0);
  expect_all_refused({
      {"inspect /dev/zero", "cannot read dataset '/dev/zero': not a regular file"},
      {"bound --data /dev/zero", "not a regular file"},
      {"inspect " + dir + "/pipe.tsds", "not a regular file"},
      {"eval --model /dev/zero --data /dev/zero", "--model '/dev/zero' is not a regular file"},
  });
}

TEST(CliInput, ADamagedLedgerWithoutAResultsLogIsBadInputNotACrash) {
  const std::string dir = e2e::fresh_dir("cli_ledger");
  const std::string db = dir + "/ledger.sqlite";
  {
    const coord::Campaign c = coord::load_campaign(e2e::kTiny);
    auto l = coord::Ledger::open(db, c.canonical());
    l->insert_jobs(coord::expand_jobs(c));
  }
  std::filesystem::remove(db + ".results.jsonl");
  std::string bytes = e2e::slurp(db);
  ASSERT_GT(bytes.size(), 8192u);
  for (size_t i = 4096; i < bytes.size(); ++i) bytes[i] = static_cast<char>(i * 131 + 7);
  std::ofstream(db, std::ios::binary | std::ios::trunc) << bytes;
  expect_all_refused({
      {"status --db " + db, "ledger damaged"},
      {"report --db " + db + " --out " + dir + "/rep", "ledger damaged"},
  });
}

TEST(CliInput, ABoundOfAnActorTheDataDoesNotHoldIsRefusedNotTakenOverEveryTrajectory) {
  const std::string dir = e2e::fresh_dir("cli_bound");
  const std::string test = dir + "/test.tsds";
  std::string out;
  ASSERT_EQ(e2e::sh(e2e::kTomsweep + " plan --maps 1 --seed 1 --trajectories 2 --simulations " +
                        "20,40 --split test -o " + test,
                    &out),
            0)
      << out;
  expect_all_refused({{"bound --data " + test + " --simulations 999",
                       "no trajectory of the data was made with that many (it holds 20, 40)"}});
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " bound --data " + test + " --simulations 40", &out), 0)
      << out;
  // An output written in place, not by rename, may be a device.
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " render " + test + " --map 0 -o /dev/stdout", &out), 0)
      << out;
  EXPECT_NE(out.find("<svg"), std::string::npos) << out;
}

// A 3-map training set and a 1-map test set, 3 trajectories each: enough for
// a one-epoch run.
void plan_small(const std::string& train, const std::string& test) {
  std::string out;
  ASSERT_EQ(e2e::sh(e2e::kTomsweep + " plan --maps 3 --seed 1 --trajectories 3 -o " + train, &out),
            0)
      << out;
  ASSERT_EQ(
      e2e::sh(e2e::kTomsweep + " plan --maps 1 --seed 1 --trajectories 3 --split test -o " + test,
              &out),
      0)
      << out;
}

TEST(CliInput, AReadingThatCannotWorkOrThatTheDataWasNotMadeWithIsRefusedNamingTheSetting) {
  const std::string dir = e2e::fresh_dir("cli_readings");
  const std::string data = dir + "/train.tsds", test = dir + "/test.tsds", run = dir + "/run.json";
  const std::string padded = dir + "/test15.tsds";
  std::string out;
  ASSERT_NO_FATAL_FAILURE(plan_small(data, test));
  ASSERT_EQ(e2e::sh(e2e::kTomsweep + " plan --maps 1 --seed 1 --trajectories 3 --split test " +
                        "--step-cap 15 --pad-to 15 -o " + padded,
                    &out),
            0)
      << out;
  ASSERT_EQ(e2e::sh(e2e::kTomsweep + " train --data " + data +
                        " --max-epochs 1 --min-epochs 1 --validation-maps 1 -o " + run,
                    &out),
            0)
      << out;
  expect_all_refused({
      {"plan --maps 1 --seed 1 --step-cap 15 --pad-to 14 -o " + dir + "/p.tsds",
       "pad_to must be 0 or in step_cap"},
      {"plan --maps 1 --seed 1 --pad-to 60001 -o " + dir + "/p.tsds", "--pad-to 60001"},
      {"bound --data " + test + " --rest sideways", "sideways"},
      {"bound --data " + test + " --input-action next", "--input-action"},
      {"bound --data " + test + " --sample-set some", "--sample-set"},
      {"train --data " + data + " --visible maybe -o " + dir + "/r.json", "--visible"},
      {"eval --model " + run + " --data " + test + " --rest none", "--rest"},
      // The model saw unpadded trajectories; these test data run to a fixed horizon.
      {"eval --model " + run + " --data " + padded, "planner.pad_to"},
  });
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " bound --data " + padded + " --rest absent --input-action " +
                        "current -o " + dir + "/b.json",
                    &out),
            0)
      << out;
  nlohmann::json b;
  std::ifstream(dir + "/b.json") >> b;
  EXPECT_EQ(b.value("rest", ""), "absent");
  EXPECT_EQ(b.value("input_action", ""), "current");
  EXPECT_EQ(b.value("pad_to", 0), 15);
}

TEST(CliInput, ADivergedRunLeavesNoModelBehindForEvalToScore) {
  const std::string dir = e2e::fresh_dir("cli_diverged");
  const std::string data = dir + "/train.tsds", test = dir + "/test.tsds", run = dir + "/run.json";
  std::string out;
  ASSERT_NO_FATAL_FAILURE(plan_small(data, test));
  const std::string train = e2e::kTomsweep + " train --data " + data +
                            " --max-epochs 1 --min-epochs 1 --validation-maps 1 -o " + run;
  ASSERT_EQ(e2e::sh(train, &out), 0) << out;
  const std::string model = dir + "/run.pt";
  ASSERT_TRUE(std::filesystem::exists(model));

  // The same output again, with a rate that diverges at once.
  ASSERT_EQ(e2e::sh(train + " --lr 1e30", &out), 0) << out;
  ASSERT_NE(out.find("diverged"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(model)) << "the earlier run's model is still there";
  nlohmann::json j;
  std::ifstream(run) >> j;
  EXPECT_TRUE(j.contains("diverged")) << j.dump();
  EXPECT_FALSE(j.contains("model")) << j.dump();
  EXPECT_FALSE(j.contains("model_hash")) << j.dump();
  expect_all_refused({{"eval --model " + run + " --data " + test, "diverged"}});
}

TEST(CliInput, EvalReadsTheModelNextToItsRunFileNotOneOfTheSameNameInTheWorkingFolder) {
  const std::string dir = e2e::fresh_dir("cli_model_path");
  std::filesystem::create_directories(dir + "/B");
  const std::string data = dir + "/train.tsds", test = dir + "/test.tsds";
  std::string out;
  ASSERT_NO_FATAL_FAILURE(plan_small(data, test));
  ASSERT_EQ(
      e2e::sh(e2e::kTomsweep + " train --data " + data +
                  " --max-epochs 1 --min-epochs 1 --validation-maps 1 -o " + dir + "/B/run.json",
              &out),
      0)
      << out;
  // A decoy of the recorded name ("run.pt") where eval is started.
  std::ofstream(dir + "/run.pt") << "not a model";
  EXPECT_EQ(e2e::sh("cd " + dir + " && " + e2e::kTomsweep + " eval --model B/run.json --data " +
                        test + " --conditions global",
                    &out),
            0)
      << out;
  // Conditions and settings the data cannot answer are refused, not an empty row.
  expect_all_refused({
      {"eval --model " + dir + "/B/run.json --data " + test + " --conditions agent-999",
       "condition 'agent-999': no trajectory of the data was made with 999 simulations"},
      {"bound --data " + test + " --min-history 61",
       "min_history must be <= the data's step cap (60)"},
      {"bound --data " + test + " --data " + test, "is given twice"},
      {"bound --data " + test + " --seed ' -1'", "--seed: expected an integer in decimal digits"},
      {"train --data " + data + " --seed +1 -o " + dir + "/r.json",
       "--seed: expected an integer in decimal digits, got '+1'"},
      {"render " + test + " --map 0 --trajectory -5 -o " + dir + "/x.svg",
       "--trajectory -5: must be >= 0"},
      {"render " + test + " --map 0 --step 3 -o " + dir + "/x.svg", "--step needs --trajectory"},
      {"render " + test + " --map 0 --trajectory 0 --step 5000 -o " + dir + "/x.svg",
       "--step 5000: trajectory 0 has steps 0.."},
      {"render " + test + " --map 0 --trajectory 0 --distractors 1000 -o " + dir + "/x.svg",
       "--distractors 1000: only"},
  });
  std::ofstream(dir + "/empty.sqlite").flush();
  expect_all_refused({{"status --db " + dir + "/empty.sqlite", "an empty file, not a ledger"}});
  EXPECT_EQ(std::filesystem::file_size(dir + "/empty.sqlite"), 0u) << "status wrote to its input";
}

}  // namespace
}  // namespace tom
