// tests/workers/domains.h: the one allocation of test DDS domain ids.
#include "tests/workers/domains.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>

#include "tests/workers/e2e_util.h"

namespace {

namespace D = tom::test_domains;

TEST(TestDomains, TheCheckRefusesOverlappingRangesAndIdsPast231) {
  constexpr D::Range apart[] = {{"a", 10, 2}, {"b", 12, 3}, {"c", 231, 1}};
  constexpr D::Range overlap[] = {{"a", 10, 3}, {"b", 12, 1}};
  constexpr D::Range nested[] = {{"a", 10, 10}, {"b", 14, 2}};
  constexpr D::Range too_high[] = {{"a", 230, 3}};
  constexpr D::Range empty[] = {{"a", 5, 0}};
  static_assert(D::ranges_apart(apart));
  static_assert(!D::ranges_apart(overlap));
  static_assert(!D::ranges_apart(nested));
  static_assert(!D::ranges_apart(too_high));
  static_assert(!D::ranges_apart(empty));
  EXPECT_TRUE(D::ranges_apart(D::kAll));
}

TEST(TestDomains, AnIndexPastItsRangeThrowsInsteadOfLeakingIntoAnother) {
  EXPECT_EQ(D::kReassign[1], 69u);
  EXPECT_EQ(D::kReassign.arg(1), "69");
  EXPECT_THROW(static_cast<void>(D::kReassign[2]), std::out_of_range);
}

// Every test or benchmark file that joins a DDS domain takes its ids from
// domains.h, and every range names a file that exists.
TEST(TestDomains, EveryFileThatJoinsADomainTakesItsIdsFromTheHeader) {
  const std::filesystem::path root(TOM_SOURCE_DIR);
  std::set<std::string> owners;
  for (const D::Range& r : D::kAll) {
    const std::string file = std::string(r.owner).substr(0, std::string(r.owner).find(' '));
    EXPECT_TRUE(std::filesystem::exists(root / file)) << r.owner;
    owners.insert(file);
  }
  const std::regex joins(R"(--domain|Participant [a-z_0-9]+\(|Participant\(|"DOMAIN")");
  for (const char* dir : {"tests/workers", "tests/sps", "tests/coordinator", "bench"}) {
    for (const auto& e : std::filesystem::directory_iterator(root / dir)) {
      const std::string rel = std::string(dir) + "/" + e.path().filename().string();
      if (e.path().extension() != ".cc" || rel == "tests/workers/domains_test.cc") continue;
      const std::string text = tom::e2e::slurp(e.path().string());
      if (!std::regex_search(text, joins)) continue;
      EXPECT_NE(text.find("#include \"tests/workers/domains.h\""), std::string::npos) << rel;
      EXPECT_TRUE(owners.count(rel)) << rel << " has no range in tests/workers/domains.h";
    }
  }
}

}  // namespace
