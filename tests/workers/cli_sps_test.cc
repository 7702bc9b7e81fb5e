// End-to-end checks of tomsweep bound / train / eval options: real processes,
// real files, bad input exits 2 with a message that names what and where.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/workers/e2e_util.h"

namespace {

using tom::e2e::slurp;

struct CmdResult {
  int code;
  std::string out;
};

// Runs tomsweep ARGS (in folder `cwd` if given).
CmdResult tomsweep(const std::string& args, const std::string& cwd = "") {
  CmdResult r;
  const std::string cd = cwd.empty() ? "" : "cd '" + cwd + "' && ";
  r.code = tom::e2e::sh(cd + tom::e2e::kTomsweep + " " + args, &r.out);
  return r;
}

// A path in this process's own scratch folder.
std::string tmp(const std::string& name) {
  static const std::string dir = tom::test::fresh_dir("cli_sps");
  return dir + "/" + name;
}

const std::string& test_set() {
  static const std::string path = [] {
    const std::string p = tmp("test.tsds");
    const CmdResult r =
        tomsweep("plan --maps 2 --seed 4 --split test --trajectories 5 --step-cap 30 -o " + p);
    EXPECT_EQ(r.code, 0) << r.out;
    return p;
  }();
  return path;
}

void expect_refused(const std::string& args, const std::string& needle) {
  const CmdResult r = tomsweep(args);
  EXPECT_EQ(r.code, 2) << args << "\n" << r.out;
  EXPECT_NE(r.out.find(needle), std::string::npos) << args << "\n" << r.out;
}

TEST(CliBound, WritesTheBoundsPerConditionAndPhaseWithoutANetwork) {
  const std::string out = tmp("bound.json");
  const CmdResult r =
      tomsweep("bound --data " + test_set() + " --conditions global,hidden -o " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("ceiling"), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(slurp(out));
  ASSERT_EQ(j["conditions"].size(), 2u);
  const auto& g = j["conditions"]["global"];
  EXPECT_GT(g["samples"].get<int>(), 0);
  EXPECT_GE(g["bound"].get<double>(), 0.25);
  EXPECT_LE(g["bound"].get<double>(), 1.0);
  EXPECT_EQ(g["phases"].size(), 4u);
  EXPECT_DOUBLE_EQ(j["conditions"]["hidden"]["bound"].get<double>(), 1.0);
  // A shorter window can rule out less before the sighting.
  const std::string one = tmp("bound1.json");
  ASSERT_EQ(
      tomsweep("bound --data " + test_set() + " --conditions global --window 1 -o " + one).code, 0);
  const nlohmann::json k = nlohmann::json::parse(slurp(one));
  EXPECT_LE(k["conditions"]["global"]["phases"]["unseen"]["bound"].get<double>(),
            g["phases"]["unseen"]["bound"].get<double>());
}

TEST(CliBound, WithoutAnOutputFileItPrintsTheSameTableAndWritesNothing) {
  const std::string out = tmp("table.json");
  const CmdResult with_file =
      tomsweep("bound --data " + test_set() + " --conditions global -o " + out);
  ASSERT_EQ(with_file.code, 0) << with_file.out;
  const std::string dir = tmp("no_output");
  std::filesystem::create_directories(dir);
  const CmdResult r = tomsweep("bound --data " + test_set() + " --conditions global", dir);
  ASSERT_EQ(r.code, 0) << r.out;
  // The table is the same; only the last line's "-> FILE" is missing.
  const std::string table = with_file.out.substr(0, with_file.out.find("ideal-observer bound"));
  EXPECT_EQ(r.out.substr(0, r.out.find("ideal-observer bound")), table);
  EXPECT_EQ(r.out.find("->"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::is_empty(dir));
  expect_refused("bound --data " + tmp("missing.tsds"), "missing.tsds");
}

TEST(CliBound, BadInputExitsWithCodeTwoAndSaysWhat) {
  const std::string out = tmp("bad.json");
  expect_refused("bound --data " + test_set() + " --conditions globl -o " + out, "'globl'");
  expect_refused("bound --data " + test_set() + " --phases before -o " + out, "'before'");
  expect_refused("bound --data " + test_set() + " --window 0 -o " + out, "window");
  expect_refused("bound --data " + test_set() + " --window 31 -o " + out, "step cap");
  {
    std::ofstream junk(tmp("junk.tsds"));
    junk << "not a dataset\n";
  }
  expect_refused("bound --data " + tmp("junk.tsds") + " -o " + out, "junk.tsds");
  expect_refused("bound --data " + tmp("missing.tsds") + " -o " + out, "missing.tsds");
}

TEST(CliTrainEval, WindowPresetAndPhaseOptionsAreCheckedUpFront) {
  const std::string train = tmp("train.tsds");
  ASSERT_EQ(tomsweep("plan --maps 3 --seed 6 --trajectories 4 --step-cap 30 -o " + train).code, 0);
  const std::string run = tmp("run.json");
  expect_refused("train --data " + train + " --window 0 -o " + run, "window");
  expect_refused("train --data " + train + " --window 31 -o " + run, "step cap");
  const CmdResult both =
      tomsweep("train --data " + train + " --reg-preset paper --l1 0.1 -o " + run);
  EXPECT_EQ(both.code, 2) << both.out;
  expect_refused("train --data " + train + " --reg-preset strong -o " + run,
                 "--reg-preset strong: unknown value \"strong\" (valid: paper, light)");
  const CmdResult ok =
      tomsweep("train --data " + train +
               " --max-epochs 1 --min-epochs 1 --validation-maps 1 --window 3 -o " + run);
  ASSERT_EQ(ok.code, 0) << ok.out;
  const std::string metrics = tmp("metrics.json");
  expect_refused("eval --model " + run + " --data " + test_set() + " --phases finale -o " + metrics,
                 "'finale'");
  const CmdResult ev =
      tomsweep("eval --model " + run + " --data " + test_set() +
               " --conditions global,neglected-3-seen --phases sighting,final -o " + metrics);
  ASSERT_EQ(ev.code, 0) << ev.out;
  const nlohmann::json m = nlohmann::json::parse(slurp(metrics));
  EXPECT_EQ(m["window"], 3);
  EXPECT_EQ(m["conditions"]["global"]["phases"].size(), 2u);
  EXPECT_TRUE(m["conditions"]["neglected-3-seen"]["bound"].is_number());
  // Without -o: the same table, nothing written.
  const std::string dir = tmp("eval_no_output");
  std::filesystem::create_directories(dir);
  const CmdResult table =
      tomsweep("eval --model " + run + " --data " + test_set() +
                   " --conditions global,neglected-3-seen --phases sighting,final",
               dir);
  ASSERT_EQ(table.code, 0) << table.out;
  EXPECT_EQ(table.out.substr(0, table.out.find("next action")),
            ev.out.substr(0, ev.out.find("next action")));
  EXPECT_EQ(table.out.find("->"), std::string::npos) << table.out;
  EXPECT_TRUE(std::filesystem::is_empty(dir));
}

}  // namespace
