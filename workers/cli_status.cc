// tomsweep status / jobs: a campaign's state from its ledger, and the job list
// a campaign file expands to (for checking a campaign before running it).
#include <chrono>
#include <cstdio>
#include <ctime>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "coordinator/campaign.h"
#include "coordinator/jobs.h"
#include "coordinator/ledger.h"
#include "workers/cli.h"

namespace tom::workers {

namespace {

using nlohmann::json;

constexpr coord::JobState kStates[] = {coord::JobState::kPending, coord::JobState::kAssigned,
                                       coord::JobState::kRunning, coord::JobState::kDone,
                                       coord::JobState::kFailed};

double wall_now() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

// "2026-12-12 21:50:03Z" for an epoch time.
std::string utc(double t) {
  const std::time_t s = static_cast<std::time_t>(t);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%SZ", &tm);
  return buf;
}

std::string mib(int64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f MiB", static_cast<double>(bytes) / (1024.0 * 1024.0));
  return buf;
}

json status_json(const coord::Ledger& l, size_t events) {
  const coord::LedgerCounts c = l.counts();
  json j;
  j["ledger"] = l.path();
  j["campaign"] = l.spec().value("name", "");
  j["spec_hash"] = l.spec_hash();
  j["jobs"] = c.total;
  for (coord::JobState s : kStates) j["states"][coord::state_name(s)] = c.by_state.at(s);
  for (const auto& [kind, states] : c.by_kind)
    for (const auto& [s, n] : states) j["kinds"][kind][coord::state_name(s)] = n;
  j["results"] = c.results;
  j["duplicates"] = c.duplicates;
  j["rejected"] = c.rejected;
  json ds = json::array();
  for (const auto& d : l.datasets())
    ds.push_back({{"id", d.id},
                  {"complete", d.complete},
                  {"chunks", d.chunks_stored},
                  {"chunk_count", d.chunk_count},
                  {"bytes", d.total_size}});
  j["datasets"] = ds;
  json open = json::array();
  for (coord::JobState s :
       {coord::JobState::kAssigned, coord::JobState::kRunning, coord::JobState::kFailed})
    for (const auto& r : l.jobs_in_state(s))
      open.push_back({{"id", r.id},
                      {"state", coord::state_name(r.state)},
                      {"job", coord::job_summary(r.descriptor)},
                      {"attempt", r.attempt},
                      {"worker", r.worker},
                      {"lease_deadline", r.lease_deadline},
                      {"error", r.error}});
  j["open"] = open;
  json ev = json::array();
  for (const auto& e : l.events(events))
    ev.push_back({{"time", e.time},
                  {"kind", e.kind},
                  {"job", e.job},
                  {"worker", e.worker},
                  {"message", e.message}});
  j["events"] = ev;
  return j;
}

void print_status(const coord::Ledger& l, size_t events) {
  const coord::LedgerCounts c = l.counts();
  std::printf("campaign %s  spec %s  ledger %s\n", l.spec().value("name", "?").c_str(),
              l.spec_hash().c_str(), l.path().c_str());
  std::printf("jobs: %d total", c.total);
  for (coord::JobState s : kStates) std::printf(", %s %d", coord::state_name(s), c.by_state.at(s));
  std::printf("\n");
  for (const auto& [kind, states] : c.by_kind) {
    int total = 0;
    for (const auto& [s, n] : states) total += n;
    const auto done = states.find(coord::JobState::kDone);
    std::printf("  %-5s %d/%d done\n", kind.c_str(), done == states.end() ? 0 : done->second,
                total);
  }
  std::printf("results: %d committed, %d duplicates dropped, %d samples rejected\n", c.results,
              c.duplicates, c.rejected);
  int complete = 0;
  int64_t bytes = 0;
  const auto ds = l.datasets();
  for (const auto& d : ds)
    if (d.complete) {
      ++complete;
      bytes += d.total_size;
    }
  std::printf("datasets: %d complete of %zu stored (%s)\n", complete, ds.size(),
              mib(bytes).c_str());
  const double now = wall_now();
  for (coord::JobState s : {coord::JobState::kAssigned, coord::JobState::kRunning}) {
    for (const auto& r : l.jobs_in_state(s))
      std::printf("  %-8s %s  %s  worker %s  attempt %d  lease %+.0f s\n", coord::state_name(s),
                  r.id.c_str(), coord::job_summary(r.descriptor).c_str(), r.worker.c_str(),
                  r.attempt, r.lease_deadline - now);
  }
  for (const auto& r : l.jobs_in_state(coord::JobState::kFailed))
    std::printf("  failed   %s  %s  after %d attempt(s): %s\n", r.id.c_str(),
                coord::job_summary(r.descriptor).c_str(), r.attempt, r.error.c_str());
  const auto ev = l.events(events);
  if (!ev.empty()) {
    std::printf("last %zu event(s):\n", ev.size());
    for (const auto& e : ev)
      std::printf("  %s  %-16s %s %s %s\n", utc(e.time).c_str(), e.kind.c_str(), e.job.c_str(),
                  e.worker.c_str(), e.message.c_str());
  }
}

void print_jobs(const std::string& path, bool as_json) {
  const coord::Campaign c = coord::load_campaign(path);
  const auto jobs = coord::expand_jobs(c);
  if (as_json) {
    for (const auto& j : jobs)
      std::printf("%s\n", json({{"id", j.id},
                                {"kind", coord::kind_name(j.kind)},
                                {"deps", j.deps},
                                {"descriptor", j.descriptor}})
                              .dump()
                              .c_str());
    return;
  }
  std::printf("campaign %s  spec %s  root seed %llu\n", c.name.c_str(), c.hash().c_str(),
              static_cast<unsigned long long>(c.root_seed));
  int plans = 0, trains = 0, bounds = 0;
  for (size_t i = 0; i < jobs.size(); ++i) {
    const auto& j = jobs[i];
    (j.kind == coord::JobKind::kPlan    ? plans
     : j.kind == coord::JobKind::kTrain ? trains
                                        : bounds)++;
    std::printf("%5zu  %s  deps %zu  %s\n", i + 1, j.id.c_str(), j.deps.size(),
                coord::job_summary(j.descriptor).c_str());
  }
  std::printf("%zu jobs: %d planner, %d trainer, %d bound\n", jobs.size(), plans, trains, bounds);
}

}  // namespace

void add_status_commands(CLI::App& app) {
  auto* status = app.add_subcommand("status", "One-shot summary of a campaign from its ledger");
  auto db = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  auto events = std::make_shared<size_t>(5);
  status->add_option("--db", *db, "The campaign's ledger file")->required();
  status->add_flag("--json", *as_json, "Print one JSON object instead of text");
  status->add_option("--events", *events, "How many of the latest events to show")
      ->capture_default_str();
  status->callback([db, as_json, events] {
    const auto l = coord::Ledger::open_existing(*db);
    if (*as_json)
      std::printf("%s\n", status_json(*l, *events).dump(2).c_str());
    else
      print_status(*l, *events);
  });

  auto* jobs = app.add_subcommand("jobs", "Print the jobs a campaign file expands to");
  auto campaign = std::make_shared<std::string>();
  auto jobs_json = std::make_shared<bool>(false);
  jobs->add_option("campaign", *campaign, "Campaign file (TOML)")->required();
  jobs->add_flag("--json", *jobs_json,
                 "One JSON object per job and line: id, kind, deps, descriptor");
  jobs->callback([campaign, jobs_json] { print_jobs(*campaign, *jobs_json); });
}

}  // namespace tom::workers
