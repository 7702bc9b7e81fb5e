// A job handed back goes ahead of jobs never started: with every slot busy
// and fresh jobs pending, the job of a lost worker takes the next slot that
// frees. Real tomsweep processes on loopback, DDS domains kReassign. Prints the
// re-assignment time recorded in docs/performance.md ("Re-assignment with
// full slots"); asserts the order, and time only within a generous bound.
#include <signal.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "coordinator/ledger/ledger.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kReassign;

using e2e::eventually;
using e2e::Process;

// One line of the coordinator's log: spdlog's "[YYYY-mm-dd HH:MM:SS.mmm]" time
// in seconds of the day, and the text.
struct LogLine {
  double t = 0;
  std::string text;
};

std::vector<LogLine> log_lines(const std::string& log) {
  std::vector<LogLine> out;
  std::istringstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    int h = 0, m = 0;
    double s = 0;
    if (line.size() < 25 || line[0] != '[' ||
        std::sscanf(line.c_str() + 12, "%d:%d:%lf", &h, &m, &s) != 3)
      continue;
    out.push_back({h * 3600.0 + m * 60.0 + s, line});
  }
  return out;
}

// The ledger, or null while the coordinator has not made it yet.
std::unique_ptr<coord::Ledger> open_ledger(const std::string& db) {
  try {
    return coord::Ledger::open_existing(db);
  } catch (const std::exception&) {
    return nullptr;
  }
}

// Local time of day in seconds, as spdlog writes it.
double seconds_of_day_now() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  std::tm tm{};
  localtime_r(&t, &tm);
  const double frac =
      std::chrono::duration<double>(now.time_since_epoch()).count() - static_cast<double>(t);
  return tm.tm_hour * 3600.0 + tm.tm_min * 60.0 + tm.tm_sec + frac;
}

bool has(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(SlowReassign, AJobOfALostWorkerTakesTheNextFreeSlotAheadOfFreshJobs) {
  const std::string dir = e2e::fresh_dir("reassign");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(0), e2e::kTiny, "30"), dir + "/coord.log");
  auto worker = [&](const std::string& id) {
    return std::make_unique<Process>(
        std::vector<std::string>{"worker", "--domain", kDomains.arg(0), "--dds-config", "local",
                                 "--slots", "1", "--id", id, "--cache", dir + "/" + id},
        dir + "/" + id + ".log");
  };
  auto a = worker("wa");
  auto b = worker("wb");
  // Both slots run trainers and fresh trainers are still pending.
  std::string victim_job;
  ASSERT_TRUE(eventually(180, [&] {
    auto l = open_ledger(db);
    if (!l) return false;
    int trainers_running = 0;
    victim_job.clear();
    for (const auto& j : l->jobs_in_state(coord::JobState::kRunning)) {
      if (j.kind != coord::JobKind::kTrain) continue;
      ++trainers_running;
      if (j.worker == "wa") victim_job = j.id;
    }
    return trainers_running == 2 && !victim_job.empty() &&
           l->ready_jobs().size() >= 2;  // fresh jobs waiting for a slot
  })) << coord.log();
  a->kill9();  // wa is lost once its 5 s liveliness lease runs out
  ASSERT_TRUE(eventually(60, [&] {
    auto j = coord::Ledger::open_existing(db)->job(victim_job);
    return j && j->attempt >= 2;
  })) << coord.log();
  const auto lines = log_lines(coord.log());
  std::optional<LogLine> lost, freed, reassigned;
  for (const auto& l : lines) {
    if (!lost) {
      if (has(l.text, "worker wa lost its liveliness")) lost = l;
      continue;
    }
    if (!freed && has(l.text, "done (attempt") && has(l.text, "wb")) freed = l;
    if (!reassigned && has(l.text, " -> wb (")) reassigned = l;
  }
  ASSERT_TRUE(lost && reassigned) << coord.log();
  // The first assignment after the loss is the lost worker's job (attempt 2),
  // although fresh trainers were pending.
  EXPECT_TRUE(has(reassigned->text, victim_job + " -> wb (attempt 2)")) << reassigned->text;
  const double after_loss = reassigned->t - lost->t;
  const double after_free = freed ? reassigned->t - freed->t : after_loss;
  std::printf(
      "[ measured ] full slots: lost-worker detection -> job re-assigned %.2f s (the surviving "
      "worker's slot freed after %.2f s; then %.3f s to hand the job over)\n",
      after_loss, freed ? freed->t - lost->t : 0.0, after_free);
  std::fflush(stdout);  // before the next fork copies the buffer
  EXPECT_LT(after_free, 5.0) << "generous bound: the handed-back job goes to the freed slot";
  ASSERT_EQ(coord.wait(300), 0) << coord.log();
  auto l = coord::Ledger::open_existing(db);
  for (const auto& j : l->jobs()) EXPECT_EQ(j.state, coord::JobState::kDone) << j.id;
}

TEST(SlowReassign, AJobOfAWorkerStoppedBySigtermGoesToAFreeSlotAtOnce) {
  const std::string dir = e2e::fresh_dir("reassign_term");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(1), e2e::kTiny, "30"), dir + "/coord.log");
  auto worker = [&](const std::string& id, const std::string& slots) {
    return std::make_unique<Process>(
        std::vector<std::string>{"worker", "--domain", kDomains.arg(1), "--dds-config", "local",
                                 "--slots", slots, "--id", id, "--cache", dir + "/" + id},
        dir + "/" + id + ".log");
  };
  auto a = worker("wa", "1");
  std::string victim_job;
  ASSERT_TRUE(eventually(120, [&] {
    auto l = open_ledger(db);
    if (!l) return false;
    for (const auto& j : l->jobs_in_state(coord::JobState::kRunning))
      if (j.kind == coord::JobKind::kTrain && j.worker == "wa") victim_job = j.id;
    return !victim_job.empty();
  })) << coord.log();
  // wa withdraws; its job returns to the queue next to fresh trainers, and
  // wb's one slot, when it joins, goes to wa's job.
  const double signalled = seconds_of_day_now();
  a->terminate();
  ASSERT_EQ(a->wait(10), 0) << a->log();
  auto b = worker("wb", "2");
  ASSERT_TRUE(eventually(60, [&] {
    auto j = coord::Ledger::open_existing(db)->job(victim_job);
    return j && j->attempt >= 2;
  })) << coord.log();
  const auto lines = log_lines(coord.log());
  std::optional<LogLine> released, reassigned;
  for (const auto& l : lines) {
    if (!released && has(l.text, "worker wa lost its liveliness")) released = l;
    if (released && !reassigned && has(l.text, " -> wb (")) reassigned = l;
  }
  ASSERT_TRUE(released && reassigned) << coord.log();
  // wa joined once: a withdrawn worker must not announce itself again.
  EXPECT_EQ(coord.log().find("worker wa joined"), coord.log().rfind("worker wa joined"))
      << coord.log();
  EXPECT_TRUE(has(reassigned->text, victim_job + " -> wb (attempt 2)")) << reassigned->text;
  std::printf("[ measured ] SIGTERM to a worker -> its job back in the queue %.2f s\n",
              released->t - signalled);
  std::fflush(stdout);
  ASSERT_EQ(coord.wait(300), 0) << coord.log();
}

}  // namespace
}  // namespace tom
