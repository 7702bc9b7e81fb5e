#include "coordinator/analysis/bounds.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "sim/base/error.h"

namespace tom::coord {
namespace {

using nlohmann::json;

// What sps::observer_bound returns for one seed (sps/api.h), with an empty condition
// and an empty phase whose means are null.
json observer_json(uint64_t seed, double global) {
  return json{{"conditions",
               {{"global",
                 {{"samples", 100},
                  {"skipped", 0},
                  {"bound", global},
                  {"bound_history", 0.75},
                  {"bound_agnostic", 0.4375},
                  {"ceiling", 0.875},
                  {"motion", 0.4},
                  {"phases",
                   {{"unseen", {{"samples", 80}, {"bound", 0.5}, {"bound_history", 0.625}}},
                    {"final", {{"samples", 0}, {"bound", nullptr}, {"bound_history", nullptr}}}}}}},
                {"aligned-3-unseen",
                 {{"samples", 0},
                  {"skipped", 12},
                  {"bound", nullptr},
                  {"bound_history", nullptr},
                  {"bound_agnostic", nullptr},
                  {"ceiling", nullptr},
                  {"motion", nullptr},
                  {"phases", json::object()}}}}},
              {"seed", seed},
              {"window", 5},
              {"include_final", true},
              {"min_history", 0},
              {"distractors", "any-free"},
              {"train_simulations", 250}};
}

std::string error_of(const json& payload) {
  try {
    check_bound_payload(payload);
  } catch (const tom::InputError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(Bounds, PayloadMarksEmptyEntriesInsteadOfWritingNull) {
  const json p = bound_payload({observer_json(1, 0.5), observer_json(2, 0.52)});
  ASSERT_EQ(p["bounds"].size(), 2u);
  const json& empty = p["bounds"][0]["conditions"]["aligned-3-unseen"];
  EXPECT_TRUE(empty["empty"].get<bool>());
  EXPECT_FALSE(empty.contains("bound"));
  EXPECT_FALSE(empty.contains("motion"));
  const json& final_phase = p["bounds"][0]["conditions"]["global"]["phases"]["final"];
  EXPECT_TRUE(final_phase["empty"].get<bool>());
  EXPECT_FALSE(final_phase.contains("bound_history"));
  EXPECT_EQ(p.dump().find("null"), std::string::npos);
  EXPECT_EQ(error_of(p), "(accepted)");
}

TEST(Bounds, CheckNamesThePathOfTheFirstBadValue) {
  const json good = bound_payload({observer_json(1, 0.5)});
  json with_null = good;
  with_null["bounds"][0]["conditions"]["global"]["bound"] = nullptr;
  EXPECT_EQ(error_of(with_null),
            "bound result: (payload).bounds[0].conditions.global.bound: null where a value "
            "belongs");
  json too_big = good;
  too_big["bounds"][0]["conditions"]["global"]["phases"]["unseen"]["bound"] = 1.25;
  EXPECT_EQ(error_of(too_big),
            "bound result: bounds[0].conditions.global.phases.unseen.bound: expected a share in "
            "[0, 1]");
  json unmarked = good;
  unmarked["bounds"][0]["conditions"]["aligned-3-unseen"].erase("empty");
  EXPECT_EQ(error_of(unmarked),
            "bound result: bounds[0].conditions.aligned-3-unseen: no samples but not marked "
            "\"empty\": true");
  json missing = good;
  missing["bounds"][0]["conditions"]["global"].erase("bound_history");
  EXPECT_EQ(error_of(missing), "bound result: bounds[0].conditions.global.bound_history: missing");
  EXPECT_EQ(error_of(json{{"bounds", json::array()}}),
            "bound result: bounds: expected a non-empty array");
  EXPECT_EQ(error_of(json::array()), "bound result: (payload): not an object");
}

TEST(Bounds, RecordsCarryEveryConditionAndPhaseOfEverySeed) {
  const json desc = {{"kind", "bound"},       {"point", {{"detection", 0.8}}}, {"map_set", 2},
                     {"include_final", true}, {"distractors", "any-free"},     {"min_history", 0}};
  const auto recs = bound_records_from(
      "job-b", desc, bound_payload({observer_json(1, 0.5), observer_json(2, 0.5)}));
  ASSERT_EQ(recs.size(), 2u);
  EXPECT_EQ(recs[1].seed, 2u);
  EXPECT_EQ(recs[0].map_set, 2);
  EXPECT_EQ(recs[0].point, (json{{"detection", 0.8}}));
  EXPECT_EQ(recs[0].bound.at("global@unseen"), 0.5);
  EXPECT_EQ(recs[0].bound_history.at("global"), 0.75);
  EXPECT_EQ(recs[0].bound_agnostic.at("global"), 0.4375);
  EXPECT_EQ(recs[0].ceiling.at("global"), 0.875);
  EXPECT_EQ(recs[0].ceiling.count("global@unseen"), 0u);  // not reported: absent
  EXPECT_EQ(recs[0].samples.at("aligned-3-unseen"), 0);
  EXPECT_EQ(recs[0].bound.count("aligned-3-unseen"), 0u);
  EXPECT_EQ(recs[0].bound.count("global@final"), 0u);
  json bad = bound_payload({observer_json(1, 0.5)});
  bad["bounds"][0]["seed"] = "one";
  EXPECT_THROW(bound_records_from("job-c", desc, bad), tom::InputError);
}

TEST(Bounds, WorldRowsAverageSeedsWithinAMapSetThenSpreadOverMapSets) {
  std::vector<BoundRecord> recs;
  // Map set s, placement seed p: bound 0.5 + 0.125 s + 0.0625 (p - 1), exact in binary.
  for (const json& point : {json::object(), json{{"window", 3}}})
    for (int s = 0; s < 3; ++s)
      for (uint64_t p = 1; p <= 2; ++p) {
        BoundRecord r;
        r.point = point;
        r.map_set = s;
        r.seed = p;
        r.window = point.value("window", 5);
        r.bound["global"] = 0.5 + 0.125 * s + 0.0625 * static_cast<double>(p - 1);
        r.bound_history["global"] = 0.9;
        r.samples["global"] = 1000 + 10 * s;
        recs.push_back(r);
      }
  const auto rows = build_world_table(recs);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].label, "defaults");
  EXPECT_EQ(rows[1].label, "window=3");
  EXPECT_EQ(rows[1].window, 3);
  EXPECT_EQ(rows[0].map_sets, 3);
  const Spread& g = rows[0].bound.at("global");
  EXPECT_EQ(g.n, 3);
  EXPECT_EQ(g.mean, 65.625);  // (53.125 + 65.625 + 78.125) / 3
  EXPECT_EQ(*g.sd, 12.5);
  EXPECT_NEAR(rows[0].samples, 1010.0, 1e-9);
  EXPECT_EQ(format_spread(g), "65.62 ± 12.50");
  const std::string md = render_world_markdown(rows);
  EXPECT_NE(md.find("## World sweep: ideal-observer bound"), std::string::npos);
  EXPECT_NE(md.find("| window=3 "), std::string::npos);
  EXPECT_NE(md.find("phase-oracle"), std::string::npos);
  EXPECT_NE(md.find("the ceiling is the history observer not told the phase"), std::string::npos);
  EXPECT_NE(md.find("exact Bayes optimum only when detection = 1"), std::string::npos);
  const std::string csv = render_world_csv(rows);
  EXPECT_NE(csv.find("defaults,{},5,true,any-free,0,global,,window,65.625,12.5,3,1010\n"),
            std::string::npos)
      << csv;
  EXPECT_NE(csv.find("\"{\"\"window\"\":3}\",3,true,any-free,0,global,,history,90,0,3,1010\n"),
            std::string::npos)
      << csv;
  EXPECT_TRUE(build_world_table({}).empty());
  EXPECT_EQ(render_world_markdown({}), "");
}

}  // namespace
}  // namespace tom::coord
