#include "coordinator/campaign/campaign.h"
#include "coordinator/campaign/jobs.h"

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "sim/base/error.h"
#include "tests/support/files.h"

namespace tom::coord {
namespace {

namespace fs = std::filesystem;

// A minimal valid campaign; tests append or replace lines.
const char* kMinimal = R"(name = "tiny"
root_seed = 7

[grid]
maps = [15, 5]
lr = [0.001, 0.0005]
seed = [2, 1]
arch = ["nobel", "bel"]
)";

class CampaignFile : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::fresh_dir("campaign_" + test::current_test_name()); }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& text, const std::string& name = "c.toml") {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  }

  // Loads `text` and returns the InputError message; fails if none is thrown.
  std::string error_of(const std::string& text) {
    const std::string path = write(text);
    try {
      load_campaign(path);
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.find('\n'), std::string::npos) << "message is not one line: " << msg;
      return msg;
    }
    ADD_FAILURE() << "no InputError for:\n" << text;
    return "";
  }

  // Expects "PATH:LINE: key 'KEY': ..." containing `what`.
  void expect_error(const std::string& text, int line, const std::string& key,
                    const std::string& what) {
    const std::string msg = error_of(text);
    const std::string prefix =
        (dir_ / "c.toml").string() + ":" + std::to_string(line) + ": key '" + key + "': ";
    EXPECT_EQ(msg.rfind(prefix, 0), 0u) << "expected prefix '" << prefix << "' in: " << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << "expected '" << what << "' in: " << msg;
  }

  fs::path dir_;
};

TEST_F(CampaignFile, LoadsAMinimalFileAndFillsTheDefaults) {
  const Campaign c = load_campaign(write(kMinimal));
  EXPECT_EQ(c.name, "tiny");
  EXPECT_EQ(c.root_seed, 7u);
  EXPECT_EQ(c.maps, (std::vector<int>{5, 15}));
  EXPECT_EQ(c.lr, (std::vector<double>{0.0005, 0.001}));
  EXPECT_EQ(c.seeds, (std::vector<uint64_t>{1, 2}));
  EXPECT_EQ(c.archs, (std::vector<std::string>{"bel", "nobel"}));
  EXPECT_EQ(c.test_agents, (std::vector<int>{250}));
  EXPECT_EQ(c.planner.at("simulations"), 250);
  EXPECT_EQ(c.planner.at("trajectories"), 30);
  EXPECT_EQ(c.planner.at("test_maps"), 10);
  EXPECT_EQ(c.planner.at("rollout"), "toward-sample");
  EXPECT_EQ(c.map.at("width"), 11);
  EXPECT_EQ(c.view.at("radius"), 2);
  EXPECT_TRUE(c.training.empty());
  EXPECT_TRUE(c.paired);
  EXPECT_DOUBLE_EQ(c.alpha, 0.05);
}

TEST_F(CampaignFile, ReadsEverySectionAndKeepsOnlyGivenTrainingKeys) {
  const Campaign c = load_campaign(write(std::string(kMinimal) + R"(test_agents = [25, 250]

[planner]
simulations = 150
rollout = "random"
detection = 0.9

[map]
width = 13
height = 9

[view]
radius = 3
occlusion = true

[training]
max_epochs = 12
milestones = [4, 8]
l1 = 0
reduction = "layer-mean"

[analysis]
paired = false
alpha = 0.01
)"));
  EXPECT_EQ(c.test_agents, (std::vector<int>{25, 250}));
  EXPECT_EQ(c.planner.at("simulations"), 150);
  EXPECT_EQ(c.planner.at("rollout"), "random");
  EXPECT_DOUBLE_EQ(c.planner.at("detection").get<double>(), 0.9);
  EXPECT_EQ(c.map.at("width"), 13);
  EXPECT_EQ(c.view.at("occlusion"), true);
  EXPECT_EQ(c.training.size(), 4u);
  EXPECT_EQ(c.training.at("milestones"), nlohmann::json({4, 8}));
  EXPECT_TRUE(c.training.at("l1").is_number_float())
      << "an integer for a float key becomes a float";
  EXPECT_FALSE(c.paired);
  EXPECT_DOUBLE_EQ(c.alpha, 0.01);
}

TEST_F(CampaignFile, GridValueOrderAndFormattingDoNotChangeTheSpec) {
  const Campaign a = load_campaign(write(kMinimal, "a.toml"));
  const Campaign b = load_campaign(write(R"(# same campaign, written differently
name = "tiny"
root_seed = 7
grid.maps = [5, 15]
grid.lr = [5e-4, 1e-3]
grid.seed = [1, 2]
grid.arch = ["bel", "nobel"]
)",
                                         "b.toml"));
  EXPECT_EQ(canonical_dump(a.canonical()), canonical_dump(b.canonical()));
  EXPECT_EQ(a.hash(), b.hash());
  EXPECT_EQ(a.hash().size(), 16u);
}

TEST_F(CampaignFile, CanonicalSpecRebuildsTheSameCampaign) {
  const Campaign a =
      load_campaign(write(std::string(kMinimal) + "min_history = [0, 2]\n"
                                                  "rollout = [\"random\", \"toward-sample\"]\n"
                                                  "[training]\nl2 = 0.001\n"));
  const Campaign b = campaign_from_spec(a.canonical());
  EXPECT_EQ(a.hash(), b.hash());
  EXPECT_EQ(b.axes.at("min_history").size(), 2u);
  EXPECT_THROW(campaign_from_spec(nlohmann::json{{"format", 99}}), InputError);
}

TEST_F(CampaignFile, AcceptsAnyPlannerOrTrainingSettingAsAGridAxis) {
  const Campaign c = load_campaign(write(std::string(kMinimal) + R"(min_history = [2, 0]
rollout = ["toward-sample", "random"]
reduction = ["sum", "mean"]
radius = [1, 2]
)"));
  EXPECT_EQ(c.axes.size(), 4u);
  EXPECT_EQ(c.axes.at("min_history"), (std::vector<nlohmann::json>{0, 2}));
  EXPECT_EQ(c.axes.at("rollout"), (std::vector<nlohmann::json>{"random", "toward-sample"}));
  // An axis replaces the section's own value.
  EXPECT_FALSE(c.planner.contains("rollout"));
  EXPECT_FALSE(c.view.contains("radius"));
  EXPECT_EQ(c.canonical().at("grid").at("radius"), nlohmann::json({1, 2}));
}

TEST_F(CampaignFile, RejectsAMissingFileNamingIt) {
  const std::string path = (dir_ / "absent.toml").string();
  try {
    load_campaign(path);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), path + ": cannot read campaign file: no such file");
  }
}

TEST_F(CampaignFile, ASymlinkLoopIsReportedAsALoopNotAsAMissingFile) {
  const fs::path loop = dir_ / "loop.toml";
  fs::create_symlink(loop, loop);  // loop.toml -> loop.toml
  const fs::path a = dir_ / "a.toml", b = dir_ / "b.toml";
  fs::create_symlink(b, a);
  fs::create_symlink(a, b);
  for (const fs::path& p : {loop, a}) {
    try {
      load_campaign(p.string());
      ADD_FAILURE() << "no error for " << p;
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()),
                p.string() + ": cannot read campaign file: too many levels of symbolic links");
    }
  }
  try {
    load_campaign((dir_ / "missing.toml").string());
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot read campaign file: no such file"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(CampaignFile, RejectsMalformedTomlWithItsLine) {
  const std::string msg = error_of(std::string(kMinimal) + "lr = [0.1,\n");
  EXPECT_TRUE(
      std::regex_search(msg, std::regex("c\\.toml:(9|10): (key 'grid\\.lr': )?malformed TOML: ")))
      << msg;
}

// toml++ quotes a redefined key from a buffer of its own ('"mamaps" ' for
// a second `"maps"`); the message names it as written, unquoted and trimmed.
TEST_F(CampaignFile, ARedefinedKeyIsNamedAsWrittenNotAsTomlEchoesIt) {
  for (const std::string line :
       {"\"maps\" = [3]", "  \"maps\"   = [3]", "'maps' = [3]", "maps = [3]"}) {
    SCOPED_TRACE(line);
    expect_error(std::string(kMinimal) + line + "\n", 9, "grid.maps",
                 "malformed TOML: Error while parsing key-value pair: cannot redefine existing "
                 "array");
    const std::string msg = error_of(std::string(kMinimal) + line + "\n");
    EXPECT_EQ(msg.find('"'), std::string::npos) << msg;
    EXPECT_EQ(msg.find("mamaps"), std::string::npos) << msg;
  }
  expect_error(std::string(kMinimal) + "[ \"grid\" ]\nx = 1\n", 9, "grid",
               "cannot redefine existing table");
}

TEST_F(CampaignFile, RejectsAnUnknownTopLevelKey) {
  expect_error(std::string(kMinimal) + "[extra]\nx = 1\n", 9, "extra", "unknown key");
}

TEST_F(CampaignFile, RejectsAnUnknownKeyInASection) {
  expect_error(std::string(kMinimal) + "[planner]\nrolout = \"random\"\n", 10, "planner.rolout",
               "unknown key (known: simulations, trajectories");
}

TEST_F(CampaignFile, RejectsAnUnknownTrainingKey) {
  expect_error(std::string(kMinimal) + "[training]\nepochs = 3\n", 10, "training.epochs",
               "unknown key");
}

TEST_F(CampaignFile, RejectsAnUnknownGridAxis) {
  expect_error(std::string(kMinimal) + "colour = [1]\n", 9, "grid.colour", "unknown grid axis");
}

TEST_F(CampaignFile, RejectsAWrongType) {
  expect_error("name = \"x\"\n[grid]\nmaps = \"5\"\nlr = [0.1]\nseed = [1]\narch = [\"bel\"]\n", 3,
               "grid.maps", "must be an array, got a string");
  expect_error(std::string(kMinimal) + "[planner]\nsimulations = 2.5\n", 10, "planner.simulations",
               "expected an integer, got a float");
  expect_error(std::string(kMinimal) + "[view]\nocclusion = 1\n", 10, "view.occlusion",
               "expected true or false, got an integer");
  expect_error("name = 3\n[grid]\nmaps = [5]\nlr = [0.1]\nseed = [1]\narch = [\"bel\"]\n", 1,
               "name", "expected a string, got an integer");
  expect_error(std::string(kMinimal) + "[training]\nmilestones = 30\n", 10, "training.milestones",
               "expected an array of integers");
}

TEST_F(CampaignFile, RejectsAWrongElementTypeOnTheElementsLine) {
  expect_error(
      "name = \"x\"\n[grid]\nmaps = [5,\n  \"ten\"]\nlr = [0.1]\nseed = [1]\narch = [\"bel\"]\n", 4,
      "grid.maps", "expected an integer, got a string");
}

TEST_F(CampaignFile, RejectsAnEmptyGridAxis) {
  expect_error("name = \"x\"\n[grid]\nmaps = [5]\nlr = []\nseed = [1]\narch = [\"bel\"]\n", 4,
               "grid.lr", "empty grid axis");
}

TEST_F(CampaignFile, RejectsANegativeOrZeroLearningRate) {
  expect_error(
      "name = \"x\"\n[grid]\nmaps = [5]\nlr = [0.1, -0.001]\nseed = [1]\narch = [\"bel\"]\n", 4,
      "grid.lr", "must be > 0, got -0.001");
  expect_error("name = \"x\"\n[grid]\nmaps = [5]\nlr = [0]\nseed = [1]\narch = [\"bel\"]\n", 4,
               "grid.lr", "must be > 0");
}

TEST_F(CampaignFile, RejectsDuplicateValuesNamingTheFirstLine) {
  expect_error(
      "name = \"x\"\n[grid]\nmaps = [5]\nlr = [0.001,\n 1e-3]\nseed = [1]\narch = [\"bel\"]\n", 5,
      "grid.lr", "duplicate value 0.001 (also on line 4)");
  expect_error(
      "name = \"x\"\n[grid]\nmaps = [5]\nlr = [0.1]\nseed = [1]\narch = [\"bel\", \"bel\"]\n", 6,
      "grid.arch", "duplicate value \"bel\"");
}

TEST_F(CampaignFile, RejectsAMissingRequiredKey) {
  expect_error("[grid]\nmaps = [5]\nlr = [0.1]\nseed = [1]\narch = [\"bel\"]\n", 1, "name",
               "required");
  expect_error("name = \"x\"\n[grid]\nmaps = [5]\nlr = [0.1]\narch = [\"bel\"]\n", 2, "grid.seed",
               "required grid axis is missing");
  expect_error("name = \"x\"\n", 1, "grid", "required table [grid] is missing");
}

TEST_F(CampaignFile, RejectsUnknownNames) {
  expect_error(std::string(kMinimal) + "[planner]\nrollout = \"greedy\"\n", 10, "planner.rollout",
               "unknown value \"greedy\" (valid: toward-sample, random)");
  expect_error("name = \"x\"\n[grid]\nmaps = [5]\nlr = [0.1]\nseed = [1]\narch = [\"belief\"]\n", 6,
               "grid.arch", "valid: bel, nobel");
  expect_error(std::string(kMinimal) + "distractors = [\"any-free\", \"nowhere\"]\n", 9,
               "grid.distractors", "unknown value \"nowhere\"");
}

TEST_F(CampaignFile, RejectsOutOfRangeSettings) {
  expect_error(std::string(kMinimal) + "[planner]\ndiscount = 1.5\n", 10, "planner.discount",
               "must be <= 1");
  expect_error(std::string(kMinimal) + "[training]\nl2 = -1e-4\n", 10, "training.l2",
               "must be >= 0");
  expect_error(std::string(kMinimal) + "test_agents = [0]\n", 9, "grid.test_agents",
               "must be >= 1, got 0");
  expect_error("name = \"x\"\n[grid]\nmaps = [0]\nlr = [0.1]\nseed = [1]\narch = [\"bel\"]\n", 3,
               "grid.maps", "must be >= 1");
  expect_error(
      "name = \"x\"\nroot_seed = -3\n[grid]\nmaps = [1]\nlr = [0.1]\nseed = [1]\narch = "
      "[\"bel\"]\n",
      2, "root_seed", "must be >= 0");
  expect_error(std::string(kMinimal) + "[analysis]\nalpha = 1.0\n", 10, "analysis.alpha",
               "must be < 1");
  expect_error(std::string(kMinimal) + "[planner]\ndetection = nan\n", 10, "planner.detection",
               "finite");
}

TEST_F(CampaignFile, RejectsASettingGivenBothAsAxisAndInItsSection) {
  expect_error(std::string(kMinimal) + "min_history = [0, 2]\n[training]\nmin_history = 1\n", 9,
               "grid.min_history", "also set in [training] on line 11");
}

TEST_F(CampaignFile, RejectsAnArrayValuedSettingAsAnAxis) {
  expect_error(std::string(kMinimal) + "milestones = [[1], [2]]\n", 9, "grid.milestones",
               "cannot be a grid axis");
}

TEST_F(CampaignFile, RejectsNonIncreasingMilestones) {
  expect_error(std::string(kMinimal) + "[training]\nmilestones = [30, 30]\n", 10,
               "training.milestones", "strictly increasing");
}

TEST_F(CampaignFile, RejectsSettingsThatContradictEachOther) {
  expect_error(std::string(kMinimal) + "[map]\nmin_segments = 4\nmax_segments = 3\n", 11,
               "map.max_segments", "must be >= min_segments (4), got 3");
  // The contradiction may come from an axis value: the message points at it.
  expect_error(std::string(kMinimal) + "max_columns = [6,\n 1]\n", 10, "map.max_columns",
               "must be >= min_columns (2), got 1");
  expect_error(std::string(kMinimal) + "[training]\nmin_epochs = 9\nmax_epochs = 5\n", 11,
               "training.max_epochs", "must be >= min_epochs");
  // One bound alone is held against the other's default.
  expect_error(std::string(kMinimal) + "[training]\nmin_epochs = 150\n", 10, "training.min_epochs",
               "must be <= max_epochs (100, its default), got 150");
  expect_error(std::string(kMinimal) + "[map]\nmax_segments = 1\n", 10, "map.max_segments",
               "must be >= min_segments (2), got 1");
  expect_error(std::string(kMinimal) + "[map]\nmin_free_fraction = 1.0\n", 10, "map",
               "min free fraction 1.000000 cannot be met");
  expect_error(std::string(kMinimal) + "[training]\nvalidation_maps = 5\n", 10,
               "training.validation_maps", "smallest grid.maps (5)");
  // The tables keep a seed as a 32-bit int.
  expect_error(std::string(kMinimal).replace(std::string(kMinimal).find("seed = [2, 1]"), 13,
                                             "seed = [2147483648]"),
               7, "grid.seed", "must be <= 2147483647");
}

// "[lo, lo + 1, ..., lo + n - 1]".
std::string int_list(int lo, int n) {
  std::string out = "[";
  for (int i = 0; i < n; ++i) out += (i ? ", " : "") + std::to_string(lo + i);
  return out + "]";
}

// Peak resident memory of this process so far, in bytes.
long peak_rss() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss * 1024L;
}

TEST_F(CampaignFile, AFiveAxisGridOf64ValuesIsRefusedWithinASecondBeforeAnyPointIsBuilt) {
  // 64^5 = 2^30 grid points from a 2 KB file (issue 28: 1 GB after 10 s).
  const std::string five = std::string(kMinimal) + "trajectories = " + int_list(1, 64) +
                           "\ndepth = " + int_list(1, 64) + "\nbatch = " + int_list(1, 64) +
                           "\npatience = " + int_list(1, 64) +
                           "\nmin_history = " + int_list(0, 64) + "\n";
  // 200^10 points: more than 2^64.
  std::string ten = five;
  for (const char* k : {"test_maps", "simulations", "step_cap", "max_epochs", "min_epochs"})
    ten += std::string(k) + " = " + int_list(1, 200) + "\n";
  const long rss = peak_rss();
  for (const auto& [text, count] :
       {std::pair<std::string, std::string>{five, "up to 21474836480 jobs"},
        std::pair<std::string, std::string>{ten, "up to more than 2^64 jobs"}}) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::string msg = error_of(text);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(s, 1.0) << msg;
    EXPECT_NE(msg.find("expands to " + count + ", more than --max-jobs 100000"), std::string::npos)
        << msg;
    // Raised, the same limit holds (and is named).
    EXPECT_THROW(parse_campaign(text, "c.toml", 1000000), InputError);
  }
  EXPECT_LT(peak_rss() - rss, 100L << 20) << "peak memory grew by more than 100 MB";
}

TEST_F(CampaignFile, AWorldSweepAboveMaxJobsIsRefusedFromItsAxisSizes) {
  // No trainer jobs, so job_count_bound alone says 0: the bound jobs count.
  const std::string text = "name = \"w\"\n[grid]\ntrajectories = " + int_list(1, 100) +
                           "\ndepth = " + int_list(1, 100) +
                           "\n[bound]\nwindow = " + int_list(1, 20) + "\nmap_sets = 10\n";
  const std::string msg = error_of(text);
  EXPECT_NE(msg.find("jobs, more than --max-jobs 100000"), std::string::npos) << msg;
  EXPECT_NO_THROW(parse_campaign(text, "c.toml", 0));  // 0: no limit
}

TEST_F(CampaignFile, EveryGridPointIsCheckedWithoutEnumeratingTheProductOfUnrelatedAxes) {
  // Six axes of 20 values: 6.4e7 grid points, but the checks relate the map's
  // axes with each other, the planner's with training.window, the trainer's
  // with each other: 3 x 400 points to check.
  const std::string axes = "max_segments = " + int_list(19, 20) +
                           "\nmin_segments = " + int_list(0, 20) + "\nbatch = " + int_list(1, 20) +
                           "\npatience = " + int_list(1, 20) + "\ndepth = " + int_list(1, 20) +
                           "\ntrajectories = " + int_list(1, 20) + "\n";
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_NO_THROW(parse_campaign(std::string(kMinimal) + axes, "c.toml", 0));
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
  // (parse_campaign without a job limit: the InputError's message, "" if none.)
  auto error_without_limit = [&](const std::string& extra) -> std::string {
    try {
      parse_campaign(std::string(kMinimal) + axes + extra, "c.toml", 0);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  // A contradiction within one group is still found in its combinations ...
  EXPECT_EQ(error_without_limit("max_columns = [1, 8]\nmin_columns = [0, 3]\n"),
            "c.toml:15: key 'map.max_columns': must be >= min_columns (3), got 1");
  // ... and so is one across sections: training.window against planner.step_cap.
  EXPECT_EQ(error_without_limit("window = [3, 20]\nstep_cap = [15, 60]\n"),
            "c.toml:15: key 'training.window': must be <= planner.step_cap (15), got 20");
}

TEST_F(CampaignFile, AnAxisOfAHundredThousandValuesIsCheckedForDuplicatesWithinASecond) {
  std::string text =
      "name = \"big\"\n[grid]\nlr = [0.001]\nseed = [1]\narch = [\"bel\"]\nmaps = [\n";
  for (int i = 1; i <= 100000; ++i) text += std::to_string(i) + ",\n";  // lines 7..100006
  text += "70,\n7]\n";                                                  // lines 100007, 100008
  const auto t0 = std::chrono::steady_clock::now();
  expect_error(text, 100007, "grid.maps", "duplicate value 70 (also on line 76)");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
}

TEST_F(CampaignFile, DeeplyNestedKeysAndValuesAreRefusedNamingTheirLineBeforeTheTomlParser) {
  auto dotted = [](size_t parts) {
    std::string k = "a";
    for (size_t i = 1; i < parts; ++i) k += ".a";
    return k;
  };
  // A 50,000-part table header (100 KB) crashed toml++ with SIGSEGV (issue 28).
  for (const std::string& bad :
       {"[" + dotted(50000) + "]\n", "[[" + dotted(50000) + "]]\n",
        "[training]\n" + dotted(50000) + " = 1\n", "[training]\nx = {" + dotted(17) + " = 1}\n"}) {
    const std::string msg = error_of(std::string(kMinimal) + "# a comment\n" + bad);
    EXPECT_EQ(msg.rfind((dir_ / "c.toml").string() + ":" +
                            std::to_string(bad[0] == '[' && bad[1] != 't' ? 10 : 11) +
                            ": a key or table header of more than 16 dotted parts",
                        0),
              0u)
        << msg;
    EXPECT_LT(msg.size(), 300u) << msg;
  }
  std::string arrays = "x = ", tables = "x = ";
  for (int i = 0; i < 17; ++i) arrays += "[", tables += "{a = ";
  for (const std::string& deep : {arrays, tables}) {
    const std::string msg = error_of(std::string(kMinimal) + "[training]\n\n" + deep + "\n");
    EXPECT_EQ(msg, (dir_ / "c.toml").string() +
                       ":11: arrays or inline tables nested more than 16 deep (a campaign nests "
                       "3 levels at most)");
  }
  // Dots and brackets in values, strings, quoted keys and comments are not nesting.
  const std::string many = "." + dotted(40) + "[[[[[[[[[[[[[[[[[[{{{{{{{{{{{{{{{{{{{";
  const Campaign c = load_campaign(write(
      std::string(kMinimal).replace(0, 13,
                                    "name = \"tiny\"\ndescription = \"\"\"" + many + "\n\\\"\"\"" +
                                        many + "\"\"\"\" # " + many + "\n# " + many)));
  EXPECT_EQ(c.description, many + "\n\"\"\"" + many + "\"");
  expect_error(std::string(kMinimal) + "[training]\n\"" + dotted(30) + "\" = '" + many + "'\n", 10,
               "training." + dotted(30), "unknown key");
}

TEST_F(CampaignFile, ValuesThatFailEveryAttemptOfTheirJobsAreRefusedAtTheirLine) {
  // l1 = 1e308 failed every trainer attempt: "value cannot be converted to
  // type float without overflow" (issue 28). Every float of [training] must fit
  // a float, in its section and as an axis.
  const std::string too_big = "must be at most 3.4028234663852886e+38 in magnitude";
  expect_error(std::string(kMinimal) + "[training]\nl1 = 1e308\n", 10, "training.l1",
               too_big +
                   " (the largest float: the trainer computes in single precision), got "
                   "1e+308");
  expect_error(std::string(kMinimal) + "l2 = [0.1,\n 1e300]\n", 10, "grid.l2", too_big);
  EXPECT_NO_THROW(load_campaign(write(std::string(kMinimal) + "[training]\nl1 = 3.4e38\n")));
  // Walls that no map can leave room for: every planner failed after 10,000
  // maps ("no connected map").
  const std::string walls =
      "min segments and columns cannot be met: 1000 wall segments and 1000 "
      "columns on 81 interior cells leave the 41 free cells";
  expect_error(std::string(kMinimal) +
                   "[map]\nmin_segments = 1000\nmax_segments = 1000\nmin_columns = 1000\n"
                   "max_columns = 1000\n",
               12, "map", walls);
  expect_error(std::string(kMinimal) +
                   "[map]\nmin_segments = 1000\nmax_segments = 1000\n"
                   "max_columns = 1000\n",
               10, "map", "1000 wall segments and 2 columns on 81 interior cells");
  expect_error(std::string(kMinimal) + "max_columns = [1000]\nmin_columns = [2,\n 1000]\n", 11,
               "map", "1 in 10^");
  // Many walls are fine where the interior has room for them.
  EXPECT_NO_THROW(load_campaign(write(std::string(kMinimal) +
                                      "[map]\nwidth = 64\nheight = 64\nmin_columns = 1000\n"
                                      "max_columns = 1000\n")));
}

TEST_F(CampaignFile, HugeKeysAndValuesAreEchoedCutTo80CharactersWithTheirLength) {
  // A 500 KB key or value was echoed whole (issue 28).
  const std::string big(500000, 'x'), shown = std::string(77, 'x') + "... (";
  struct Case {
    std::string text;
    std::string says;  // in the message, after the cut value
  };
  const std::vector<Case> cases = {
      {std::string(kMinimal) + "[planner]\n" + big + " = 1\n",
       "planner." + std::string(69, 'x') + "... (500008 characters)': unknown key"},
      {std::string(kMinimal) + big + " = [1]\n",
       "grid." + std::string(72, 'x') + "... (500005 characters)': unknown grid axis"},
      {big + " = 1\n" + kMinimal, shown + "500000 characters)': unknown key"},
      {std::string(kMinimal) + "[planner]\nrollout = \"" + big + "\"\n",
       "unknown value \"" + shown + "500000 characters)\" (valid: toward-sample, random)"},
      {std::string(kMinimal) + "[bound]\nconditions = [\"" + big + "\"]\n",
       "'" + shown + "500000 characters)'"},
      {std::string(kMinimal) + "rollout = [\"random\", \"random\"]\n",
       "duplicate value \"random\" (also on line 9)"},
  };
  for (const Case& c : cases) {
    const std::string msg = error_of(c.text);
    EXPECT_NE(msg.find(c.says), std::string::npos) << msg.substr(0, 2000);
    EXPECT_LT(msg.size(), 600u) << msg.substr(0, 2000);
  }
  // A cut never splits a UTF-8 character.
  EXPECT_EQ(echo_text(std::string(76, 'a') + "\xc3\xa9" + big),
            std::string(76, 'a') + "... (500078 characters)");
  EXPECT_EQ(echo_text(std::string(80, 'a')), std::string(80, 'a'));
}

TEST_F(CampaignFile, AnOldKeySpellingIsRefusedNamingTheNewKey) {
  expect_error(std::string(kMinimal) + "[training]\nreg_reduction = \"sum\"\n", 10,
               "training.reg_reduction", "renamed: write training.reduction");
  expect_error(std::string(kMinimal) + "[training]\nval_maps = 1\n", 10, "training.val_maps",
               "renamed: write training.validation_maps");
  expect_error(std::string(kMinimal) + "val_maps = [1, 2]\n", 9, "grid.val_maps",
               "renamed: write training.validation_maps");
}

TEST_F(CampaignFile, RejectsABadCampaignName) {
  expect_error("name = \"a b\"\n[grid]\nmaps = [5]\nlr = [0.1]\nseed = [1]\narch = [\"bel\"]\n", 1,
               "name", "letters, digits");
}

TEST_F(CampaignFile, DiffNamesChangedAddedAndRemovedKeys) {
  const Campaign a = load_campaign(write(kMinimal, "a.toml"));
  const Campaign b =
      load_campaign(write(std::string(kMinimal) + "min_history = [0, 2]\n[training]\nl1 = 0.01\n"
                                                  "[planner]\ntrajectories = 5\n",
                          "b.toml"));
  const auto d = diff_specs(a.canonical(), b.canonical());
  ASSERT_EQ(d.size(), 3u);
  EXPECT_EQ(d[0], "grid.min_history: (absent) -> [0,2]");
  EXPECT_EQ(d[1], "planner.trajectories: 30 -> 5");
  EXPECT_EQ(d[2], "training.l1: (absent) -> 0.01");
  EXPECT_TRUE(diff_specs(a.canonical(), a.canonical()).empty());
  EXPECT_EQ(diff_specs(b.canonical(), a.canonical())[0], "grid.min_history: [0,2] -> (absent)");
}

TEST_F(CampaignFile, TheCheckedInCampaignsLoad) {
  const Campaign quick = load_campaign(std::string(TOM_SOURCE_DIR) + "/campaigns/quick.toml");
  EXPECT_EQ(quick.archs, (std::vector<std::string>{"bel", "nobel"}));
  EXPECT_EQ(quick.maps.size(), 2u);
  const Campaign paper = load_campaign(std::string(TOM_SOURCE_DIR) + "/campaigns/paper.toml");
  EXPECT_EQ(paper.maps, (std::vector<int>{5, 10, 15, 20, 25, 30, 60, 120, 300}));
  EXPECT_EQ(paper.lr, (std::vector<double>{0.00015, 0.0003, 0.0005, 0.00075, 0.0009, 0.001}));
  EXPECT_EQ(paper.seeds.size(), 18u);
  EXPECT_EQ(paper.test_agents, (std::vector<int>{25, 50, 150, 250}));
}

// Every campaign file shipped in campaigns/ (the experiments docs/fidelity.md
// cites) still loads and expands: a renamed key must not strand one.
TEST_F(CampaignFile, EveryShippedCampaignFileLoadsAndExpandsToJobs) {
  int files = 0;
  for (const auto& e :
       std::filesystem::directory_iterator(std::string(TOM_SOURCE_DIR) + "/campaigns")) {
    if (e.path().extension() != ".toml") continue;
    ++files;
    SCOPED_TRACE(e.path().string());
    const Campaign c = load_campaign(e.path().string());
    EXPECT_FALSE(expand_jobs(c).empty());
  }
  EXPECT_GE(files, 8);
}

// A world sweep: planner and bound jobs only (docs/campaigns.md "World sweeps").
const char* kWorld = R"(name = "world"
root_seed = 3

[grid]
min_free_fraction = [0.6, 0.4]
detection = [0.8]

[bound]
window = [5, 2]
include_final = [true, false]
placements = 2
map_sets = 3
vary = "one-at-a-time"
)";

TEST_F(CampaignFile, AWorldSweepHasNoTrainingAxesAndCarriesItsBoundTable) {
  const Campaign c = load_campaign(write(kWorld));
  EXPECT_FALSE(c.trains());
  EXPECT_TRUE(c.test_agents.empty());
  EXPECT_TRUE(c.bound.present);
  EXPECT_EQ(c.bound.window, (std::vector<int>{2, 5}));
  EXPECT_EQ(c.bound.include_final, (std::vector<bool>{false, true}));
  EXPECT_EQ(c.bound.placement_seeds, (std::vector<uint64_t>{1, 2}));
  EXPECT_EQ(c.bound.map_sets, 3);
  EXPECT_TRUE(c.bound.one_at_a_time);
  const auto spec = c.canonical();
  EXPECT_EQ(spec["bound"]["vary"], "one-at-a-time");
  EXPECT_EQ(campaign_from_spec(spec).canonical(), spec);
  // Defaults first, then each axis value alone, axes by name.
  const auto points = world_points(c);
  ASSERT_EQ(points.size(), 1u + 1 + 2 + 2 + 2);
  EXPECT_TRUE(points[0].empty());
  EXPECT_EQ(points[1].at("detection"), 0.8);
  EXPECT_EQ(points[2].at("min_free_fraction"), 0.4);
  EXPECT_EQ(points[4].at("window"), 2);
  EXPECT_EQ(points[7].at("include_final"), true);
}

TEST_F(CampaignFile, ACampaignWithoutBoundKeepsItsSpecAndHash) {
  const Campaign c = load_campaign(write(kMinimal));
  EXPECT_TRUE(c.trains());
  EXPECT_FALSE(c.canonical().contains("bound"));
  // All combinations for a training campaign's bound jobs.
  const Campaign b = load_campaign(write(std::string(kMinimal) +
                                         "rollout = [\"random\", \"toward-sample\"]\n[bound]\n"
                                         "window = [3, 4]\n"));
  EXPECT_EQ(world_points(b).size(), 4u);
}

TEST_F(CampaignFile, RejectsACampaignThatAsksForNeitherTrainingNorBounds) {
  expect_error("name = \"x\"\n\n[grid]\nmin_free_fraction = [0.5]\n", 3, "grid",
               "asks for neither training (grid.maps, grid.lr, grid.seed, grid.arch) nor bounds");
  // A [bound] table alone is a world sweep at the defaults.
  EXPECT_TRUE(load_campaign(write("name = \"x\"\n[bound]\nwindow = 3\n")).bound.present);
}

TEST_F(CampaignFile, ReadingsThatCannotWorkAreRefusedAtTheirLineNamingTheSetting) {
  const std::string train =
      "name = \"r\"\n[grid]\nmaps = [5]\nlr = [0.001]\nseed = [1]\n"
      "arch = [\"bel\"]\n";
  expect_error(train + "[planner]\npad_to = 10\n", 8, "planner.pad_to",
               "pad_to must be 0 or in step_cap");
  expect_error(train + "[training]\nrest = \"gone\"\n", 8, "training.rest", "gone");
  expect_error(train + "[training]\ninput_action = \"next\"\n", 8, "training.input_action", "next");
  const std::string head = "name = \"w\"\n[bound]\n";
  expect_error(head + "combinations = [ { pad_to = 15 } ]\n", 3, "planner.pad_to",
               "pad_to must be 0 or in step_cap");
  expect_error(head + "combinations = [ { lr = 0.1 } ]\n", 3, "bound.combinations.lr",
               "a combination holds");
  expect_error(head + "combinations = [ { rest = \"gone\" } ]\n", 3, "bound.combinations.rest",
               "unknown value \"gone\"");
  expect_error(head + "combinations = []\n", 3, "bound.combinations", "non-empty array");
  expect_error(head + "sample_set = [\"every\", \"most\"]\n", 3, "bound.sample_set",
               "unknown value \"most\"");
  // A combination is a world point of its own; SPEC's readings stay out of its jobs.
  const Campaign c = load_campaign(
      write(head + "vary = \"one-at-a-time\"\ncombinations = [ { pad_to = 15, step_cap = 15, "
                   "rest = \"absent\" }, { input_action = \"current\" } ]\n"));
  ASSERT_EQ(c.bound.combinations.size(), 2u);
  const auto points = world_points(c);
  ASSERT_EQ(points.size(), 3u);  // the defaults, then each combination
  EXPECT_TRUE(points[0].empty());
  EXPECT_EQ(points[1].at("pad_to"), 15);
  EXPECT_EQ(points[2].at("input_action"), "current");
  int readings = 0;
  for (const Job& j : expand_jobs(c)) {
    if (j.kind != JobKind::kBound) continue;
    const BoundJob b = bound_job(j.descriptor);
    if (b.point.empty()) {
      EXPECT_FALSE(j.descriptor.contains("readings")) << j.descriptor.dump();
    }
    readings += b.readings.contains("rest") || b.readings.contains("input_action");
  }
  EXPECT_EQ(readings, 2);
}

TEST_F(CampaignFile, RejectsUnknownAndIllTypedBoundKeysWithTheirLine) {
  const std::string head = "name = \"w\"\n[bound]\n";
  expect_error(head + "windows = [3]\n", 3, "bound.windows",
               "unknown key (known: window, include_final, distractors, min_history, "
               "placements, map_sets, conditions, vary, input_action, sample_set, visible, rest, "
               "combinations)");
  expect_error(head + "window = \"5\"\n", 3, "bound.window", "expected an integer, got a string");
  expect_error(head + "window = [3, 0]\n", 3, "bound.window", "must be >= 1, got 0");
  expect_error(head + "window = [3, 3]\n", 3, "bound.window", "duplicate value 3");
  expect_error(head + "include_final = 1\n", 3, "bound.include_final", "expected true or false");
  expect_error(head + "distractors = \"near\"\n", 3, "bound.distractors",
               "unknown value \"near\" (valid: avoid-visited, any-free, seen-empty)");
  expect_error(head + "conditions = [\"global\", \"neglected-4-seen\"]\n", 3, "bound.conditions",
               "unknown condition 'neglected-4-seen'");
  // The bound's own parser decides: what a campaign accepts, its jobs accept.
  expect_error(head + "conditions = [\"agent-0\"]\n", 3, "bound.conditions", "agent-S needs S > 0");
  expect_error(head + "conditions = [\"agent-0250\"]\n", 3, "bound.conditions",
               "unknown condition 'agent-0250'");
  expect_error(head + "conditions = [\"agent-999\"]\n", 3, "bound.conditions",
               "agent-999: the campaign makes no test trajectories with 999 simulations");
  expect_error(head + "conditions = [\"global\", \"all\"]\n", 3, "bound.conditions",
               "\"all\" already means every condition");
  expect_error(head + "min_history = [0, 500]\n", 3, "bound.min_history",
               "must be <= planner.step_cap (60)");
  expect_error(head + "placements = 0\n", 3, "bound.placements", "must be >= 1");
  expect_error(head + "map_sets = 2.5\n", 3, "bound.map_sets", "expected an integer");
  expect_error(head + "vary = \"sometimes\"\n", 3, "bound.vary",
               "unknown value \"sometimes\" (valid: all-combinations, one-at-a-time)");
  expect_error(head + "window = 70\n", 3, "bound.window", "must be <= planner.step_cap (60)");
}

TEST_F(CampaignFile, AWorldSweepRefusesWhatOnlyTrainingUses) {
  expect_error(std::string(kWorld) + "[training]\nl1 = 0.1\n", 14, "training",
               "a world sweep (no grid.maps, grid.lr, grid.seed, grid.arch) trains nothing");
  expect_error("name = \"w\"\n[grid]\nwindow = [3, 4]\n[bound]\n", 3, "grid.window",
               "a world sweep trains nothing");
  expect_error("name = \"w\"\n[grid]\ntest_agents = [25]\n[bound]\n", 3, "grid.test_agents",
               "sweep grid.simulations instead");
  expect_error(std::string(kMinimal) + "[bound]\nvary = \"one-at-a-time\"\n", 10, "bound.vary",
               "is for world sweeps");
  expect_error("name = \"w\"\n[grid]\nmax_segments = [1, 4]\n[bound]\nvary = \"one-at-a-time\"\n",
               3, "map.max_segments", "must be >= min_segments (2), got 1");
}

TEST(CampaignDocs, DocsCampaignsMdHoldsTheGeneratedTableOfEverySection) {
  const std::string text = test::slurp(std::string(TOM_SOURCE_DIR) + "/docs/campaigns.md");
  ASSERT_FALSE(text.empty());
  for (const char* section : {"planner", "map", "view", "training"}) {
    const std::string table = settings_markdown(section);
    EXPECT_NE(table.find("| `"), std::string::npos) << section << " has no keys";
    EXPECT_NE(text.find(table), std::string::npos)
        << "docs/campaigns.md: replace the [" << section << "] key table with\n"
        << table;
  }
}

}  // namespace
}  // namespace tom::coord
