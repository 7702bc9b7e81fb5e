#include "workers/coordinator_node.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <map>
#include <set>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "coordinator/bounds.h"
#include "coordinator/campaign.h"
#include "coordinator/jobs.h"
#include "sim/error.h"
#include "workers/dataset_cache.h"
#include "workers/dds.h"
#include "workers/protocol.h"
#include "workers/senders.h"

namespace tom::workers {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

std::string campaign_id_of(const coord::Ledger& ledger) {
  return ledger.spec_hash();
}

namespace {

// The DDS kind is the worker role that runs a job: bound jobs (torch-free, cheap)
// go to planner workers, which tell them apart by the descriptor's "kind".
dds::JobKind to_dds(coord::JobKind k) {
  return k == coord::JobKind::kTrain ? dds::JobKind::kTrain : dds::JobKind::kPlan;
}

dds::JobState to_dds(coord::JobState s) {
  switch (s) {
    case coord::JobState::kPending:
      return dds::JobState::kPending;
    case coord::JobState::kAssigned:
      return dds::JobState::kAssigned;
    case coord::JobState::kRunning:
      return dds::JobState::kRunning;
    case coord::JobState::kDone:
      return dds::JobState::kDone;
    case coord::JobState::kFailed:
      return dds::JobState::kFailed;
  }
  return dds::JobState::kPending;
}

struct WorkerInfo {
  std::set<dds::JobKind> roles;
  uint32_t slots = 0;
  int64_t pid = 0;
  std::string campaign;
  std::string host;
  bool suspended = false;  // let a lease lapse: no new job until it announces itself again
};

class CoordinatorNode {
 public:
  CoordinatorNode(const CoordinatorOptions& o, const std::atomic<bool>& stop)
      : o_(o),
        stop_(stop),
        campaign_(coord::load_campaign(o.campaign_path)),
        lock_(coord::LedgerLock::acquire(o.db)),
        ledger_(coord::Ledger::open(o.db, campaign_.canonical())),
        id_(campaign_id_of(*ledger_)),
        participant_(o.domain, o.dds_config),
        t_campaign_(participant_),
        t_job_(participant_),
        t_worker_(participant_),
        t_progress_(participant_),
        t_result_(participant_),
        t_dataset_(participant_),
        w_campaign_(participant_, t_campaign_, dds::qos::campaign()),
        w_job_(participant_, t_job_, dds::qos::job()),
        w_dataset_(participant_, t_dataset_, dds::qos::dataset()),
        r_worker_(participant_, t_worker_, dds::qos::worker_reader()),
        r_progress_(participant_, t_progress_, dds::qos::progress()),
        r_result_(participant_, t_result_, dds::qos::result()),
        r_dataset_(participant_, t_dataset_, dds::qos::dataset()),
        r_campaign_(participant_, t_campaign_, dds::qos::campaign()),
        waitset_(participant_),
        senders_(!o.security_dir.empty(),
                 o.security_dir.empty() ? Roster() : Roster::load(o.security_dir)) {
    if (o.lease_s <= 0) throw InputError("--lease must be > 0 seconds");
    if (o.max_attempts < 0) throw InputError("--max-attempts must be >= 0");
    if (o.max_lost < 0) throw InputError("--max-lost must be >= 0");
    ledger_->check_integrity();  // damaged or gone backwards: exit 1 before any work
    int inserted = 0;
    {
      const std::vector<coord::Job> jobs = coord::expand_jobs(campaign_, o.max_jobs);
      inserted = ledger_->insert_jobs(jobs);
      // The ledger holds exactly this campaign's jobs (same spec hash).
      for (const coord::Job& j : jobs) job_ids_.push_back(j.id);
    }
    char host[256] = {};
    gethostname(host, sizeof host - 1);
    coordinator_name_ = std::string(host) + ":" + std::to_string(getpid());
    if (ledger_->created()) {
      spdlog::info("coordinator: new campaign '{}' ({}), {} jobs, ledger {}", campaign_.name, id_,
                   inserted, o.db);
    } else {
      // Workers may still be running jobs of the previous coordinator: give
      // them a full lease to report before anything is re-assigned.
      const int renewed = ledger_->renew_all_leases(o.lease_s);
      spdlog::info("coordinator: resuming campaign '{}' ({}) from {}: {} open job(s) re-leased",
                   campaign_.name, id_, o.db, renewed);
    }
    if (!o.security_dir.empty())
      spdlog::info("coordinator: DDS Security; {} certificate(s) known from {}/peers",
                   senders_.known_certificates(), o.security_dir);
    waitset_.attach_data(r_worker_, 1);
    waitset_.attach_data(r_progress_, 2);
    waitset_.attach_data(r_result_, 3);
    waitset_.attach_data(r_dataset_, 4);
    // One 1 KiB record per job for the whole campaign, not 4 KiB
    // (docs/performance.md, "Coordinator memory"). A secure domain's
    // permissions do not let the coordinator read tomsweep/Job.
    if (o.security_dir.empty()) w_job_.keep_exact_size_history();
  }

  CampaignOutcome run() {
    refuse_if_owned_elsewhere();
    // One job record at a time: all of them at once (20k jobs: ~40 MB) only
    // raised the peak memory.
    for (const std::string& id : job_ids_)
      if (const auto j = ledger_->job(id)) publish_now(*j);
    job_ids_ = {};
    for (const auto& d : ledger_->datasets())
      if (d.complete) serve_dataset(d.id);
    publish_campaign(dds::CampaignState::kRunning);
    auto last_tick = Clock::now() - std::chrono::seconds(10);
    CampaignOutcome outcome = CampaignOutcome::kStopped;
    while (!stop_) {
      waitset_.wait(std::chrono::milliseconds(200));
      for (const dds::ReaderBase* r : std::initializer_list<const dds::ReaderBase*>{
               &r_worker_, &r_progress_, &r_result_, &r_dataset_})
        senders_.learn(*r);
      {
        // Group commit: everything this tick takes and decides is one
        // transaction and one fsync (plus one for the results log). Nothing
        // of it is published before the commit, so no worker sees a result
        // acknowledged or a job assigned that a crash could still undo.
        coord::LedgerBatch batch(*ledger_);
        take_datasets();
        senders_.note_announcers(r_worker_);
        drop_departed_workers();  // before take_workers binds anyone new
        take_workers();
        take_progress();
        take_results();
        for (const auto& id : ledger_->expire_leases(o_.max_lost)) {
          const auto j = ledger_->job(id);
          if (!j) continue;
          spdlog::warn("coordinator: lease of {} expired; job returns to the queue", id);
          publish(id);
          suspend(j->worker, id);
        }
        assign();
        batch.commit();
      }
      flush_publishes();
      const auto now = Clock::now();
      if (now - last_tick >= std::chrono::seconds(1)) {
        last_tick = now;
        ledger_->check_alive();  // stop at once on a damaged ledger (exit 1)
        const coord::LedgerCounts c = ledger_->counts();
        publish_campaign(dds::CampaignState::kRunning, &c);
        if (o_.on_tick) o_.on_tick(c);
        const int open = c.by_state.at(coord::JobState::kPending) +
                         c.by_state.at(coord::JobState::kAssigned) +
                         c.by_state.at(coord::JobState::kRunning);
        if (open == 0) {
          outcome = c.by_state.at(coord::JobState::kFailed) ? CampaignOutcome::kFailed
                                                            : CampaignOutcome::kDone;
          break;
        }
        // Pending jobs that can never become ready (a dependency failed) end
        // the campaign too.
        if (c.by_state.at(coord::JobState::kAssigned) + c.by_state.at(coord::JobState::kRunning) ==
                0 &&
            ledger_->ready_jobs(1).empty() && c.by_state.at(coord::JobState::kFailed) > 0) {
          outcome = CampaignOutcome::kFailed;
          break;
        }
      }
    }
    if (outcome == CampaignOutcome::kStopped && o_.release_on_stop) {
      // Before anything slow: the stop watchdog may end the process soon.
      const auto released = ledger_->release_interrupted();
      if (!released.empty())
        spdlog::warn("coordinator: {} interrupted job(s) back in the queue", released.size());
    }
    const coord::LedgerCounts c = ledger_->counts();
    publish_campaign(outcome == CampaignOutcome::kDone     ? dds::CampaignState::kDone
                     : outcome == CampaignOutcome::kFailed ? dds::CampaignState::kFailed
                                                           : dds::CampaignState::kStopped,
                     &c);
    if (o_.on_tick) o_.on_tick(c);
    // Stopped (a signal): the command has under a second to end, so wait less.
    const auto acks = stop_ ? std::chrono::milliseconds(200) : std::chrono::milliseconds(2000);
    w_job_.wait_for_acks(acks);
    w_campaign_.wait_for_acks(acks);
    return outcome;
  }

  coord::Ledger& ledger() { return *ledger_; }

 private:
  // One coordinator per campaign on a domain: another one already running
  // it (with its own ledger) would hand the same jobs out twice. Listens for
  // `kOwnerWait` for a live Campaign sample of this campaign from another
  // writer before publishing anything; throws InputError naming both.
  void refuse_if_owned_elsewhere() {
    constexpr auto kOwnerWait = std::chrono::milliseconds(2000);
    const auto end = Clock::now() + kOwnerWait;
    while (Clock::now() < end && !stop_) {
      r_campaign_.wait_for_data(std::chrono::milliseconds(100));
      for (auto& s : r_campaign_.read(64)) {
        if (!s.info.valid || s.info.instance_state != dds::InstanceState::kAlive) continue;
        if (s.info.publication == w_campaign_.instance_handle()) continue;
        const dds::Campaign& c = s.data;
        if (c.campaign_id != id_ || c.state != dds::CampaignState::kRunning) continue;
        throw InputError("campaign '" + campaign_.name + "' (" + id_ +
                              ") already has a coordinator on DDS domain " +
                              std::to_string(o_.domain) + ": " + c.coordinator +
                              "; this coordinator (" + coordinator_name_ + ", ledger " + o_.db +
                              ") refuses to start");
      }
    }
  }

  // Queues job `id` to be published with its state once the tick's batch is
  // committed (flush_publishes).
  void publish(const std::string& id) {
    if (queued_.insert(id).second) to_publish_.push_back(id);
  }

  void flush_publishes() {
    for (const std::string& id : to_publish_)
      if (auto j = ledger_->job(id)) publish_now(*j);
    to_publish_.clear();
    queued_.clear();
  }

  void publish_now(const coord::JobRecord& j) {
    dds::Job m;
    m.job_id = j.id;
    m.campaign_id = id_;
    m.kind = to_dds(j.kind);
    m.descriptor_json = j.descriptor.dump();
    m.state = to_dds(j.state);
    m.attempt = static_cast<uint32_t>(j.attempt);
    m.worker_id = j.worker;
    m.lease_seconds = static_cast<uint32_t>(std::ceil(o_.lease_s));
    if (!j.worker.empty()) asked_[j.id].insert(j.worker);
    w_job_.write(m);
  }

  void publish_campaign(dds::CampaignState state, const coord::LedgerCounts* counts = nullptr) {
    coord::LedgerCounts local;
    if (!counts) {
      local = ledger_->counts();
      counts = &local;
    }
    dds::Campaign m;
    m.campaign_id = id_;
    m.name = campaign_.name;
    m.spec_hash = ledger_->spec_hash();
    m.spec_json = ledger_->spec().dump();
    m.jobs_total = static_cast<uint32_t>(counts->total);
    m.jobs_pending = static_cast<uint32_t>(counts->by_state.at(coord::JobState::kPending));
    m.jobs_assigned = static_cast<uint32_t>(counts->by_state.at(coord::JobState::kAssigned));
    m.jobs_running = static_cast<uint32_t>(counts->by_state.at(coord::JobState::kRunning));
    m.jobs_done = static_cast<uint32_t>(counts->by_state.at(coord::JobState::kDone));
    m.jobs_failed = static_cast<uint32_t>(counts->by_state.at(coord::JobState::kFailed));
    m.results_duplicate = static_cast<uint32_t>(counts->duplicates);
    m.results_rejected = static_cast<uint32_t>(counts->rejected);
    m.state = state;
    m.coordinator = coordinator_name_;
    m.started_unix_ms = static_cast<int64_t>(std::llround(ledger_->started() * 1000.0));
    w_campaign_.write(m);
  }

  void serve_dataset(const std::string& id) {
    if (served_.count(id)) return;
    const auto info = ledger_->dataset_info(id);
    if (!info || !info->complete) return;
    for (int i = 0; i < info->chunk_count; ++i) {
      auto bytes = ledger_->dataset_chunk(id, i);
      if (!bytes) return;
      dds::Dataset c;
      c.dataset_id = id;
      c.chunk_index = static_cast<uint32_t>(i);
      c.campaign_id = id_;
      c.total_chunks = static_cast<uint32_t>(info->chunk_count);
      c.total_bytes = static_cast<uint64_t>(info->total_size);
      c.content_hash = info->content_hash;
      c.chunk = std::move(*bytes);
      w_dataset_.write(c);
    }
    served_.insert(id);
  }

  void take_datasets() {
    for (auto& s : r_dataset_.take(64)) {
      if (!s.info.valid || s.info.publication == w_dataset_.instance_handle()) continue;
      const dds::Dataset& d = s.data;
      if (d.campaign_id != id_) {
        reject("rejected_chunk", d.dataset_id, "",
               "dataset chunk of campaign '" + d.campaign_id + "'");
        continue;
      }
      if (served_.count(d.dataset_id)) continue;  // already complete and served
      if (const std::string why = chunk_problem(s.info, d.dataset_id); !why.empty()) {
        if (senders_.first_time("chunk " + d.dataset_id + " " + why))
          reject("rejected_chunk", d.dataset_id, "", why);
        continue;
      }
      const coord::ChunkOutcome out = ledger_->store_dataset_chunk(
          d.dataset_id, d.content_hash, static_cast<int64_t>(d.total_bytes),
          static_cast<int>(d.total_chunks), static_cast<int>(d.chunk_index), d.chunk.data(),
          d.chunk.size());
      if (out == coord::ChunkOutcome::kComplete) {
        spdlog::info("coordinator: dataset {} complete ({} bytes)", d.dataset_id, d.total_bytes);
        serve_dataset(d.dataset_id);
      }
    }
  }

  // Workers whose participant has no Worker writer left: gone (exited or
  // its DDS lease ran out), even if their instance never showed it.
  void drop_departed_workers() {
    std::vector<std::string> gone;
    for (const auto& [id, w] : workers_)
      if (senders_.departed(id)) gone.push_back(id);
    for (const auto& id : gone) {
      senders_.gone(id);
      lost_worker(id);
    }
  }

  // The worker of a job whose lease lapsed may be dead without its instance
  // showing it yet: it gets no new job until it announces itself again (a
  // live worker does so every heartbeat), so no job is handed to it again
  // and again until the job fails as lost.
  void suspend(const std::string& worker, const std::string& job) {
    const auto it = workers_.find(worker);
    if (it == workers_.end() || it->second.suspended) return;
    it->second.suspended = true;
    spdlog::warn(
        "coordinator: worker {} let the lease of {} lapse; no new job for it until it "
        "announces itself again",
        worker, job);
  }

  void take_workers() {
    for (auto& s : r_worker_.take()) {
      const std::string& id = s.data.worker_id;
      const auto from = senders_.participant_of(r_worker_, s.info.publication);
      // A withdrawal (dispose) or death (no writers) that follows a sample
      // not yet taken produces no sample of its own: it shows only as the
      // instance state of that last valid sample (test
      // Dds.AnInstanceEndingBeforeItsLastSampleIsTakenShowsOnlyOnThatSample).
      if (!s.info.valid || s.info.instance_state != dds::InstanceState::kAlive) {
        // Only the worker's own participant may withdraw it.
        if (s.info.instance_state == dds::InstanceState::kDisposed && from &&
            !senders_.check(id, *from).empty())
          continue;
        if (s.info.instance_state != dds::InstanceState::kAlive) {
          senders_.gone(id);
          lost_worker(id);
        }
        continue;
      }
      if (!s.data.campaign_id.empty() && s.data.campaign_id != id_)
        continue;  // serves another campaign
      const std::string why = from ? senders_.announce(id, s.data.host, *from)
                                   : "announced by a writer that left before it was read";
      if (!why.empty()) {
        if (senders_.first_time("worker " + why)) reject("rejected_worker", "", id, why);
        continue;
      }
      WorkerInfo& w = workers_[id];
      if (w.pid != 0 && s.data.pid != w.pid) restarted_worker(id, w.pid, s.data.pid);
      w.pid = s.data.pid;
      w.suspended = false;
      if (w.slots == 0)
        spdlog::info("coordinator: worker {} joined ({} slot(s))", id, s.data.total_slots);
      w.roles = std::set<dds::JobKind>(s.data.roles.begin(), s.data.roles.end());
      w.slots = s.data.total_slots;
      w.campaign = s.data.campaign_id;
      w.host = s.data.host;
    }
  }

  // The same worker id in a new process: whatever the old one held is gone.
  void restarted_worker(const std::string& id, int64_t old_pid, int64_t new_pid) {
    const auto released = ledger_->release_worker(id, o_.max_lost);
    spdlog::warn("coordinator: worker {} restarted (pid {} -> {}); {} job(s) return to the queue",
                 id, old_pid, new_pid, released.size());
    for (const auto& j : released) publish(j);
  }

  void lost_worker(const std::string& id) {
    if (!workers_.erase(id)) return;
    const auto released = ledger_->release_worker(id, o_.max_lost);
    spdlog::warn("coordinator: worker {} lost its liveliness; {} job(s) return to the queue", id,
                 released.size());
    for (const auto& j : released) publish(j);
  }

  void take_progress() {
    for (auto& s : r_progress_.take()) {
      if (!s.info.valid) continue;
      const dds::Progress& p = s.data;
      if (p.campaign_id != id_) continue;
      if (const std::string why = sender_problem(r_progress_, s.info, p.worker_id); !why.empty()) {
        if (senders_.first_time("progress " + p.job_id + "#" + std::to_string(p.attempt) + why))
          reject("rejected_progress", p.job_id, p.worker_id, why);
        continue;
      }
      const auto j = ledger_->job(p.job_id);
      if (!j) continue;
      if (j->state == coord::JobState::kAssigned) {
        if (ledger_->mark_running(p.job_id, static_cast<int>(p.attempt), p.worker_id, o_.lease_s))
          publish(p.job_id);
      } else if (j->state == coord::JobState::kRunning) {
        ledger_->renew_lease(p.job_id, static_cast<int>(p.attempt), p.worker_id, o_.lease_s);
      }
    }
  }

  void reject(const std::string& kind, const std::string& job, const std::string& worker,
              const std::string& why) {
    spdlog::warn("coordinator: rejected sample (job '{}', worker '{}'): {}", job, worker, why);
    ledger_->log_event(kind, job, worker, why);
  }

  // "" if the writer of a sample may speak for worker_id (senders.h).
  std::string sender_problem(const dds::ReaderBase& reader, const dds::SampleInfo& info,
                             const std::string& worker_id) {
    const auto from = senders_.participant_of(reader, info.publication);
    if (!from) return "sent by a writer that left before its sample was read";
    return senders_.check(worker_id, *from);
  }

  // "" if a chunk of dataset `id` (a planner job's id) comes from the
  // participant of a worker that was asked to make it.
  std::string chunk_problem(const dds::SampleInfo& info, const std::string& id) {
    const auto from = senders_.participant_of(r_dataset_, info.publication);
    if (!from) return "sent by a writer that left before its chunk was read";
    std::set<std::string> asked = asked_[id];
    if (const auto j = ledger_->job(id); j && !j->worker.empty()) asked.insert(j->worker);
    if (asked.empty())
      return "chunk of dataset '" + id + "', which no worker was asked to make, sent by " +
             senders_.describe(*from);
    std::string why;
    for (const auto& w : asked)
      if ((why = senders_.check(w, *from)).empty()) return "";
    return why;
  }

  void take_results() {
    for (auto& s : r_result_.take()) {
      if (!s.info.valid) continue;
      const dds::Result& r = s.data;
      if (const std::string why = sender_problem(r_result_, s.info, r.worker_id); !why.empty()) {
        reject("rejected_result", r.job_id, r.worker_id, why);
        continue;
      }
      if (r.campaign_id != id_) {
        reject("rejected_result", r.job_id, r.worker_id,
               "result for campaign '" + r.campaign_id + "'");
        continue;
      }
      const auto job = ledger_->job(r.job_id);
      if (!job) {
        reject("rejected_result", r.job_id, r.worker_id, "unknown job");
        continue;
      }
      if (job->state == coord::JobState::kDone) {
        // A late result of another attempt: dropped, counted once per attempt.
        const std::string key = r.job_id + "#" + std::to_string(r.attempt);
        const auto winner = ledger_->result(r.job_id);
        if (winner && winner->attempt != static_cast<int>(r.attempt) && counted_.insert(key).second)
          ledger_->record_result(r.job_id, static_cast<int>(r.attempt), r.worker_id,
                                 json::object());
        publish(job->id);  // tells the sender the job is settled
        continue;
      }
      if (job->state == coord::JobState::kFailed && !r.ok) {
        publish(job->id);
        continue;
      }
      // A valid result still counts for a job that failed on its other
      // attempts: a finished result is never thrown away.
      if (!r.ok) {
        const coord::FailOutcome f = ledger_->fail(r.job_id, static_cast<int>(r.attempt),
                                                   r.worker_id, r.error, o_.max_attempts);
        if (f != coord::FailOutcome::kIgnored) {
          spdlog::warn("coordinator: job {} attempt {} failed on {}: {}", r.job_id, r.attempt,
                       r.worker_id, r.error);
          publish(r.job_id);
        }
        continue;
      }
      json payload;
      try {
        payload = json::parse(r.payload_json);
      } catch (const json::exception& e) {
        reject("rejected_result", r.job_id, r.worker_id,
               std::string("payload is not JSON: ") + e.what());
        continue;
      }
      if (job->kind == coord::JobKind::kPlan) {
        // The result counts only once the dataset itself is in the ledger;
        // the worker re-sends both until it sees the job done.
        const auto info = ledger_->dataset_info(r.job_id);
        if (!info || !info->complete) continue;
        if (!payload.is_object() || payload.value("content_hash", "") != info->content_hash) {
          reject("rejected_result", r.job_id, r.worker_id,
                 "planner result does not match the stored dataset");
          continue;
        }
      } else if (job->kind == coord::JobKind::kBound) {
        try {
          coord::check_bound_payload(payload);
        } catch (const InputError& e) {
          reject("rejected_result", r.job_id, r.worker_id, e.what());
          continue;
        }
      } else if (!payload.is_object() || !payload.contains("metrics") ||
                 !payload.contains("train")) {
        reject("rejected_result", r.job_id, r.worker_id,
               "trainer result lacks 'metrics' or 'train'");
        continue;
      }
      const coord::RecordOutcome out =
          ledger_->record_result(r.job_id, static_cast<int>(r.attempt), r.worker_id, payload);
      if (out == coord::RecordOutcome::kAccepted) {
        spdlog::info("coordinator: job {} done (attempt {}, {}, {:.1f} s)", r.job_id, r.attempt,
                     r.worker_id, r.run_seconds);
      } else {
        spdlog::warn("coordinator: result of {} attempt {} from {}: {}", r.job_id, r.attempt,
                     r.worker_id, coord::outcome_name(out));
      }
      publish(r.job_id);
    }
  }

  void assign() {
    if (workers_.empty()) return;
    std::map<std::string, int> busy;
    for (const auto& j : ledger_->jobs_in_state(coord::JobState::kAssigned)) ++busy[j.worker];
    for (const auto& j : ledger_->jobs_in_state(coord::JobState::kRunning)) ++busy[j.worker];
    int free_total = 0;
    for (const auto& [wid, w] : workers_)
      if (!w.suspended) free_total += std::max(0, static_cast<int>(w.slots) - busy[wid]);
    if (free_total == 0) return;  // the common case in a big campaign: every slot busy
    // A page of ready jobs at a time, not the whole queue (thousands in a big
    // campaign): as many as slots are free, plus those no free worker can take.
    std::set<std::string> untakeable;
    for (;;) {
      const size_t limit = static_cast<size_t>(free_total) + untakeable.size();
      const std::vector<std::string> ready = ledger_->ready_jobs(limit);
      bool assigned = false;
      for (const std::string& job_id : ready) {
        if (free_total == 0) break;
        if (untakeable.count(job_id)) continue;
        const auto job = ledger_->job(job_id);
        if (!job) continue;
        const dds::JobKind kind = to_dds(job->kind);
        // Fill the least busy worker first, so load spreads over hosts.
        const std::string* best = nullptr;
        int best_free = 0;
        for (const auto& [wid, w] : workers_) {
          if (w.suspended || !w.roles.count(kind)) continue;
          const int free = static_cast<int>(w.slots) - busy[wid];
          if (free > best_free) {
            best_free = free;
            best = &wid;
          }
        }
        if (!best) {
          untakeable.insert(job_id);
          continue;
        }
        if (auto a = ledger_->assign(job_id, *best, o_.lease_s)) {
          ++busy[*best];
          --free_total;
          assigned = true;
          spdlog::info("coordinator: {} -> {} (attempt {}): {}", job_id, *best, a->attempt,
                       coord::job_summary(job->descriptor));
          publish(job_id);
        }
      }
      // Done: no slot left, the queue exhausted, or nothing more fits.
      if (free_total == 0 || !assigned || ready.size() < limit) break;
    }
  }

  CoordinatorOptions o_;
  const std::atomic<bool>& stop_;
  coord::Campaign campaign_;
  std::shared_ptr<coord::LedgerLock> lock_;
  std::unique_ptr<coord::Ledger> ledger_;
  std::string id_;
  std::string coordinator_name_;
  dds::Participant participant_;
  dds::Topic<dds::Campaign> t_campaign_;
  dds::Topic<dds::Job> t_job_;
  dds::Topic<dds::Worker> t_worker_;
  dds::Topic<dds::Progress> t_progress_;
  dds::Topic<dds::Result> t_result_;
  dds::Topic<dds::Dataset> t_dataset_;
  dds::Writer<dds::Campaign> w_campaign_;
  dds::Writer<dds::Job> w_job_;
  dds::Writer<dds::Dataset> w_dataset_;
  dds::Reader<dds::Worker> r_worker_;
  dds::Reader<dds::Progress> r_progress_;
  dds::Reader<dds::Result> r_result_;
  dds::Reader<dds::Dataset> r_dataset_;
  dds::Reader<dds::Campaign> r_campaign_;  // other coordinators of this campaign
  dds::WaitSet waitset_;
  std::map<std::string, WorkerInfo> workers_;
  std::set<std::string> served_;
  std::set<std::string> counted_;  // "job#attempt" of duplicates already counted
  Senders senders_;                // who may speak for which worker
  std::map<std::string, std::set<std::string>> asked_;  // job -> workers it was assigned to
  std::vector<std::string> job_ids_;                    // every job, until run() has published them
  std::vector<std::string> to_publish_;  // jobs to publish after this tick's commit, in order
  std::set<std::string> queued_;         // the same, for dedup
};

}  // namespace

CampaignOutcome run_coordinator(const CoordinatorOptions& options, const std::atomic<bool>& stop) {
  CoordinatorNode node(options, stop);
  return node.run();
}

}  // namespace tom::workers
