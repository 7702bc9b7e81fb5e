// Hostile input: every campaign file of tests/data/hostile/ (syntax, types,
// ranges, sizes, names, encodings; made by generate.py there) is refused by
// the real CLI with exit 2 and a message naming FILE:LINE; oversized grids
// and files are refused within a second, before anything is allocated.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <sstream>

#include <filesystem>

#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kHostileInput;

namespace fs = std::filesystem;

const std::string kHostile = std::string(TOM_SOURCE_DIR) + "/tests/data/hostile";

// Slow: 94 tomsweep processes (each loads LibTorch), about a minute on an idle machine.
TEST(SlowHostileCorpus, EveryHostileCampaignFileExitsTwoNamingFileAndLine) {
  std::ifstream manifest(kHostile + "/expected.tsv");
  ASSERT_TRUE(manifest) << kHostile;
  std::string line;
  int n = 0;
  while (std::getline(manifest, line)) {
    if (line.empty() || line[0] == '#') continue;
    const size_t tab = line.find('\t');
    ASSERT_NE(tab, std::string::npos) << line;
    const std::string file = kHostile + "/" + line.substr(0, tab);
    const std::string where = file + ":" + line.substr(tab + 1) + ":";
    std::string out;
    EXPECT_EQ(e2e::sh(e2e::kTomsweep + " jobs '" + file + "'", &out), 2) << file << "\n" << out;
    EXPECT_NE(out.find(where), std::string::npos) << "expected " << where << "\n" << out;
    EXPECT_LT(out.size(), 2000u) << "the message must not echo a huge value";
    ++n;
  }
  EXPECT_GE(n, 60);
}

TEST(HostileInput, AGridAboveMaxJobsIsRefusedBeforeExpansionUnlessRaised) {
  const std::string dir = e2e::fresh_dir("maxjobs");
  const std::string path = dir + "/huge.toml";
  {
    // 1000 seeds x 100 lrs x 100 map counts = 10^7 trainer jobs.
    std::ostringstream seeds, lrs, maps;
    for (int i = 0; i < 1000; ++i) seeds << (i ? ", " : "") << i;
    for (int i = 1; i <= 100; ++i) lrs << (i > 1 ? ", " : "") << i * 1e-4;
    for (int i = 2; i <= 101; ++i) maps << (i > 2 ? ", " : "") << i;
    std::ofstream(path) << "name = \"huge\"\n[grid]\nmaps = [" << maps.str() << "]\nlr = ["
                        << lrs.str() << "]\nseed = [" << seeds.str() << "]\narch = [\"bel\"]\n";
  }
  std::string out;
  // Refused from the axis sizes alone, before any job exists (how fast: docs/performance.md).
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " jobs " + path, &out), 2) << out;
  EXPECT_NE(out.find("expands to up to 10000200 jobs, more than --max-jobs 100000"),
            std::string::npos)
      << out;
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " coordinator " + path + " --db " + dir +
                        "/l.sqlite --domain " + kDomains.arg(0) + " --dds-config local",
                    &out),
            2)
      << out;
  EXPECT_NE(out.find("--max-jobs"), std::string::npos) << out;
  // Raised, a smaller grid of the same shape is listed.
  const std::string small = dir + "/small.toml";
  std::ofstream(small) << "name = \"small\"\n[grid]\nmaps = [2, 3]\nlr = [0.001]\nseed = [1, 2, "
                          "3]\narch = [\"bel\"]\n";
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " jobs " + small + " --max-jobs 5", &out), 2) << out;
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " jobs " + small + " --max-jobs 50", &out), 0) << out;
}

TEST(HostileInput, ACampaignFileOverAMebibyteIsRefusedBeforeParsing) {
  const std::string dir = e2e::fresh_dir("bigfile");
  const std::string path = dir + "/big.toml";
  {
    std::ofstream f(path);
    f << "name = \"big\"\n";
    for (int i = 0; i < 20000; ++i) f << "# " << std::string(60, 'x') << "\n";
  }
  std::string out;
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " jobs " + path, &out), 2) << out;
  EXPECT_NE(out.find(path + ": campaign file is"), std::string::npos) << out;
}

// A corpus of damaged datasets and models, made from one small real run,
// each with its expected outcome: exit 2 and a message naming the file or
// saying what is wrong. (Damaged ledgers: integrity_test.cc.)
TEST(HostileInput, DamagedDatasetsAndModelsAreRefusedWithExitTwo) {
  const std::string dir = e2e::fresh_dir("damaged");
  const std::string train = dir + "/train.tsds", test = dir + "/test.tsds";
  std::string out;
  ASSERT_EQ(
      e2e::sh(e2e::kTomsweep + " plan --maps 3 --seed 3 --trajectories 3 --threads 1 -o " + train,
              &out),
      0)
      << out;
  ASSERT_EQ(e2e::sh(e2e::kTomsweep +
                        " plan --maps 1 --seed 4 --trajectories 3 --threads 1 "
                        "--split test -o " +
                        test,
                    &out),
            0)
      << out;
  const std::string bytes = e2e::slurp(train);
  ASSERT_GT(bytes.size(), 200u);
  auto write = [&](const std::string& name, const std::string& content) {
    std::ofstream(dir + "/" + name, std::ios::binary) << content;
    return dir + "/" + name;
  };
  std::string magic = bytes;
  magic.replace(0, 4, "XXXX");
  std::string flipped = bytes;
  flipped[bytes.size() / 2] = static_cast<char>(flipped[bytes.size() / 2] ^ 0x10);
  const std::vector<std::pair<std::string, std::string>> datasets{
      {write("empty.tsds", ""), "empty file"},
      {write("truncated.tsds", bytes.substr(0, bytes.size() / 2)), "cut in half"},
      {write("header-only.tsds", bytes.substr(0, 16)), "header only"},
      {write("magic.tsds", magic), "wrong magic"},
      {write("flipped.tsds", flipped), "one byte flipped"},
      {write("text.tsds", "name = \"not a dataset\"\n"), "a text file"},
      {dir, "a folder"},
      {dir + "/missing.tsds", "missing"},
  };
  for (const auto& [path, what] : datasets) {
    EXPECT_EQ(e2e::sh(e2e::kTomsweep + " inspect " + path, &out), 2) << what << "\n" << out;
    EXPECT_NE(out.find(path), std::string::npos) << what << "\n" << out;
  }
  // Training: a test split or a folder as data, a folder as output.
  const std::string train_cmd =
      e2e::kTomsweep + " train --max-epochs 1 --min-epochs 0 --threads 1 --data ";
  EXPECT_EQ(e2e::sh(train_cmd + test + " -o " + dir + "/r.json", &out), 2) << out;
  EXPECT_NE(out.find("test-split"), std::string::npos) << out;
  EXPECT_EQ(e2e::sh(train_cmd + dir + " -o " + dir + "/r.json", &out), 2) << out;
  EXPECT_EQ(e2e::sh(train_cmd + train + " -o " + dir, &out), 2) << out;
  EXPECT_NE(out.find("is a folder"), std::string::npos) << out;
  // A real model, then damaged: eval checks it against the run JSON.
  ASSERT_EQ(e2e::sh(train_cmd + train + " -o " + dir + "/run.json", &out), 0) << out;
  const std::string model = dir + "/run.pt";
  ASSERT_TRUE(fs::exists(model)) << out;
  const std::string eval =
      e2e::kTomsweep + " eval --data " + test + " -o " + dir + "/m.json --model ";
  ASSERT_EQ(e2e::sh(eval + dir + "/run.json", &out), 0) << out;
  const std::string good = e2e::slurp(model), good_run = e2e::slurp(dir + "/run.json");
  std::string zeroed = good;
  for (size_t i = 0; i < 4; ++i) zeroed[zeroed.size() * 3 / 4 + i] = 0;
  const std::string run_json = dir + "/run.json";
  auto model_is = [&](const std::string& content) {
    std::ofstream(model, std::ios::binary | std::ios::trunc) << content;
  };
  auto run_is = [&](const std::string& content) {
    std::ofstream(run_json, std::ios::binary | std::ios::trunc) << content;
  };
  std::string wrong_hash = good_run;
  const size_t h = wrong_hash.find("\"model_hash\"");
  ASSERT_NE(h, std::string::npos) << good_run;
  const size_t digit = wrong_hash.find_first_of("0123456789abcdef", wrong_hash.find(':', h) + 2);
  wrong_hash[digit] = wrong_hash[digit] == '0' ? '1' : '0';
  // The corpus of damaged models: (what, damage, the argument of --model,
  // what the refusal says); every one exits 2.
  struct Damage {
    std::string what;
    std::function<void()> damage;
    std::string arg, says;
  };
  const std::vector<Damage> models{
      {"four bytes zeroed", [&] { model_is(zeroed); }, run_json, "is damaged"},
      {"four bytes zeroed, the .pt named", [&] { model_is(zeroed); }, model, "is damaged"},
      {"cut to a third", [&] { model_is(good.substr(0, good.size() / 3)); }, run_json,
       "is damaged"},
      {"empty", [&] { model_is(""); }, run_json, "is damaged"},
      {"deleted", [&] { fs::remove(model); }, run_json, "does not exist"},
      {"a folder in its place",
       [&] {
         fs::remove(model);
         fs::create_directories(model);
       },
       run_json, "is not a file"},
      {"a wrong checksum in the run JSON", [&] { run_is(wrong_hash); }, run_json, "is damaged"},
      {"a run JSON that is not JSON", [&] { run_is("{\"model\": "); }, run_json,
       "is not valid JSON"},
      {"a run JSON naming no model", [&] { run_is("{}"); }, run_json, "names no model"},
      {"a bare model cut short (no run JSON), --unchecked",
       [&] {
         std::ofstream(dir + "/bare.pt", std::ios::binary) << good.substr(0, good.size() / 3);
       },
       dir + "/bare.pt --unchecked", "model file '" + dir + "/bare.pt' cannot be read"},
      // A bare model is trusted only with the checksum train wrote beside it.
      {"a bare model without its checksum",
       [&] { std::ofstream(dir + "/bare.pt", std::ios::binary) << good; }, dir + "/bare.pt",
       "model '" + dir + "/bare.pt' has no checksum beside it (" + dir + "/bare.pt.sum"},
      {"a bare model with one bit flipped under its checksum",
       [&] {
         std::string flipped_model = good;
         flipped_model[good.size() / 2] = static_cast<char>(flipped_model[good.size() / 2] ^ 0x01);
         std::ofstream(dir + "/bare.pt", std::ios::binary) << flipped_model;
         fs::copy_file(model + ".sum", dir + "/bare.pt.sum", fs::copy_options::overwrite_existing);
       },
       dir + "/bare.pt", "model '" + dir + "/bare.pt' is damaged: its hash is"},
      {"one bit flipped in the model its run JSON names, run JSON unchanged",
       [&] {
         std::string flipped_model = good;
         flipped_model[good.size() / 2] = static_cast<char>(flipped_model[good.size() / 2] ^ 0x01);
         model_is(flipped_model);
       },
       run_json, "model '" + model + "' is damaged"},
  };
  for (const Damage& d : models) {
    SCOPED_TRACE(d.what);
    fs::remove_all(model);
    model_is(good);
    run_is(good_run);
    d.damage();
    EXPECT_EQ(e2e::sh(eval + d.arg, &out), 2) << out;
    EXPECT_NE(out.find(d.says), std::string::npos) << out;
  }
  // The model itself, copied without its checksum, on the user's word.
  fs::remove_all(model);
  model_is(good);
  std::ofstream(dir + "/bare.pt", std::ios::binary | std::ios::trunc) << good;
  fs::remove(dir + "/bare.pt.sum");
  EXPECT_EQ(e2e::sh(eval + dir + "/bare.pt --unchecked", &out), 0) << out;
  fs::copy_file(model + ".sum", dir + "/bare.pt.sum");
  EXPECT_EQ(e2e::sh(eval + dir + "/bare.pt", &out), 0) << out;
}

}  // namespace
}  // namespace tom
