#include "coordinator/dispatch.h"

#include <algorithm>

#include "coordinator/analysis/bounds.h"
#include "sim/base/error.h"

namespace tom::coord {

using nlohmann::json;

Role role_for(JobKind k) {
  return k == JobKind::kTrain ? Role::kTrain : Role::kPlan;
}

std::vector<JobKind> kinds_for(const std::set<Role>& roles) {
  std::vector<JobKind> out;
  for (const JobKind k : {JobKind::kPlan, JobKind::kTrain, JobKind::kBound})
    if (roles.count(role_for(k))) out.push_back(k);
  return out;
}

AnnounceOutcome WorkerTable::announce(const std::string& id, const WorkerAnnouncement& a) {
  WorkerState& w = workers_[id];
  AnnounceOutcome out;
  if (w.pid != 0 && a.pid != w.pid) out.restarted_from = w.pid;
  out.joined = w.slots == 0;
  static_cast<WorkerAnnouncement&>(w) = a;
  w.suspended = false;
  return out;
}

bool WorkerTable::suspend(const std::string& id) {
  const auto it = workers_.find(id);
  if (it == workers_.end() || it->second.suspended) return false;
  it->second.suspended = true;
  return true;
}

bool WorkerTable::remove(const std::string& id) {
  return workers_.erase(id) > 0;
}

std::vector<std::string> WorkerTable::ids() const {
  std::vector<std::string> out;
  for (const auto& [id, w] : workers_) out.push_back(id);
  return out;
}

const WorkerState* WorkerTable::find(const std::string& id) const {
  const auto it = workers_.find(id);
  return it == workers_.end() ? nullptr : &it->second;
}

namespace {

int held(const BusyCount& busy, const std::string& worker) {
  const auto it = busy.find(worker);
  return it == busy.end() ? 0 : it->second;
}

}  // namespace

int free_slots(const WorkerTable& workers, const BusyCount& busy) {
  int total = 0;
  for (const auto& [id, w] : workers.all())
    if (!w.suspended) total += std::max(0, static_cast<int>(w.slots) - held(busy, id));
  return total;
}

std::optional<std::string> pick_worker(const WorkerTable& workers, const BusyCount& busy,
                                       Role role) {
  const std::string* best = nullptr;
  int best_free = 0;
  for (const auto& [id, w] : workers.all()) {
    if (w.suspended || !w.roles.count(role)) continue;
    const int free = static_cast<int>(w.slots) - held(busy, id);
    if (free > best_free) {
      best_free = free;
      best = &id;
    }
  }
  if (!best) return std::nullopt;
  return *best;
}

int assign_ready(const WorkerTable& workers, BusyCount& busy, JobQueue& queue) {
  if (workers.empty()) return 0;
  int free_total = free_slots(workers, busy);
  int handed_out = 0;
  // Roles some worker may still take a job of (busy only grows here).
  std::set<Role> open{Role::kPlan, Role::kTrain};
  while (free_total > 0) {  // the common case in a big campaign: every slot busy
    const size_t limit = static_cast<size_t>(free_total);
    const std::vector<std::string> ready = queue.ready(limit, open);
    bool progress = false;  // a job handed out, or a role closed
    for (const std::string& job : ready) {
      if (free_total == 0) break;
      const auto kind = queue.kind(job);
      if (!kind || !open.count(role_for(*kind))) continue;
      const auto worker = pick_worker(workers, busy, role_for(*kind));
      if (!worker) {
        open.erase(role_for(*kind));
        progress = true;
        continue;
      }
      if (queue.assign(job, *worker)) {
        ++busy[*worker];
        --free_total;
        ++handed_out;
        progress = true;
      }
    }
    // Done: the queue exhausted, nothing more fits, or no role left open.
    if (!progress || ready.size() < limit || open.empty()) break;
  }
  return handed_out;
}

namespace {

// Why a well-formed (JSON) payload does not fit a job of `kind`; nullopt if
// it does.
std::optional<std::string> payload_problem(JobKind kind, const json& payload,
                                           const ResultFacts& facts) {
  try {
    if (kind == JobKind::kPlan) {
      const PlanResult p = plan_result(payload);
      if (p.content_hash != facts.dataset->content_hash)
        return "planner result does not match the stored dataset";
    } else if (kind == JobKind::kBound) {
      check_bound_payload(payload);
    } else {
      train_result(payload);
    }
  } catch (const InputError& e) {
    return e.what();
  }
  return std::nullopt;
}

ResultVerdict reject(std::string why) {
  return {ResultAction::kReject, std::move(why), {}};
}

}  // namespace

ResultVerdict ResultJudge::judge(const ResultMessage& r, const ResultFacts& facts) {
  if (facts.sender_problem) return reject(*facts.sender_problem);
  if (r.campaign != facts.campaign) return reject("result for campaign '" + r.campaign + "'");
  if (!facts.job) return reject("unknown job");
  const JobRecord& job = *facts.job;
  if (job.state == JobState::kDone) {
    // A late result of another attempt: dropped, counted once per attempt.
    if (facts.winner_attempt && *facts.winner_attempt != r.attempt &&
        counted_.insert(r.job + "#" + std::to_string(r.attempt)).second)
      return {ResultAction::kCountDuplicate, {}, {}};
    return {ResultAction::kSettled, {}, {}};
  }
  if (!r.ok) {
    if (job.state == JobState::kFailed) return {ResultAction::kSettled, {}, {}};
    return {ResultAction::kFail, {}, {}};
  }
  // A valid result still counts for a job that failed on its other
  // attempts: a finished result is never thrown away.
  json payload;
  try {
    payload = json::parse(r.payload_json);
  } catch (const json::exception& e) {
    return reject(std::string("payload is not JSON: ") + e.what());
  }
  // The result counts only once the dataset itself is in the ledger.
  if (job.kind == JobKind::kPlan && (!facts.dataset || !facts.dataset->complete))
    return {ResultAction::kWait, {}, {}};
  if (std::optional<std::string> why = payload_problem(job.kind, payload, facts))
    return reject(std::move(*why));
  return {ResultAction::kRecord, {}, std::move(payload)};
}

ProgressAction progress_action(JobState job_state) {
  switch (job_state) {
    case JobState::kAssigned:
      return ProgressAction::kMarkRunning;
    case JobState::kRunning:
      return ProgressAction::kRenewLease;
    default:
      return ProgressAction::kIgnore;
  }
}

void DatasetMakers::asked(const std::string& job, JobKind kind, const std::string& worker) {
  if (kind == JobKind::kPlan && !worker.empty()) asked_[job].insert(worker);
}

std::set<std::string> DatasetMakers::of(const std::string& job,
                                        const std::string& current_worker) const {
  std::set<std::string> out;
  if (const auto it = asked_.find(job); it != asked_.end()) out = it->second;
  if (!current_worker.empty()) out.insert(current_worker);
  return out;
}

std::optional<CampaignEnd> campaign_end(const LedgerCounts& c,
                                        const std::function<bool()>& any_ready) {
  const int failed = c.by_state.at(JobState::kFailed);
  const int working = c.by_state.at(JobState::kAssigned) + c.by_state.at(JobState::kRunning);
  if (working + c.by_state.at(JobState::kPending) == 0)
    return failed ? CampaignEnd::kFailed : CampaignEnd::kDone;
  // Pending jobs that can never become ready (a dependency failed) end the
  // campaign too.
  if (working == 0 && failed > 0 && !any_ready()) return CampaignEnd::kFailed;
  return std::nullopt;
}

}  // namespace tom::coord
