#include "workers/nodes/coordinator_node.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <map>
#include <optional>
#include <set>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "coordinator/adaptive/plan.h"
#include "coordinator/analysis/ledger_records.h"
#include "coordinator/campaign/campaign.h"
#include "coordinator/campaign/jobs.h"
#include "coordinator/dispatch.h"
#include "sim/base/error.h"
#include "workers/dds/dds.h"
#include "workers/nodes/dataset_cache.h"
#include "workers/nodes/loop.h"
#include "workers/nodes/version.h"
#include "workers/protocol/protocol.h"
#include "workers/protocol/senders.h"

namespace tom::workers {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

std::string campaign_id_of(const coord::Ledger& ledger) {
  return ledger.spec_hash();
}

namespace {

// The longest the loop waits without an event: expired leases return to the
// queue and the queue is assigned at least this often.
constexpr auto kPassTimeout = std::chrono::milliseconds(200);
// How often the ledger file is checked and the counts are published.
constexpr auto kCountsEvery = std::chrono::seconds(1);
static_assert(kPassTimeout < kCountsEvery, "the counts step rides on the loop's passes");

// The WaitSet tokens of the readers: a pass takes only from those that fired.
enum ReaderToken : dds::WaitSet::Token { kWorkers = 1, kProgress, kResults, kDatasets };

// The DDS kind of a job is the role of the worker that runs it
// (coord::role_for).
protocol::JobKind to_dds(coord::Role r) {
  return r == coord::Role::kTrain ? protocol::JobKind::kTrain : protocol::JobKind::kPlan;
}

coord::Role to_role(protocol::JobKind k) {
  return k == protocol::JobKind::kTrain ? coord::Role::kTrain : coord::Role::kPlan;
}

protocol::JobState to_dds(coord::JobState s) {
  switch (s) {
    case coord::JobState::kPending:
      return protocol::JobState::kPending;
    case coord::JobState::kAssigned:
      return protocol::JobState::kAssigned;
    case coord::JobState::kRunning:
      return protocol::JobState::kRunning;
    case coord::JobState::kDone:
      return protocol::JobState::kDone;
    case coord::JobState::kFailed:
      return protocol::JobState::kFailed;
  }
  return protocol::JobState::kPending;
}

coord::WorkerAnnouncement announcement(const protocol::Worker& w) {
  coord::WorkerAnnouncement a;
  for (const protocol::JobKind k : w.roles) a.roles.insert(to_role(k));
  a.slots = w.total_slots;
  a.pid = w.pid;
  a.campaign = w.campaign_id;
  a.host = w.host;
  return a;
}

coord::ResultMessage result_message(const protocol::Result& r) {
  coord::ResultMessage m;
  m.job = r.job_id;
  m.campaign = r.campaign_id;
  m.worker = r.worker_id;
  m.attempt = static_cast<int>(r.attempt);
  m.ok = r.ok;
  m.error = r.error;
  m.payload_json = r.payload_json;
  return m;
}

class CoordinatorNode {
 public:
  CoordinatorNode(const CoordinatorOptions& o, const std::atomic<bool>& stop)
      : o_(o),
        stop_(stop),
        campaign_(coord::load_campaign(o.campaign_path, o.max_jobs)),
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
        w_campaign_(participant_, t_campaign_, protocol::qos::campaign()),
        w_job_(participant_, t_job_, protocol::qos::job()),
        w_dataset_(participant_, t_dataset_, protocol::qos::dataset()),
        r_worker_(participant_, t_worker_, protocol::qos::worker_reader()),
        r_progress_(participant_, t_progress_, protocol::qos::progress()),
        r_result_(participant_, t_result_, protocol::qos::result()),
        r_dataset_(participant_, t_dataset_, protocol::qos::dataset()),
        // 16 a key: a rival's claim is not replaced by this one's own sample.
        r_campaign_(participant_, t_campaign_, protocol::qos::campaign().keep_last(16)),
        waitset_(participant_),
        senders_(!o.security_dir.empty(), o.security_dir.empty()
                                              ? protocol::Roster()
                                              : protocol::Roster::load(o.security_dir)) {
    if (o.lease_s <= 0) throw InputError("--lease must be > 0 seconds");
    if (o.max_attempts < 0) throw InputError("--max-attempts must be >= 0");
    if (o.max_lost < 0) throw InputError("--max-lost must be >= 0");
    ledger_->check_integrity();  // damaged or gone backwards: exit 1 before any work
    int inserted = 0;
    {
      // A chunk of descriptors at a time, all in one transaction: the whole
      // expansion at once was the coordinator's peak memory (2 KB per job).
      coord::LedgerBatch batch(*ledger_);
      if (campaign_.adaptive.present) {
        // The plan's jobs so far; the rest follow from results (extend_plan).
        all_jobs_ = coord::expand_jobs(campaign_, o.max_jobs);
        for (size_t i = 0; i < all_jobs_.size(); ++i) job_index_[all_jobs_[i].id] = i;
        inserted = extend_plan(/*publish_new=*/false);
        for (const coord::JobRecord& j : ledger_->jobs()) job_ids_.push_back(j.id);
      } else {
        coord::expand_jobs_in_chunks(campaign_, o.max_jobs, 1024,
                                     [&](std::vector<coord::Job>& jobs) {
                                       inserted += ledger_->insert_jobs(jobs);
                                       // The ledger holds exactly this campaign's jobs.
                                       for (const coord::Job& j : jobs) job_ids_.push_back(j.id);
                                     });
      }
      batch.commit();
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
    waitset_.attach_data(r_worker_, kWorkers);
    waitset_.attach_data(r_progress_, kProgress);
    waitset_.attach_data(r_result_, kResults);
    waitset_.attach_data(r_dataset_, kDatasets);
    // One 1 KiB record per job for the whole campaign, not 4 KiB
    // (docs/performance.md, "Coordinator memory"). A secure domain's
    // permissions do not let the coordinator read tomsweep/Job.
    if (o.security_dir.empty()) w_job_.keep_exact_size_history();
  }

  CampaignOutcome run() {
    claim_campaign();
    publish_ledger();
    publish_campaign(protocol::CampaignState::kRunning);
    Ticker every_second(kCountsEvery);
    CampaignOutcome outcome = CampaignOutcome::kStopped;
    while (!stop_) {
      const Fired fired{waitset_.wait(kPassTimeout)};
      for (const dds::ReaderBase* r : std::initializer_list<const dds::ReaderBase*>{
               &r_worker_, &r_progress_, &r_result_, &r_dataset_})
        senders_.learn(*r);
      tick(fired);
      flush_publishes();
      if (every_second.due()) {
        if (const auto end = once_a_second()) {
          outcome =
              *end == coord::CampaignEnd::kDone ? CampaignOutcome::kDone : CampaignOutcome::kFailed;
          if (o_.on_end) o_.on_end(outcome == CampaignOutcome::kDone);
          break;
        }
      }
    }
    finish(outcome);
    return outcome;
  }

  coord::Ledger& ledger() { return *ledger_; }

 private:
  // Every job and every complete dataset of the ledger, for workers (and a
  // coordinator resuming) to start from.
  void publish_ledger() {
    // One job record at a time: all of them at once (20k jobs: ~40 MB) only
    // raised the peak memory.
    for (const std::string& id : job_ids_)
      if (const auto j = ledger_->job(id)) publish_now(*j);
    job_ids_ = {};
    for (const auto& d : ledger_->datasets())
      if (d.complete) serve_dataset(d.id);
  }

  // Group commit: everything one pass of the loop takes and decides is one
  // transaction and one fsync (plus one for the results log). Nothing of it
  // is published before the commit, so no worker sees a result acknowledged
  // or a job assigned that a crash could still undo.
  void tick(const Fired& fired) {
    coord::LedgerBatch batch(*ledger_);
    if (fired(kDatasets)) take_datasets();
    senders_.note_announcers(r_worker_);
    drop_departed_workers();  // before take_workers binds anyone new
    if (fired(kWorkers)) take_workers();
    if (fired(kProgress)) take_progress();
    if (fired(kResults)) take_results();
    expire_leases();
    assign();
    batch.commit();
  }

  void expire_leases() {
    for (const auto& id : ledger_->expire_leases(o_.max_lost)) {
      const auto j = ledger_->job(id);
      if (!j) continue;
      spdlog::warn("coordinator: lease of {} expired; job returns to the queue", id);
      publish(id);
      suspend(j->worker, id);
    }
  }

  // Checks the ledger file, publishes the counts; how the campaign ended,
  // if it did.
  std::optional<coord::CampaignEnd> once_a_second() {
    ledger_->check_alive();  // stop at once on a damaged ledger (exit 1)
    if (campaign_.adaptive.present) {
      coord::LedgerBatch batch(*ledger_);
      extend_plan(/*publish_new=*/true);
      batch.commit();
      flush_publishes();
    }
    const coord::LedgerCounts c = ledger_->counts();
    publish_campaign(protocol::CampaignState::kRunning, &c);
    if (o_.on_tick) o_.on_tick(c);
    return coord::campaign_end(c, [&] { return !ledger_->ready_jobs(1).empty(); });
  }

  // Adaptive campaigns: plans again from the ledger's trainer results when
  // they changed, inserts the jobs the plan now wants (and publishes them if
  // asked). Returns the number inserted. The plan reads the ledger alone, so
  // a restarted coordinator decides the same.
  // Each result is read once (results_after) and each job is looked up in
  // the ledger once, so a campaign of N runs costs O(N) reads in all; only
  // the plan itself, arithmetic over the records, is redone per change.
  int extend_plan(bool publish_new) {
    const coord::LedgerCounts c = ledger_->counts();
    const size_t done = static_cast<size_t>(c.by_state.at(coord::JobState::kDone));
    if (plan_ && done == planned_at_done_) return 0;
    for (const coord::ResultRecord& r : ledger_->results_after(coord::JobKind::kTrain, &cursor_))
      results_[r.job] = coord::run_record(*ledger_, r);
    plan_ = coord::plan_adaptive(campaign_, all_jobs_, results_);
    planned_at_done_ = done;
    std::vector<coord::Job> add;
    for (const std::string& id : plan_->wanted) {
      if (in_ledger_.count(id)) continue;
      if (ledger_->job(id)) {
        in_ledger_.insert(id);
        continue;
      }
      add.push_back(all_jobs_[job_index_.at(id)]);
    }
    if (add.empty()) return 0;
    const int n = ledger_->insert_jobs(add);
    for (const coord::Job& j : add) {
      in_ledger_.insert(j.id);
      if (publish_new) publish(j.id);
    }
    const std::vector<std::string> lines = plan_->status_lines();
    spdlog::info("coordinator: adaptive plan: {} new job(s), {} of {} trainer runs so far", n,
                 plan_->trainer_wanted, plan_->trainer_jobs);
    for (const std::string& l : lines) spdlog::info("coordinator:   {}", l);
    return n;
  }

  void finish(CampaignOutcome outcome) {
    if (outcome == CampaignOutcome::kStopped && o_.release_on_stop) {
      // Before anything slow: the stop watchdog may end the process soon.
      const auto released = ledger_->release_interrupted();
      if (!released.empty())
        spdlog::warn("coordinator: {} interrupted job(s) back in the queue", released.size());
    }
    const coord::LedgerCounts c = ledger_->counts();
    publish_campaign(outcome == CampaignOutcome::kDone     ? protocol::CampaignState::kDone
                     : outcome == CampaignOutcome::kFailed ? protocol::CampaignState::kFailed
                                                           : protocol::CampaignState::kStopped,
                     &c);
    if (o_.on_tick) o_.on_tick(c);
    // Stopped (a signal): the command has under a second to end, so wait less.
    const auto acks = stop_ ? std::chrono::milliseconds(200) : std::chrono::milliseconds(2000);
    w_job_.wait_for_acks(acks);
    w_campaign_.wait_for_acks(acks);
  }

  // One coordinator per campaign on a domain: another one already running
  // it (with its own ledger) would hand the same jobs out twice. A start-up
  // handshake on tomsweep/Campaign: this coordinator writes its claim
  // (protocol::is_startup_claim), then listens for kOwnerWait. A rival's real
  // sample (it is past its own handshake) means that one runs; a rival's
  // claim (it starts now too) is settled by the lower "host:pid" name, which
  // both sides compute alike. The loser throws InputError naming the winner.
  // Two claims closer than discovery takes are settled too: the winner of
  // the earlier window writes real samples once a second, which the later
  // one sees inside its own window.
  void claim_campaign() {
    constexpr auto kOwnerWait = std::chrono::milliseconds(2000);
    protocol::Campaign claim;
    claim.campaign_id = id_;
    claim.name = campaign_.name;
    claim.spec_hash = ledger_->spec_hash();
    claim.state = protocol::CampaignState::kRunning;
    claim.coordinator = coordinator_name_;
    claim.started_unix_ms = static_cast<int64_t>(std::llround(ledger_->started() * 1000.0));
    w_campaign_.write(claim);
    const auto end = Clock::now() + kOwnerWait;
    while (Clock::now() < end && !stop_) {
      r_campaign_.wait_for_data(std::chrono::milliseconds(100));
      for (auto& s : r_campaign_.read(64)) {
        if (!s.info.valid || s.info.instance_state != dds::InstanceState::kAlive) continue;
        if (s.info.publication == w_campaign_.instance_handle()) continue;
        const protocol::Campaign& c = s.data;
        if (c.campaign_id != id_ || c.state != protocol::CampaignState::kRunning) continue;
        const std::string refusal =
            "; this coordinator (" + coordinator_name_ + ", ledger " + o_.db + ") refuses to start";
        if (!protocol::is_startup_claim(c))
          throw InputError("campaign '" + campaign_.name + "' (" + id_ +
                           ") already has a coordinator on DDS domain " +
                           std::to_string(o_.domain) + ": " + c.coordinator + refusal);
        if (c.coordinator < coordinator_name_)
          throw InputError("campaign '" + campaign_.name + "' (" + id_ + "): coordinator " +
                           c.coordinator + " started it on DDS domain " +
                           std::to_string(o_.domain) +
                           " at the same time and runs it (of coordinators starting together "
                           "the lower host:pid runs)" +
                           refusal);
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
    protocol::Job m;
    m.job_id = j.id;
    m.campaign_id = id_;
    m.kind = to_dds(coord::role_for(j.kind));
    m.descriptor_json = j.descriptor.dump();
    m.state = to_dds(j.state);
    m.attempt = static_cast<uint32_t>(j.attempt);
    m.worker_id = j.worker;
    m.lease_seconds = static_cast<uint32_t>(std::ceil(o_.lease_s));
    if (j.state == coord::JobState::kAssigned || j.state == coord::JobState::kRunning)
      m.inputs_json = inputs_json(j);
    if (!j.worker.empty())
      if (const auto p = senders_.participant(j.worker)) m.worker_participant = dds::to_hex(*p);
    makers_.asked(j.id, j.kind, j.worker);
    w_job_.write(m);
  }

  // {"dataset id": "content hash"} of every input dataset of `j` whose
  // planner result is committed: the only bytes a worker may run `j` on
  // (docs/security.md, "Content-addressed inputs"). Planner jobs have none.
  std::string inputs_json(const coord::JobRecord& j) {
    if (j.kind == coord::JobKind::kPlan || j.deps.empty()) return "";
    json inputs = json::object();
    for (const std::string& d : j.deps)
      if (const std::string h = committed_hash(d); !h.empty()) inputs[d] = h;
    return inputs.dump();
  }

  // The content hash of dataset `id` as its committed planner result holds
  // it (the coordinator committed it only once its own copy verified); ""
  // while the planner job is not done.
  std::string committed_hash(const std::string& id) {
    if (const auto it = committed_.find(id); it != committed_.end()) return it->second;
    const auto r = ledger_->result(id);
    if (!r || r->kind != coord::JobKind::kPlan || !r->payload.is_object()) return "";
    const auto h = r->payload.find("content_hash");
    if (h == r->payload.end() || !h->is_string()) return "";
    return committed_[id] = h->get<std::string>();
  }

  void publish_campaign(protocol::CampaignState state,
                        const coord::LedgerCounts* counts = nullptr) {
    coord::LedgerCounts local;
    if (!counts) {
      local = ledger_->counts();
      counts = &local;
    }
    protocol::Campaign m;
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
      protocol::Dataset c = protocol::dataset_chunk_header(
          id_, id, info->content_hash, static_cast<uint64_t>(info->total_size),
          static_cast<uint32_t>(info->chunk_count), static_cast<uint32_t>(i));
      c.chunk = std::move(*bytes);
      w_dataset_.write(c);
    }
    served_.insert(id);
  }

  void take_datasets() {
    for (auto& s : r_dataset_.take(64)) {
      if (!s.info.valid || s.info.publication == w_dataset_.instance_handle()) continue;
      const protocol::Dataset& d = s.data;
      if (d.campaign_id != id_) {
        reject(coord::EventKind::kRejectedChunk, d.dataset_id, "",
               "dataset chunk of campaign '" + d.campaign_id + "'");
        continue;
      }
      if (served_.count(d.dataset_id)) continue;  // already complete and served
      if (const auto why = chunk_problem(s.info, d.dataset_id)) {
        if (senders_.first_time("chunk " + d.dataset_id + " " + *why))
          reject(coord::EventKind::kRejectedChunk, d.dataset_id, "", *why);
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
    for (const auto& id : workers_.ids()) {
      if (!senders_.departed(id)) continue;
      senders_.gone(id);
      lost_worker(id);
    }
  }

  // No new job for the worker of a lapsed lease (WorkerTable::suspend); a
  // live worker announces itself again with its next heartbeat.
  void suspend(const std::string& worker, const std::string& job) {
    if (!workers_.suspend(worker)) return;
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
            senders_.check(id, *from))
          continue;
        if (s.info.instance_state != dds::InstanceState::kAlive) {
          senders_.gone(id);
          lost_worker(id);
        }
        continue;
      }
      if (!s.data.campaign_id.empty() && s.data.campaign_id != id_)
        continue;  // serves another campaign
      const std::optional<std::string> why =
          from ? senders_.announce(id, s.data.host, *from)
               : "announced by a writer that left before it was read";
      if (why) {
        if (senders_.first_time("worker " + *why))
          reject(coord::EventKind::kRejectedWorker, "", id, *why);
        continue;
      }
      const coord::AnnounceOutcome out = workers_.announce(id, announcement(s.data));
      if (out.restarted_from) restarted_worker(id, *out.restarted_from, s.data.pid);
      if (out.joined)
        spdlog::info("coordinator: worker {} joined ({} slot(s))", id, s.data.total_slots);
      if (s.data.version != version() &&
          senders_.first_time("build " + id + " " + std::string(s.data.version))) {
        // Served, not refused: the results name their build, and the report
        // flags runs of one grid point that ran under different settings.
        const std::string what = "worker " + id + " runs " + std::string(s.data.version) +
                                 ", the coordinator " + version();
        spdlog::warn("coordinator: {}; results of this campaign may differ by build", what);
        ledger_->log_event(coord::EventKind::kMixedBuild, "", id, what);
      }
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
    // Stopping: the workers stop with us (run stops its own after setting
    // the flag; a terminal's Ctrl-C reaches them too). What they held is
    // released as interrupted when the loop ends, costing no lost count, and
    // said once as such, not as a lost worker.
    if (stop_) return;
    if (!workers_.remove(id)) return;
    const auto released = ledger_->release_worker(id, o_.max_lost);
    spdlog::warn("coordinator: worker {} lost its liveliness; {} job(s) return to the queue", id,
                 released.size());
    for (const auto& j : released) publish(j);
  }

  void take_progress() {
    for (auto& s : r_progress_.take()) {
      if (!s.info.valid) continue;
      const protocol::Progress& p = s.data;
      if (p.campaign_id != id_) continue;
      if (const auto why = sender_problem(r_progress_, s.info, p.worker_id)) {
        if (senders_.first_time("progress " + p.job_id + "#" + std::to_string(p.attempt) + *why))
          reject(coord::EventKind::kRejectedProgress, p.job_id, p.worker_id, *why);
        continue;
      }
      const auto j = ledger_->job(p.job_id);
      if (!j) continue;
      const int attempt = static_cast<int>(p.attempt);
      switch (coord::progress_action(j->state)) {
        case coord::ProgressAction::kMarkRunning:
          if (ledger_->mark_running(p.job_id, attempt, p.worker_id, o_.lease_s)) publish(p.job_id);
          break;
        case coord::ProgressAction::kRenewLease:
          ledger_->renew_lease(p.job_id, attempt, p.worker_id, o_.lease_s);
          break;
        case coord::ProgressAction::kIgnore:
          break;
      }
    }
  }

  void reject(coord::EventKind kind, const std::string& job, const std::string& worker,
              const std::string& why) {
    spdlog::warn("coordinator: rejected sample (job '{}', worker '{}'): {}", job, worker, why);
    ledger_->log_event(kind, job, worker, why);
  }

  // nullopt if the writer of a sample may speak for worker_id (senders.h);
  // otherwise why not.
  std::optional<std::string> sender_problem(const dds::ReaderBase& reader,
                                            const dds::SampleInfo& info,
                                            const std::string& worker_id) {
    const auto from = senders_.participant_of(reader, info.publication);
    if (!from) return "sent by a writer that left before its sample was read";
    return senders_.check(worker_id, *from);
  }

  // nullopt if a chunk of dataset `id` (a planner job's id) comes from the
  // participant of a worker that was asked to make it; otherwise why not.
  std::optional<std::string> chunk_problem(const dds::SampleInfo& info, const std::string& id) {
    const auto from = senders_.participant_of(r_dataset_, info.publication);
    if (!from) return "sent by a writer that left before its chunk was read";
    const auto j = ledger_->job(id);
    const std::set<std::string> asked = makers_.of(id, j ? j->worker : "");
    if (asked.empty())
      return "chunk of dataset '" + id + "', which no worker was asked to make, sent by " +
             senders_.describe(*from);
    std::optional<std::string> why;
    for (const auto& w : asked)
      if (!(why = senders_.check(w, *from))) return std::nullopt;
    return why;
  }

  void take_results() {
    for (auto& s : r_result_.take()) {
      if (!s.info.valid) continue;
      const coord::ResultMessage r = result_message(s.data);
      coord::ResultFacts facts;
      facts.campaign = id_;
      facts.sender_problem = sender_problem(r_result_, s.info, r.worker);
      facts.job = ledger_->job(r.job);
      if (facts.job && facts.job->state == coord::JobState::kDone)
        if (const auto winner = ledger_->result(r.job)) facts.winner_attempt = winner->attempt;
      if (facts.job && facts.job->kind == coord::JobKind::kPlan)
        facts.dataset = ledger_->dataset_info(r.job);
      carry_out(judge_.judge(r, facts), r, s.data.run_seconds);
    }
  }

  // Applies the verdict on result `r` to the ledger and queues what changed.
  void carry_out(const coord::ResultVerdict& v, const coord::ResultMessage& r, double run_s) {
    switch (v.action) {
      case coord::ResultAction::kReject:
        reject(coord::EventKind::kRejectedResult, r.job, r.worker, v.why);
        return;
      case coord::ResultAction::kWait:
        return;
      case coord::ResultAction::kCountDuplicate:
        ledger_->record_result(r.job, r.attempt, r.worker, json::object());
        publish(r.job);
        return;
      case coord::ResultAction::kSettled:
        publish(r.job);  // tells the sender the job is settled
        return;
      case coord::ResultAction::kFail:
        if (ledger_->fail(r.job, r.attempt, r.worker, r.error, o_.max_attempts) !=
            coord::FailOutcome::kIgnored) {
          spdlog::warn("coordinator: job {} attempt {} failed on {}: {}", r.job, r.attempt,
                       r.worker, r.error);
          publish(r.job);
        }
        return;
      case coord::ResultAction::kRecord:
        break;
    }
    const coord::RecordOutcome out = ledger_->record_result(r.job, r.attempt, r.worker, v.payload);
    if (out == coord::RecordOutcome::kAccepted) {
      spdlog::info("coordinator: job {} done (attempt {}, {}, {:.1f} s)", r.job, r.attempt,
                   r.worker, run_s);
    } else {
      spdlog::warn("coordinator: result of {} attempt {} from {}: {}", r.job, r.attempt, r.worker,
                   coord::outcome_name(out));
    }
    publish(r.job);
  }

  // The ledger as the queue of coord::assign_ready; assigning publishes.
  class LedgerQueue : public coord::JobQueue {
   public:
    explicit LedgerQueue(CoordinatorNode& node) : node_(node) {}
    std::vector<std::string> ready(size_t limit, const std::set<coord::Role>& roles) override {
      return node_.ledger_->ready_jobs(limit, coord::kinds_for(roles));
    }
    std::optional<coord::JobKind> kind(const std::string& id) override {
      job_ = node_.ledger_->job(id);
      if (!job_) return std::nullopt;
      return job_->kind;
    }
    bool assign(const std::string& id, const std::string& worker) override {
      const auto a = node_.ledger_->assign(id, worker, node_.o_.lease_s);
      if (!a) return false;
      spdlog::info("coordinator: {} -> {} (attempt {}): {}", id, worker, a->attempt,
                   job_ && job_->id == id ? coord::job_summary(job_->descriptor) : "");
      node_.publish(id);
      return true;
    }

   private:
    CoordinatorNode& node_;
    std::optional<coord::JobRecord> job_;  // the job kind() read last
  };

  void assign() {
    if (workers_.empty()) return;
    coord::BusyCount busy;
    for (const auto& j : ledger_->jobs_in_state(coord::JobState::kAssigned)) ++busy[j.worker];
    for (const auto& j : ledger_->jobs_in_state(coord::JobState::kRunning)) ++busy[j.worker];
    LedgerQueue queue(*this);
    coord::assign_ready(workers_, busy, queue);
  }

  CoordinatorOptions o_;
  const std::atomic<bool>& stop_;
  coord::Campaign campaign_;
  std::shared_ptr<coord::LedgerLock> lock_;
  std::unique_ptr<coord::Ledger> ledger_;
  std::string id_;
  std::string coordinator_name_;
  dds::Participant participant_;
  dds::Topic<protocol::Campaign> t_campaign_;
  dds::Topic<protocol::Job> t_job_;
  dds::Topic<protocol::Worker> t_worker_;
  dds::Topic<protocol::Progress> t_progress_;
  dds::Topic<protocol::Result> t_result_;
  dds::Topic<protocol::Dataset> t_dataset_;
  dds::Writer<protocol::Campaign> w_campaign_;
  dds::Writer<protocol::Job> w_job_;
  dds::Writer<protocol::Dataset> w_dataset_;
  dds::Reader<protocol::Worker> r_worker_;
  dds::Reader<protocol::Progress> r_progress_;
  dds::Reader<protocol::Result> r_result_;
  dds::Reader<protocol::Dataset> r_dataset_;
  dds::Reader<protocol::Campaign> r_campaign_;  // other coordinators of this campaign
  dds::WaitSet waitset_;
  coord::WorkerTable workers_;
  std::set<std::string> served_;
  std::map<std::string, std::string> committed_;  // dataset id -> committed content hash
  coord::ResultJudge judge_;
  protocol::Senders senders_;         // who may speak for which worker
  coord::DatasetMakers makers_;       // who may send a planner job's dataset
  std::vector<std::string> job_ids_;  // every job, until run() has published them
  // Adaptive campaigns: the full grid, and the plan at the last count of done jobs.
  std::vector<coord::Job> all_jobs_;
  std::optional<coord::AdaptivePlan> plan_;
  size_t planned_at_done_ = 0;
  std::map<std::string, coord::RunRecord> results_;  // trainer results read so far
  int64_t cursor_ = 0;                               // results_after's cursor
  std::set<std::string> in_ledger_;                  // wanted jobs known to be inserted
  std::map<std::string, size_t> job_index_;          // id -> index in all_jobs_
  std::vector<std::string> to_publish_;  // jobs to publish after this tick's commit, in order
  std::set<std::string> queued_;         // the same, for dedup
};

}  // namespace

CampaignOutcome run_coordinator(const CoordinatorOptions& options, const std::atomic<bool>& stop) {
  CoordinatorNode node(options, stop);
  return node.run();
}

}  // namespace tom::workers
