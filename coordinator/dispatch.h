// The coordinator's rules (docs/orchestration.md): which worker is known and
// may get work, which ready job goes to which worker, which result is
// accepted, who may send a dataset and when a campaign has ended. Free of DDS:
// workers/nodes/coordinator_node.cc translates its messages into these types,
// carries the verdicts out on the ledger and publishes what changed.
//
// Not thread-safe: the classes belong to the coordinator's thread.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "coordinator/campaign/job.h"
#include "coordinator/ledger/ledger.h"

namespace tom::coord {

// The worker role that runs a job. Bound jobs (torch-free, cheap) go to
// planner workers, which tell the two apart by the descriptor's "kind".
// workers/nodes/coordinator_node.cc translates it to and from the DDS JobKind.
enum class Role { kPlan, kTrain };
Role role_for(JobKind k);
// The kinds of job workers of `roles` run, in JobKind order.
std::vector<JobKind> kinds_for(const std::set<Role>& roles);

// What a worker announces about itself (tomsweep/Worker).
struct WorkerAnnouncement {
  std::set<Role> roles;
  uint32_t slots = 0;  // jobs it runs at once
  int64_t pid = 0;
  std::string campaign;  // "" = any campaign
  std::string host;
};

// What the coordinator holds of a worker: its last announcement, and whether
// it is suspended.
struct WorkerState : WorkerAnnouncement {
  bool suspended = false;  // let a lease lapse: no new job until it announces itself again
};

// What WorkerTable::announce found.
struct AnnounceOutcome {
  bool joined = false;                    // first announcement with slots (log it)
  std::optional<int64_t> restarted_from;  // the old pid: same id, new process
};

// The workers the coordinator knows, by worker id.
class WorkerTable {
 public:
  // Records an announcement of worker `id` (a new one joins). A known worker
  // announcing another pid has restarted: whatever the old process held is
  // gone (the caller releases its jobs). Any announcement ends a suspension.
  AnnounceOutcome announce(const std::string& id, const WorkerAnnouncement& a);
  // The worker of a job whose lease lapsed may be dead without its instance
  // showing it yet: it gets no new job until it announces itself again, so
  // no job is handed to it again and again until the job fails as lost.
  // True if `id` is known and was not suspended yet.
  bool suspend(const std::string& id);
  // Forgets `id` (it left or lost its liveliness); true if it was known.
  bool remove(const std::string& id);
  bool empty() const { return workers_.empty(); }
  std::vector<std::string> ids() const;  // ascending
  // Nothing if unknown. Valid until the table changes.
  const WorkerState* find(const std::string& id) const;
  const std::map<std::string, WorkerState>& all() const { return workers_; }

 private:
  std::map<std::string, WorkerState> workers_;
};

// Jobs held per worker: assigned or running, by worker id.
using BusyCount = std::map<std::string, int>;

// Free slots of all workers that may get a job: slots minus jobs held, never
// below 0; suspended workers have none.
int free_slots(const WorkerTable& workers, const BusyCount& busy);

// The worker a job for `role` goes to: of the workers with that role, not
// suspended and with a free slot, the one with the most free slots, so load
// spreads over hosts (a tie goes to the lowest id). Nothing if none.
std::optional<std::string> pick_worker(const WorkerTable& workers, const BusyCount& busy,
                                       Role role);

// Where assign_ready gets ready jobs and hands them out (the ledger, in the
// coordinator).
class JobQueue {
 public:
  virtual ~JobQueue() = default;
  // Ids of at most `limit` ready jobs run by workers of `roles` (never
  // empty), in the order they should be handed out.
  virtual std::vector<std::string> ready(size_t limit, const std::set<Role>& roles) = 0;
  // The kind of job `id`; nothing if it is gone.
  virtual std::optional<JobKind> kind(const std::string& id) = 0;
  // Hands `job` to `worker`; false if it could not be handed out after all.
  virtual bool assign(const std::string& job, const std::string& worker) = 0;
};

// Hands ready jobs to workers with free slots (pick_worker) until no slot is
// left, the queue is exhausted or nothing more fits. Reads the queue a page
// at a time, not all of it (thousands of jobs in a big campaign): as many
// jobs as slots are free. Once no worker can take a job of some role, later
// pages leave that role out, so jobs no one can take (planner jobs while
// every planner worker is busy) never hold back the jobs behind them. Asks
// nothing of the queue when no slot is free. `busy` is updated with every
// job handed out. Returns the number handed out.
int assign_ready(const WorkerTable& workers, BusyCount& busy, JobQueue& queue);

// A tomsweep/Result sample, translated.
struct ResultMessage {
  std::string job;
  std::string campaign;
  std::string worker;
  int attempt = 0;
  bool ok = false;
  std::string error;         // !ok: why the attempt failed
  std::string payload_json;  // ok: the job's result (coordinator/campaign/job.h)
};

// What the coordinator knows when it judges a result.
struct ResultFacts {
  std::string campaign;                       // this coordinator's campaign id
  std::optional<std::string> sender_problem;  // why the sender may not speak for the worker
  std::optional<JobRecord> job;               // the job named, if the ledger has it
  std::optional<int> winner_attempt;          // attempt of its committed result, if any
  std::optional<DatasetInfo> dataset;         // a planner job's stored dataset, if any
};

enum class ResultAction {
  kReject,          // log a rejected_result event saying `why`; nothing else
  kCountDuplicate,  // late result of another attempt of a done job: count it
                    // (record_result with an empty payload), publish the job
  kSettled,         // the job is settled: publish it so the sender learns it
  kFail,            // a failed attempt: Ledger::fail, publish unless ignored
  kWait,            // a planner result before its dataset is stored: ignored,
                    // the worker re-sends both until it sees the job done
  kRecord,          // well-formed: record_result(`payload`), publish the job
};

struct ResultVerdict {
  ResultAction action = ResultAction::kReject;
  std::string why;         // kReject
  nlohmann::json payload;  // kRecord: the parsed payload
};

// Judges results. The ledger's own checks (attempt handed out, first result
// wins, finite numbers: Ledger::record_result) follow for kRecord.
class ResultJudge {
 public:
  // In this order: rejected if the sender may not speak for the worker, if
  // it names another campaign or an unknown job. A done job: a result of
  // another attempt than the winner's is counted once per attempt, anything
  // else only republishes the job. A failure report of a failed job only
  // republishes it; other failure reports fail the attempt. A valid result
  // still counts for a job that failed on its other attempts. The payload
  // must be JSON and match the job's kind: a planner result (PlanResult)
  // waits for its dataset and must carry the stored dataset's content hash,
  // a bound result passes check_bound_payload, a trainer result is a
  // TrainResult.
  ResultVerdict judge(const ResultMessage& r, const ResultFacts& facts);

 private:
  std::set<std::string> counted_;  // "job#attempt" of duplicates already counted
};

// What a Progress sample of the job's current attempt does.
enum class ProgressAction {
  kMarkRunning,  // assigned -> running (renews the lease)
  kRenewLease,   // running: the lease is renewed
  kIgnore,       // the job is not open
};
ProgressAction progress_action(JobState job_state);

// Who may send the chunks of a planner job's dataset: every worker the job
// was ever handed to (a worker given up on may still finish it), and the
// job's current worker.
class DatasetMakers {
 public:
  // `worker` was handed `job` of `kind` (published as its worker). Only a
  // planner job has a dataset to send, so other kinds are not kept: one
  // entry per trainer job would grow with the campaign for nothing.
  void asked(const std::string& job, JobKind kind, const std::string& worker);
  // The workers that may send chunks of dataset `job`; `current_worker` is
  // the job's worker in the ledger ("" for none). Empty: no one was asked.
  std::set<std::string> of(const std::string& job, const std::string& current_worker) const;
  // Jobs with at least one worker recorded.
  size_t size() const { return asked_.size(); }

 private:
  std::map<std::string, std::set<std::string>> asked_;
};

// How a campaign ended.
enum class CampaignEnd { kDone, kFailed };

// Nothing while the campaign can go on. Done once no job is open and none
// failed; failed once no job is open and some failed, or when nothing is
// assigned or running, some job failed and no pending job can become ready
// (a dependency failed). `any_ready` is asked only in that last case.
std::optional<CampaignEnd> campaign_end(const LedgerCounts& counts,
                                        const std::function<bool()>& any_ready);

}  // namespace tom::coord
