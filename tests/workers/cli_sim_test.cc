// End-to-end checks of tomsweep plan / inspect / render: real processes, real files.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "tests/workers/e2e_util.h"

namespace {

using tom::e2e::slurp;

struct CmdResult {
  int code;
  std::string out;
};

// Runs tomsweep with `args` (shell syntax), capturing stdout+stderr.
CmdResult tomsweep(const std::string& args) {
  CmdResult r;
  r.code = tom::e2e::sh(tom::e2e::kTomsweep + " " + args, &r.out);
  return r;
}

// A path in this process's own scratch folder.
std::string tmp(const std::string& name) {
  static const std::string dir = tom::test::fresh_dir("cli_sim");
  return dir + "/" + name;
}

TEST(CliPlan, WritesADatasetAndASummaryLine) {
  CmdResult r = tomsweep("plan --maps 2 --seed 3 --trajectories 3 -o " + tmp("a.tsds"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("6 trajectories on 2 maps"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("reached"), std::string::npos);
}

TEST(CliPlan, SameSeedGivesTheSameFileForOneAndTwoThreads) {
  ASSERT_EQ(
      tomsweep("plan --maps 3 --seed 9 --trajectories 4 --threads 1 -o " + tmp("t1.tsds")).code, 0);
  ASSERT_EQ(
      tomsweep("plan --maps 3 --seed 9 --trajectories 4 --threads 2 -o " + tmp("t2.tsds")).code, 0);
  EXPECT_EQ(slurp(tmp("t1.tsds")), slurp(tmp("t2.tsds")));
}

TEST(CliPlan, BadSettingsExitWithCodeTwoAndSayWhat) {
  const std::string o = " -o " + tmp("bad.tsds");
  struct Case {
    std::string args, says;
  } cases[] = {
      {"--maps 2 --seed 1 --width 4 --height 4", "width"},
      {"--maps 2 --seed 1 --radius -1", "radius"},
      {"--maps 2 --seed 1 --simulations 0", "simulations"},
      {"--maps 2 --seed 1 --rollout greedy", "rollout"},
      {"--maps 0 --seed 1", "maps"},
      {"--maps 2 --seed 1 --detection 0", "detection"},
      {"--maps 2", "seed"},
      {"--maps two --seed 1", "maps"},
  };
  for (const Case& c : cases) {
    CmdResult r = tomsweep("plan " + c.args + o);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.out;
    EXPECT_NE(r.out.find(c.says), std::string::npos) << c.args << "\n" << r.out;
  }
  CmdResult r = tomsweep("plan --maps 1 --seed 1 -o /nonexistent/dir/x.tsds");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("/nonexistent/dir/x.tsds"), std::string::npos) << r.out;
}

TEST(CliInspect, PrintsSettingsAndStatisticsPerSimulationCount) {
  ASSERT_EQ(
      tomsweep("plan --maps 2 --seed 4 --trajectories 3 --simulations 250,25 -o " + tmp("i.tsds"))
          .code,
      0);
  CmdResult r = tomsweep("inspect " + tmp("i.tsds"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"rollout\": \"toward-sample\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\n250 "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\n25 "), std::string::npos) << r.out;
}

TEST(CliInspect, CorruptFileExitsWithCodeTwo) {
  ASSERT_EQ(tomsweep("plan --maps 1 --seed 4 --trajectories 2 -o " + tmp("c.tsds")).code, 0);
  std::string bytes = slurp(tmp("c.tsds"));
  bytes[bytes.size() / 2] ^= 0x5a;
  std::ofstream(tmp("c.tsds"), std::ios::binary) << bytes;
  CmdResult r = tomsweep("inspect " + tmp("c.tsds"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("checksum"), std::string::npos) << r.out;
  EXPECT_EQ(tomsweep("inspect " + tmp("missing.tsds")).code, 2);
}

TEST(CliRender, DrawsTheTrajectoryInThePapersColours) {
  ASSERT_EQ(tomsweep("plan --maps 1 --seed 5 --trajectories 2 -o " + tmp("r.tsds")).code, 0);
  CmdResult r =
      tomsweep("render " + tmp("r.tsds") +
               " --map 0 --trajectory 1 --belief --step 1 --distractors 3 -o " + tmp("r.svg"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string svg = slurp(tmp("r.svg"));
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("#ffd700"), std::string::npos);  // target
  EXPECT_NE(svg.find("#2ca02c"), std::string::npos);  // distractors
  EXPECT_NE(svg.find("#1f4fd8"), std::string::npos);  // current position
  EXPECT_EQ(tomsweep("render " + tmp("r.tsds") + " --map 7 -o " + tmp("x.svg")).code, 2);
  EXPECT_EQ(tomsweep("render " + tmp("r.tsds") + " --map 0 --trajectory 9 -o " + tmp("x.svg")).code,
            2);
}

TEST(CliRender, AnOutputThatCannotBeWrittenAfterTheWorkExitsOneNotTwo) {
  ASSERT_EQ(tomsweep("plan --maps 1 --seed 5 --trajectories 2 -o " + tmp("w.tsds")).code, 0);
  // A link into a folder that does not exist where the SVG should go: the
  // early checks (nothing there yet, a sibling probe file) pass, the write
  // itself fails, as on a full disk.
  ASSERT_EQ(std::system(("rm -rf '" + tmp("occupied.svg") +
                         "' && ln -s /nonexistent-tomsweep/x.svg '" + tmp("occupied.svg") + "'")
                            .c_str()),
            0);
  CmdResult r = tomsweep("render " + tmp("w.tsds") + " --map 0 -o " + tmp("occupied.svg"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("I/O failure"), std::string::npos) << r.out;
}

TEST(Cli, UnknownCommandsAndHelpBehave) {
  EXPECT_EQ(tomsweep("frobnicate").code, 2);
  EXPECT_EQ(tomsweep("--help").code, 0);
  EXPECT_EQ(tomsweep("plan --help").code, 0);
}

}  // namespace
