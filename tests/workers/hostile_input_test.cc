// Hostile input: every campaign file of tests/data/hostile/ (syntax, types,
// ranges, sizes, names, encodings; made by generate.py there) is refused by
// the real CLI with exit 2 and a message naming FILE:LINE; oversized grids
// and files are refused within a second, before anything is allocated.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <sstream>

#include "tests/workers/e2e_util.h"

namespace tom {
namespace {

const std::string kHostile = std::string(TOM_SOURCE_DIR) + "/tests/data/hostile";

TEST(HostileInput, EveryHostileCampaignFileExitsTwoNamingFileAndLine) {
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

TEST(HostileInput, AGridAboveMaxJobsIsRefusedWithinASecondUnlessRaised) {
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
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " jobs " + path, &out), 2) << out;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
  EXPECT_NE(out.find("expands to up to 10000200 jobs, more than --max-jobs 100000"), std::string::npos)
      << out;
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " coordinator " + path + " --db " + dir +
                        "/l.sqlite --domain 88 --dds-config local",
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

}  // namespace
}  // namespace tom
