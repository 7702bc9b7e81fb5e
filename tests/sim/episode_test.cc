#include "sim/episode.h"

#include <gtest/gtest.h>

#include "sim/base/error.h"

namespace tom::sim {
namespace {

struct World {
  Map map = generate_map(MapSettings{}, 21);
  FieldOfView view{map, ViewSettings{}};
};

TEST(Episode, RecordIsConsistentStepByStep) {
  World w;
  const int start = w.map.free_cells().front(), target = w.map.free_cells().back();
  Trajectory t = run_episode(w.map, w.view, PlannerSettings{}, EpisodeSettings{}, start, target, 5);
  const int T = t.steps();
  ASSERT_EQ(t.positions.size(), static_cast<size_t>(T + 1));
  ASSERT_EQ(t.seen.size(), static_cast<size_t>(T + 1));
  ASSERT_EQ(t.beliefs.size(), static_cast<size_t>(T + 1) * w.map.cells());
  EXPECT_EQ(t.positions.front(), start);
  EXPECT_TRUE(t.reached);
  EXPECT_EQ(t.positions.back(), target);
  for (int i = 0; i < T; ++i)
    EXPECT_EQ(w.map.step(t.positions[i], t.actions[i]), t.positions[i + 1]);
  for (int i = 0; i <= T; ++i) {
    double sum = 0.0;
    for (int c = 0; c < w.map.cells(); ++c) sum += t.belief(i, w.map.cells())[c];
    EXPECT_NEAR(sum, 1.0, 1e-5);
    if (i > 0) {
      EXPECT_GE(t.seen[i], t.seen[i - 1]);  // "seen by step t" never goes back
    }
    // Seen means the belief is a point mass on the target (detection 1).
    if (t.seen[i]) {
      EXPECT_FLOAT_EQ(t.belief(i, w.map.cells())[target], 1.0f);
    } else {
      EXPECT_LT(t.belief(i, w.map.cells())[target], 1.0f);
    }
  }
}

TEST(Episode, SameSeedGivesTheSameTrajectory) {
  World w;
  const int start = w.map.free_cells()[2], target = w.map.free_cells()[40];
  Trajectory a =
      run_episode(w.map, w.view, PlannerSettings{}, EpisodeSettings{}, start, target, 77);
  Trajectory b =
      run_episode(w.map, w.view, PlannerSettings{}, EpisodeSettings{}, start, target, 77);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.beliefs, b.beliefs);
}

TEST(Episode, StepCapEndsAnEpisodeThatCannotFinish) {
  World w;
  EpisodeSettings es;
  es.step_cap = 2;
  const int start = w.map.free_cells().front(), target = w.map.free_cells().back();
  ASSERT_GT(w.map.distance(start, target), 2);
  Trajectory t = run_episode(w.map, w.view, PlannerSettings{}, es, start, target, 1);
  EXPECT_EQ(t.steps(), 2);
  EXPECT_FALSE(t.reached);
}

TEST(Episode, ImperfectDetectionStillFindsTheTarget) {
  World w;
  EpisodeSettings es;
  es.detection = 0.6;
  int reached = 0;
  for (uint64_t s = 0; s < 10; ++s) {
    Trajectory t = run_episode(w.map, w.view, PlannerSettings{}, es, w.map.free_cells()[s],
                               w.map.free_cells()[50 - s], s);
    reached += t.reached;
  }
  EXPECT_GE(reached, 9);
}

TEST(Episode, StartAndTargetMustBeDistinctFreeCells) {
  World w;
  const int c = w.map.free_cells().front();
  EXPECT_THROW(run_episode(w.map, w.view, PlannerSettings{}, EpisodeSettings{}, c, c, 1),
               InputError);
  EXPECT_THROW(run_episode(w.map, w.view, PlannerSettings{}, EpisodeSettings{}, 0, c, 1),
               InputError);
  EpisodeSettings es;
  es.step_cap = 0;
  EXPECT_THROW(validate(es), InputError);
}

}  // namespace
}  // namespace tom::sim
