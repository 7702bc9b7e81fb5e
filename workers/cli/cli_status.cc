// tomsweep status / jobs: a campaign's state from its ledger, and the job list
// a campaign file expands to (for checking a campaign before running it).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "coordinator/adaptive/plan.h"
#include "coordinator/campaign/campaign.h"
#include "coordinator/campaign/jobs.h"
#include "coordinator/ledger/ledger.h"
#include "coordinator/ledger/results_log.h"
#include "sim/base/error.h"
#include "workers/cli/cli.h"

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
                  {"kind", coord::event_kind_name(e.kind)},
                  {"job", e.job},
                  {"worker", e.worker},
                  {"message", e.message}});
  j["events"] = ev;
  if (l.spec().contains("adaptive")) {
    const coord::AdaptivePlan p = coord::plan_from_ledger(l);
    j["adaptive"] = {{"trainer_wanted", p.trainer_wanted},
                     {"trainer_jobs", p.trainer_jobs},
                     {"complete", p.complete},
                     {"status", p.status_lines()}};
  }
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
  if (l.spec().contains("adaptive")) {
    const coord::AdaptivePlan p = coord::plan_from_ledger(l);
    std::printf("adaptive plan: %d of %d trainer runs of the full grid%s\n", p.trainer_wanted,
                p.trainer_jobs, p.complete ? ", complete" : " so far");
    for (const auto& s : p.status_lines()) std::printf("  %s\n", s.c_str());
  }
  const auto ev = l.events(events);
  if (!ev.empty()) {
    std::printf("last %zu event(s):\n", ev.size());
    for (const auto& e : ev)
      std::printf("  %s  %-16s %s %s %s\n", utc(e.time).c_str(), coord::event_kind_name(e.kind),
                  e.job.c_str(), e.worker.c_str(), e.message.c_str());
  }
}

void print_jobs(const std::string& path, bool as_json, uint64_t max_jobs) {
  const coord::Campaign c = coord::load_campaign(path, max_jobs);
  auto jobs = coord::expand_jobs(c, max_jobs);
  std::optional<coord::AdaptivePlan> plan;
  if (c.adaptive.present) {
    // The jobs a coordinator starts with; the rest follow from results.
    plan = coord::plan_adaptive(c, jobs, {});
    const std::set<std::string> wanted(plan->wanted.begin(), plan->wanted.end());
    jobs.erase(std::remove_if(jobs.begin(), jobs.end(),
                              [&](const coord::Job& j) { return !wanted.count(j.id); }),
               jobs.end());
  }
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
  if (plan) {
    std::printf(
        "adaptive: these are the jobs it starts with, %d of the grid's %d trainer jobs; "
        "the others run only as results decide\n",
        plan->trainer_wanted, plan->trainer_jobs);
    for (const auto& s : coord::describe_adaptive(c)) std::printf("  %s\n", s.c_str());
    for (const auto& s : plan->status_lines()) std::printf("  %s\n", s.c_str());
  }
}

// tomsweep recover: a healthy ledger is left alone; otherwise it is rebuilt
// from LEDGER.results.jsonl (see coord::Ledger::recover).
void recover_ledger(const std::string& db, const std::string& campaign_path) {
  const std::string log_path = coord::results_log_path(db);
  const coord::LogContents log = coord::read_results_log(log_path);
  if (!log.exists) throw InputError(log_path + ": no results log beside the ledger");
  if (!log.header || !log.header->contains("spec"))
    throw InputError(log_path + ": the results log has no campaign record");
  const coord::Campaign campaign = campaign_path.empty()
                                       ? coord::campaign_from_spec(log.header->at("spec"))
                                       : coord::load_campaign(campaign_path);
  const auto lock = coord::LedgerLock::acquire(db);  // never under a running coordinator
  std::error_code ec;
  if (std::filesystem::exists(db, ec)) {
    try {
      auto l = coord::Ledger::open(db, campaign.canonical());
      l->check_integrity();
      std::printf("%s: ledger is healthy (%d result(s), all in the results log); nothing to do\n",
                  db.c_str(), l->counts().results);
      return;
    } catch (const coord::LedgerDamaged& e) {
      std::fprintf(stderr, "tomsweep recover: %s\n", e.what());
    }
  }
  auto jobs = coord::expand_jobs(campaign);
  if (campaign.adaptive.present) {
    // Only the trainer jobs the campaign had run: the coordinator plans the
    // rest again from their results.
    std::set<std::string> logged;
    for (const auto& rec : log.results) logged.insert(rec.value("job", ""));
    jobs.erase(std::remove_if(jobs.begin(), jobs.end(),
                              [&](const coord::Job& j) {
                                return j.kind == coord::JobKind::kTrain && !logged.count(j.id);
                              }),
               jobs.end());
  }
  const coord::RecoverReport r = coord::Ledger::recover(db, campaign.canonical(), jobs);
  for (const auto& m : r.moved) std::printf("moved the damaged file to %s\n", m.c_str());
  for (const auto& s : r.skipped) std::printf("not restored: %s\n", s.c_str());
  if (r.torn_tail)
    std::printf("the last line of %s was cut short by a crash (never acknowledged)\n",
                log_path.c_str());
  std::printf("%s: rebuilt: %d result(s) and %d dataset(s) restored", db.c_str(), r.results,
              r.datasets);
  if (r.extra_from_old) std::printf(" (%d only in the damaged ledger)", r.extra_from_old);
  std::printf("; start the coordinator again to run the rest\n");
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
  auto max_jobs = std::make_shared<uint64_t>(coord::kDefaultMaxJobs);
  jobs->add_option("--max-jobs", *max_jobs, "Refuse a campaign of more jobs (0 = no limit)")
      ->capture_default_str();
  jobs->callback([campaign, jobs_json, max_jobs] { print_jobs(*campaign, *jobs_json, *max_jobs); });

  auto* recover =
      app.add_subcommand("recover", "Rebuild a damaged or lost ledger from its results log");
  auto rdb = std::make_shared<std::string>();
  auto rcampaign = std::make_shared<std::string>();
  recover->add_option("--db", *rdb, "The campaign's ledger file")->required();
  recover->add_option("--campaign", *rcampaign,
                      "Campaign file (TOML); default: the spec recorded in the results log");
  recover->callback([rdb, rcampaign] { recover_ledger(*rdb, *rcampaign); });

  auto* retry = app.add_subcommand("retry", "Put failed jobs of a campaign back in the queue");
  auto tdb = std::make_shared<std::string>();
  auto failed = std::make_shared<bool>(false);
  auto ids = std::make_shared<std::vector<std::string>>();
  retry->add_option("--db", *tdb, "The campaign's ledger file")->required();
  retry->add_flag("--failed", *failed, "Every failed job");
  retry->add_option("jobs", *ids, "Job ids to put back");
  retry->callback([tdb, failed, ids] {
    if (*failed == !ids->empty()) throw InputError("retry: give either --failed or job ids");
    const auto l = coord::Ledger::open_existing(*tdb);
    const coord::RetryReport r = l->retry(*ids);
    for (const auto& n : r.not_failed) std::printf("not failed, left alone: %s\n", n.c_str());
    std::printf("%zu job(s) back in the queue; start the coordinator to run them\n",
                r.retried.size());
  });
}

}  // namespace tom::workers
