#include "coordinator/adaptive/plan.h"

#include <array>
#include <cmath>
#include <functional>

#include <gtest/gtest.h>

#include "coordinator/campaign/jobs.h"
#include "sim/base/rng.h"

namespace tom::coord {
namespace {

std::string campaign_text(const std::string& adaptive) {
  return "name = \"ad\"\nroot_seed = 1\n[grid]\nmaps = [5]\n"
         "lr = [0.0001, 0.0005, 0.001, 0.005]\nseed = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]\n"
         "arch = [\"bel\", \"nobel\"]\n" +
         adaptive;
}

const char* kBoth =
    "[adaptive]\nlr = \"halving\"\nrung_seeds = 3\nseeds = \"sequential\"\nlooks = [6, 12]\n";

// What a trainer run of a job gives: (validation, test global, test hidden).
using Outcome = std::function<std::array<double, 3>(const TrainJob&)>;

RunRecord record(const Job& j, const Outcome& f) {
  const TrainJob t = train_job(j.descriptor);
  const auto [val, global, hidden] = f(t);
  RunRecord r;
  r.job_id = j.id;
  r.arch = t.arch;
  r.lr = t.lr;
  r.maps = t.maps;
  r.seed = static_cast<int>(t.seed);
  r.params = {{"arch", t.arch}, {"lr", format_double(t.lr)}, {"maps", std::to_string(t.maps)}};
  r.val_accuracy = val;
  r.accuracy = {{"global", global}, {"hidden", hidden}};
  r.samples = {{"global", 1000}, {"hidden", 300}};
  return r;
}

struct Played {
  Campaign c;
  std::vector<Job> jobs;
  std::map<std::string, RunRecord> results;
  AdaptivePlan plan;
  int rounds = 0;
};

// Plays the coordinator: runs every missing wanted job, plans again, until complete.
Played drive(const std::string& text, const Outcome& f) {
  Played r;
  r.c = parse_campaign(text, "test.toml");
  r.jobs = expand_jobs(r.c);
  std::map<std::string, const Job*> by_id;
  for (const Job& j : r.jobs) by_id[j.id] = &j;
  for (r.plan = plan_adaptive(r.c, r.jobs, r.results); !r.plan.complete;
       r.plan = plan_adaptive(r.c, r.jobs, r.results)) {
    EXPECT_FALSE(r.plan.missing.empty()) << "an incomplete plan must ask for something";
    if (r.plan.missing.empty() || ++r.rounds > 50) break;
    for (const std::string& id : r.plan.missing) r.results[id] = record(*by_id.at(id), f);
  }
  return r;
}

// Validation peaks at lr 0.001; bel and nobel identical (no effect).
std::array<double, 3> null_effect(const TrainJob& t) {
  const double val = 0.6 - std::abs(std::log10(t.lr) + 3) * 0.05;
  return {val, 0.7, 0.5};
}

TEST(AdaptivePlan, ACampaignStartsWithEveryRateAtTheFirstRungsSeeds) {
  const Campaign c = parse_campaign(campaign_text(kBoth), "t.toml");
  const auto jobs = expand_jobs(c);
  const AdaptivePlan p = plan_adaptive(c, jobs, {});
  EXPECT_EQ(p.trainer_jobs, 4 * 12 * 2);
  EXPECT_EQ(p.trainer_wanted, 4 * 3 * 2);
  EXPECT_FALSE(p.complete);
  ASSERT_EQ(p.halving.size(), 2u);
  EXPECT_EQ(p.halving[0].rungs.size(), 1u);
  EXPECT_EQ(p.halving[0].rungs[0].seeds, 3);
}

TEST(AdaptivePlan, HalvingKeepsTheBetterHalfOnValidationUntilOneRateIsLeft) {
  const Played r = drive(campaign_text(kBoth), null_effect);
  ASSERT_TRUE(r.plan.complete);
  for (const HalvingGroup& h : r.plan.halving) {
    ASSERT_TRUE(h.chosen);
    EXPECT_DOUBLE_EQ(*h.chosen, 0.001);
    ASSERT_EQ(h.rungs.size(), 2u);  // 4 rates x 3 seeds, then 2 rates x 6 seeds
    EXPECT_EQ(h.rungs[1].seeds, 6);
    EXPECT_EQ(h.rungs[1].rates.size(), 2u);
  }
}

TEST(AdaptivePlan, TiesGoToTheSmallerRate) {
  const Played r = drive(campaign_text(kBoth), [](const TrainJob&) {
    return std::array<double, 3>{0.5, 0.7, 0.5};
  });
  ASSERT_TRUE(r.plan.complete);
  for (const HalvingGroup& h : r.plan.halving) EXPECT_DOUBLE_EQ(*h.chosen, 0.0001);
}

TEST(AdaptivePlan, TestAccuracyNeverChoosesTheRate) {
  // Validation favours 0.0005, the test sets favour 0.005.
  const Played r = drive(campaign_text(kBoth), [](const TrainJob& t) {
    return std::array<double, 3>{t.lr == 0.0005 ? 0.6 : 0.5, t.lr == 0.005 ? 0.9 : 0.7, 0.5};
  });
  for (const HalvingGroup& h : r.plan.halving) EXPECT_DOUBLE_EQ(*h.chosen, 0.0005);
}

TEST(AdaptivePlan, CellsWithoutAnEffectStopForFutilityAtTheFirstLook) {
  const Played r = drive(campaign_text(kBoth), null_effect);
  ASSERT_EQ(r.plan.looks.size(), 1u);
  const LookGroup& l = r.plan.looks[0];
  EXPECT_TRUE(l.stopped);
  EXPECT_EQ(l.looks_done, 1);
  EXPECT_EQ(l.seeds, 6);
  ASSERT_FALSE(l.cells.empty());
  for (const CellDecision& c : l.cells) {
    EXPECT_EQ(c.decision, "futile") << c.table;
    EXPECT_EQ(c.look, 1);
  }
  // Rung 1: 4 x 3, rung 2: 2 more rates x 3 more seeds; per arch.
  EXPECT_EQ(r.plan.trainer_wanted, 2 * (12 + 6));
}

TEST(AdaptivePlan, ALargeEffectIsSignificantAtTheFirstLookWhoseBoundaryItCrosses) {
  const Played r = drive(campaign_text(kBoth), [](const TrainJob& t) {
    tom::sim::Rng rng(t.seed * 7 + (t.arch == "bel"));
    const double noise = 0.002 * (rng.uniform() - 0.5);
    return std::array<double, 3>{0.5, 0.7 + (t.arch == "bel" ? 0.05 : 0) + noise,
                                 0.5 + (t.arch == "bel" ? 0.05 : 0) + noise};
  });
  ASSERT_TRUE(r.plan.complete);
  const LookGroup& l = r.plan.looks[0];
  for (const CellDecision& c : l.cells) {
    EXPECT_EQ(c.decision, "significant") << c.table;
    EXPECT_EQ(c.look, 1);
    EXPECT_GT(*c.diff, 4.0);
    ASSERT_TRUE(c.p_adjusted);
    EXPECT_LE(*c.p_adjusted, r.plan.bounds.spent[0] + 1e-12);
  }
}

TEST(AdaptivePlan, AnUndecidedCellRunsToTheMaximumAndEndsNotSignificant) {
  // A small noisy effect: not futile at look 1, not significant at look 2.
  const Played r = drive(campaign_text(kBoth), [](const TrainJob& t) {
    static const double d[12] = {1.2, -0.4, 0.9, 0.3, 1.1, -0.2, -0.9, 0.1, -1.0, 0.2, -1.1, 0.0};
    const double bel = t.arch == "bel" ? d[t.seed - 1] / 100 : 0;
    return std::array<double, 3>{0.5, 0.7 + bel, 0.5};
  });
  ASSERT_TRUE(r.plan.complete);
  const LookGroup& l = r.plan.looks[0];
  EXPECT_EQ(l.looks_done, 2);
  EXPECT_EQ(l.seeds, 12);
  for (const CellDecision& c : l.cells) {
    if (c.table == "global") {
      EXPECT_EQ(c.decision, "not significant");
    }
  }
}

TEST(AdaptivePlan, TheDecisionsFollowFromTheResultsAloneWhateverElseTheLedgerHolds) {
  const Played r = drive(campaign_text(kBoth), null_effect);
  // Every job of the full grid has a result: the replay's situation.
  std::map<std::string, RunRecord> full = r.results;
  for (const Job& j : r.jobs)
    if (j.kind == JobKind::kTrain && !full.count(j.id)) {
      full[j.id] = record(j, [](const TrainJob&) { return std::array<double, 3>{0.99, 0.1, 0.1}; });
    }
  const AdaptivePlan replay = plan_adaptive(r.c, r.jobs, full);
  EXPECT_EQ(replay.wanted, r.plan.wanted);
  EXPECT_TRUE(replay.complete);
  EXPECT_EQ(render_adaptive_markdown(replay), render_adaptive_markdown(r.plan));
  EXPECT_EQ(render_adaptive_csv(replay), render_adaptive_csv(r.plan));
}

TEST(AdaptivePlan, TheTablesUseOnlyTheChosenRatesRuns) {
  const Played r = drive(campaign_text(kBoth), null_effect);
  const auto records = plan_records(r.plan, r.results);
  ASSERT_EQ(records.size(), 2u * 6);
  for (const RunRecord& x : records) EXPECT_DOUBLE_EQ(x.lr, 0.001);
}

TEST(AdaptivePlan, ACampaignWithoutAnAdaptiveTableWantsEveryJob) {
  const Played r = drive(campaign_text(""), null_effect);
  EXPECT_TRUE(r.plan.complete);
  EXPECT_EQ(r.plan.trainer_wanted, r.plan.trainer_jobs);
  EXPECT_EQ(r.plan.wanted.size(), r.jobs.size());
}

TEST(AdaptivePlan, HalvingAloneRunsTheChosenRateWithEverySeed) {
  const Played r = drive(campaign_text("[adaptive]\nlr = \"halving\"\n"), null_effect);
  ASSERT_TRUE(r.plan.complete);
  // 4 x 3, then 2 x 6, then 1 x 12: 12 + 6 + 6 per arch.
  EXPECT_EQ(r.plan.trainer_wanted, 2 * (12 + 6 + 6));
  EXPECT_TRUE(r.plan.looks[0].cells.empty());
}

}  // namespace
}  // namespace tom::coord
