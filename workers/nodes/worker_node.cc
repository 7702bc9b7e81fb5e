#include "workers/nodes/worker_node.h"

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <thread>
#include <utility>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "sim/base/error.h"
#include "sim/base/files.h"
#include "workers/dds/dds.h"
#include "workers/nodes/dataset_cache.h"
#include "workers/nodes/job_runner.h"
#include "workers/nodes/loop.h"
#include "workers/nodes/outbox.h"
#include "workers/nodes/version.h"
#include "workers/protocol/protocol.h"
#include "workers/protocol/senders.h"

namespace tom::workers {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

// The longest the loop waits without an event: owners are followed, held
// chunks looked at again and finished jobs reaped at least this often.
constexpr auto kPassTimeout = std::chrono::milliseconds(250);

// The WaitSet tokens: a pass takes only from the readers that fired.
enum WaitToken : dds::WaitSet::Token { kJobs = 1, kDatasets, kCampaigns, kJobFinished };

// Free space below which a failed write is blamed on the disk.
constexpr uint64_t kMinFreeBytes = 64ull << 20;

// Why `dir` cannot take writes ("DIR: no space left (N KiB free)", "DIR: not
// writable: REASON"), or nullopt if it can.
std::optional<std::string> disk_problem(const std::string& dir) {
  struct statvfs st {};
  if (::statvfs(dir.c_str(), &st) == 0) {
    const uint64_t free_bytes = static_cast<uint64_t>(st.f_bavail) * st.f_frsize;
    if (free_bytes < kMinFreeBytes)
      return dir + ": no space left (" + std::to_string(free_bytes >> 10) + " KiB free)";
  }
  const std::string probe = dir + "/.write-probe";
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return dir + ": not writable: " + std::strerror(errno);
  const bool ok = ::write(fd, "x", 1) == 1 && ::fsync(fd) == 0;
  const std::string why = ok ? "" : std::strerror(errno);
  ::close(fd);
  ::unlink(probe.c_str());
  if (ok) return std::nullopt;
  return dir + ": not writable: " + why;
}

std::string default_cache_dir() {
  const char* home = std::getenv("HOME");
  return std::string(home && *home ? home : "/tmp") + "/.cache/tomsweep";
}

std::string hostname() {
  char buf[256] = {};
  gethostname(buf, sizeof buf - 1);
  return buf;
}

class WorkerNode;

// A Dataset chunk and the participant that wrote it.
struct HeldChunk {
  protocol::Dataset chunk;
  dds::Guid from{};
};

// One job running on a slot, and the context its body runs in.
struct Running final : JobContext {
  Running(WorkerNode& n, const protocol::Job& j) : node(n), job(j) {}
  WorkerNode& node;
  protocol::Job job;
  std::atomic<bool> cancelled{false};
  std::atomic<bool> finished{false};
  std::thread thread;
  std::mutex mu;
  protocol::Progress progress;  // latest, re-sent as the heartbeat

  void report(const std::function<void(protocol::Progress&)>& edit) override;
  const std::atomic<bool>& cancel() const override { return cancelled; }
  void publish_dataset(const std::string& id, const std::vector<uint8_t>& bytes,
                       const std::string& hash) override;
  std::optional<std::vector<uint8_t>> await_dataset(const std::string& id, const std::string& hash,
                                                    double timeout_s) override;
  void warn(const std::string& message) override;
};

class WorkerNode {
  friend struct Running;  // a job's context publishes through the node

 public:
  WorkerNode(const WorkerOptions& o, const std::atomic<bool>& stop)
      : o_(o),
        stop_(stop),
        id_(o.id.empty() ? hostname() + ":" + std::to_string(getpid()) : o.id),
        cache_dir_(o.cache_dir.empty() ? default_cache_dir() : o.cache_dir),
        datasets_(cache_dir_ + "/datasets"),
        outbox_(cache_dir_ + "/outbox"),
        participant_(o.domain, o.dds_config),
        t_job_(participant_),
        t_worker_(participant_),
        t_progress_(participant_),
        t_result_(participant_),
        t_dataset_(participant_),
        t_campaign_(participant_),
        w_worker_(participant_, t_worker_, protocol::qos::worker()),
        w_progress_(participant_, t_progress_, protocol::qos::progress()),
        w_result_(participant_, t_result_, protocol::qos::result()),
        w_dataset_(participant_, t_dataset_, protocol::qos::dataset()),
        r_job_(participant_, t_job_, protocol::qos::job_reader()),
        r_dataset_(participant_, t_dataset_, protocol::qos::dataset()),
        r_campaign_(participant_, t_campaign_, protocol::qos::campaign()),
        waitset_(participant_),
        wake_(participant_) {
    slots_ =
        o.slots > 0 ? o.slots : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    fs::create_directories(cache_dir_ + "/checkpoints");
    fs::create_directories(cache_dir_ + "/runs");
    // What killed writers left (the cache may be shared by the workers of
    // one `run`: a live worker's temporary files keep their live pid).
    const auto stale = remove_stale_temporaries(cache_dir_, true);
    if (!stale.empty())
      spdlog::info("worker {}: removed {} temporary file(s) of killed writes in {} (first: {})",
                   id_, stale.size(), cache_dir_, stale.front());
    waitset_.attach_data(r_job_, kJobs);
    waitset_.attach_data(r_dataset_, kDatasets);
    waitset_.attach_data(r_campaign_, kCampaigns);
    // A finished job wakes the loop at once: its result goes out without
    // waiting for the next timeout (that wait was most of a tiny job's cost).
    waitset_.attach_guard(wake_, kJobFinished);
    load_outbox();
  }

  const std::string& id() const { return id_; }

  ~WorkerNode() {
    for (auto& [id, r] : running_) r->cancelled = true;
    for (auto& [id, r] : running_)
      if (r->thread.joinable()) r->thread.join();
  }

  int run() {
    spdlog::info("worker {}: {} slot(s), roles{}{}, domain {}, cache {}", id_, slots_,
                 o_.plan ? " plan" : "", o_.train ? " train" : "", o_.domain, cache_dir_);
    announce();
    auto last_beat = Clock::now();
    while (!stop_ && !campaign_over_ && fatal().empty()) {
      const Fired fired{waitset_.wait(kPassTimeout)};
      follow_owners();
      if (fired(kCampaigns)) take_campaign();
      // Before the chunks: it names the planner each dataset may come from.
      if (fired(kJobs)) take_jobs();
      take_datasets(fired(kDatasets));
      if (refetch_wanted_.exchange(false)) refetch_datasets();
      reap();
      const auto now = Clock::now();
      if (now - last_beat >= std::chrono::duration<double>(o_.heartbeat_s)) {
        last_beat = now;
        heartbeat();
        resend_outbox();
        announce();
      }
    }
    // Stopped: withdraw first, so the coordinator hands our jobs on now
    // rather than when our liveliness lease runs out.
    if (stop_) withdraw();
    for (auto& [id, r] : running_) r->cancelled = true;
    // A trainer stops at its next batch; a planner cannot be interrupted
    // mid-episode, and the stop watchdog (signals.h) ends the process then.
    for (auto& [id, r] : running_)
      if (r->thread.joinable()) r->thread.join();
    reap();
    resend_outbox();
    // A worker that ends with its campaign withdraws too, so readers can
    // tell a worker that stopped (disposed) from one that was lost.
    if (!withdrawn_) withdraw();
    // Give reliable writers a moment to deliver what they hold (less after
    // a signal: the command has under a second; the outbox keeps the rest).
    w_result_.wait_for_acks(stop_ ? std::chrono::milliseconds(300) : std::chrono::seconds(2));
    if (const std::string f = fatal(); !f.empty()) {
      spdlog::error("worker {}: {}; stopping", id_, f);
      throw IoError(f);  // main: "tomsweep: I/O failure: ...", exit 1
    }
    spdlog::info("worker {}: stopped", id_);
    return 0;
  }

 private:
  bool accepts(protocol::JobKind k) const {
    return (k == protocol::JobKind::kPlan && o_.plan) ||
           (k == protocol::JobKind::kTrain && o_.train);
  }

  void announce() {
    if (withdrawn_) return;  // a Worker sample now would make us join again
    protocol::Worker w;
    w.worker_id = id_;
    w.host = hostname();
    w.pid = getpid();
    if (o_.plan) w.roles.push_back(protocol::JobKind::kPlan);
    if (o_.train) w.roles.push_back(protocol::JobKind::kTrain);
    w.total_slots = static_cast<uint32_t>(slots_);
    w.free_slots = static_cast<uint32_t>(std::max(0, slots_ - static_cast<int>(running_.size())));
    w.campaign_id = o_.campaign;
    w.domain_id = o_.domain;
    for (const auto& [id, r] : running_) w.running_job_ids.push_back(id);
    w.version = version();
    w_worker_.write(w);
  }

  // Disposes this worker's instance of tomsweep/Worker: to the coordinator
  // the worker is gone and its jobs return to the queue.
  void withdraw() {
    withdrawn_ = true;
    protocol::Worker w;
    w.worker_id = id_;
    w_worker_.dispose(w);
    w_worker_.wait_for_acks(std::chrono::milliseconds(200));
  }

  // Forgets campaign owners whose participant is gone (the next announcer
  // takes over) and what departed participants sent.
  void follow_owners() {
    senders_.learn(r_campaign_);
    senders_.learn(r_job_);
    senders_.learn(r_dataset_);
    std::set<dds::Guid> announcing, assigning;
    for (const dds::InstanceHandle h : r_campaign_.matched_writers())
      if (const auto g = senders_.participant_of(r_campaign_, h)) announcing.insert(*g);
    for (const dds::InstanceHandle h : r_job_.matched_writers())
      if (const auto g = senders_.participant_of(r_job_, h)) assigning.insert(*g);
    for (const auto& [campaign, o] : owners_.keep_present(announcing))
      spdlog::warn(
          "worker {}: coordinator {} of campaign {} is gone; following the next one "
          "that announces it",
          id_, o.coordinator, campaign);
    for (auto it = held_.begin(); it != held_.end();) {
      if (assigning.count(it->first)) {
        ++it;
        continue;
      }
      held_since_.erase(it->first);
      it = held_.erase(it);
    }
    // A restarted coordinator's jobs come just before its announcement: a
    // sender is named as ignored only once it stays foreign for a while.
    const auto now = Clock::now();
    for (const auto& [p, jobs] : held_)
      if (now - held_since_[p] > std::chrono::seconds(5) && judged_.insert(p).second)
        for (const auto& [id, j] : jobs)
          if (owners_.judge(j.campaign_id, p) == protocol::CampaignOwners::Verdict::kForeign)
            ignore_foreign(j.campaign_id, p, "");
  }

  // Logs once per participant and campaign that its samples are ignored.
  void ignore_foreign(const std::string& campaign, const dds::Guid& p, const std::string& name) {
    if (!foreign_.insert(campaign + " " + dds::to_hex(p)).second) return;
    const protocol::CampaignOwners::Owner* o = owners_.owner(campaign);
    spdlog::warn(
        "worker {}: ignoring campaign {} samples of participant {}{}: the campaign "
        "belongs to coordinator {} (participant {})",
        id_, campaign, dds::to_hex(p), name.empty() ? "" : " (coordinator " + name + ")",
        o ? o->coordinator : "?", o ? dds::to_hex(o->participant) : "?");
  }

  void take_campaign() {
    for (auto& s : r_campaign_.take()) {
      if (!s.info.valid) continue;
      const protocol::Campaign& c = s.data;
      if (!o_.campaign.empty() && c.campaign_id != o_.campaign) continue;
      // A coordinator in its start-up handshake may yet give way to a rival.
      if (protocol::is_startup_claim(c)) continue;
      const auto from = senders_.participant_of(r_campaign_, s.info.publication);
      if (!from) continue;  // its writer left before we read it: not an owner
      const bool running = c.state == protocol::CampaignState::kRunning;
      if (owners_.announce(c.campaign_id, c.coordinator, c.started_unix_ms, *from)) {
        spdlog::info("worker {}: campaign {} ('{}'): following coordinator {} (participant {})",
                     id_, c.campaign_id, c.name, c.coordinator, dds::to_hex(*from));
        replay_held(c.campaign_id, *from);
      }
      if (owners_.judge(c.campaign_id, *from) != protocol::CampaignOwners::Verdict::kOwner) {
        ignore_foreign(c.campaign_id, *from, c.coordinator);
        continue;
      }
      if (o_.exit_when_campaign_ends && !running && outbox_.empty() && running_.empty())
        campaign_over_ = true;
    }
  }

  // Acts on the Job samples that participant p sent for `campaign` before it
  // became the campaign's owner.
  void replay_held(const std::string& campaign, const dds::Guid& p) {
    auto it = held_.find(p);
    if (it == held_.end()) return;
    std::map<std::string, protocol::Job>& jobs = it->second;
    for (auto j = jobs.begin(); j != jobs.end();) {
      if (j->second.campaign_id == campaign) {
        on_job(j->second);
        j = jobs.erase(j);
      } else {
        ++j;
      }
    }
  }

  // Dataset chunks count only from the campaign's coordinator or the
  // participant it bound the planner job's worker to (Job.worker_participant);
  // chunks of a campaign whose coordinator is not known yet wait (up to
  // kHeldChunkBytes) until it is. Whatever is accepted is still used only if
  // its bytes hash to the committed content hash (DatasetCache::verified).
  // `arrived_new`: the reader has samples to take (else only the held ones are
  // looked at again).
  void take_datasets(bool arrived_new) {
    // The chunks held back earlier, then the new ones, in arrival order.
    std::vector<HeldChunk> arrived;
    arrived.swap(held_chunks_);
    held_bytes_ = 0;
    if (arrived_new) take_new_chunks(arrived);
    for (HeldChunk& c : arrived) take_chunk(c);
  }

  void take_new_chunks(std::vector<HeldChunk>& arrived) {
    for (auto& s : r_dataset_.take(64)) {
      if (!s.info.valid) continue;
      if (!o_.campaign.empty() && s.data.campaign_id != o_.campaign) continue;
      const auto from = senders_.participant_of(r_dataset_, s.info.publication);
      if (!from) continue;  // its writer left unseen: nobody can vouch for it
      if (*from == participant_.guid()) continue;  // our own planner's: cached as made
      arrived.push_back({std::move(s.data), *from});
    }
  }

  void take_chunk(HeldChunk& c) {
    const protocol::Dataset& d = c.chunk;
    const auto verdict = owners_.judge(d.campaign_id, c.from);
    const auto m = makers_.find(d.dataset_id);
    if (verdict == protocol::CampaignOwners::Verdict::kOwner ||
        (m != makers_.end() && m->second.count(c.from))) {
      if (datasets_.add_chunk(d.dataset_id, d.content_hash, d.total_bytes, d.total_chunks,
                              d.chunk_index, d.chunk, "participant " + dds::to_hex(c.from)))
        spdlog::info(
            "worker {}: dataset {} received ({} bytes, content hash {}, from participant {})", id_,
            d.dataset_id, d.total_bytes, d.content_hash, dds::to_hex(c.from));
      return;
    }
    if (verdict == protocol::CampaignOwners::Verdict::kUnbound) {
      // Past the bound a chunk is dropped: a job that then lacks its dataset
      // fetches again after a minute (Running::await_dataset). Not at once: a
      // campaign that never gets a coordinator would make that a loop.
      if (held_bytes_ + d.chunk.size() <= kHeldChunkBytes) {
        held_bytes_ += d.chunk.size();
        held_chunks_.push_back(std::move(c));
      }
      return;
    }
    if (!rejected_chunks_.insert(d.dataset_id + " " + dds::to_hex(c.from)).second) return;
    const protocol::CampaignOwners::Owner* o = owners_.owner(d.campaign_id);
    std::string planners;
    if (m != makers_.end())
      for (const dds::Guid& g : m->second)
        planners += (planners.empty() ? "" : ", ") + dds::to_hex(g);
    spdlog::warn(
        "worker {}: rejected chunks of dataset {} (content hash {}, {} bytes) sent by participant "
        "{}: neither the coordinator of campaign {} (participant {}) nor the planner it assigned "
        "({})",
        id_, d.dataset_id, d.content_hash, d.total_bytes, dds::to_hex(c.from), d.campaign_id,
        o ? dds::to_hex(o->participant) : "?", planners.empty() ? "none yet" : planners);
  }

  // A new Dataset reader: every chunk the coordinator (and any planner
  // still publishing) serves arrives again (transient-local), for a dataset
  // whose copies were discarded or dropped. At most once per kRefetchEvery
  // (each one moves every served dataset once more).
  void refetch_datasets() {
    const auto now = Clock::now();
    if (last_refetch_ && now - *last_refetch_ < kRefetchEvery) {
      refetch_wanted_ = true;  // later
      return;
    }
    last_refetch_ = now;
    spdlog::info("worker {}: fetching datasets again", id_);
    r_dataset_ = dds::Reader<protocol::Dataset>(participant_, t_dataset_, protocol::qos::dataset());
    waitset_.attach_data(r_dataset_, kDatasets);
  }

  void take_jobs() {
    // The latest sample of each job from each sender: the reader keeps
    // several per job (qos::job_reader), but only a sender's last word counts.
    std::map<std::pair<dds::Guid, std::string>, protocol::Job> latest;
    for (auto& s : r_job_.take()) {
      if (!s.info.valid) continue;
      if (!o_.campaign.empty() && s.data.campaign_id != o_.campaign) continue;
      const auto from = senders_.participant_of(r_job_, s.info.publication);
      if (!from) continue;  // never matched: nobody can vouch for it
      latest[{*from, s.data.job_id}] = std::move(s.data);
    }
    for (const auto& [key, j] : latest) {
      const dds::Guid& from = key.first;
      switch (owners_.judge(j.campaign_id, from)) {
        case protocol::CampaignOwners::Verdict::kOwner:
          on_job(j);
          break;
        case protocol::CampaignOwners::Verdict::kForeign:  // logged by follow_owners if it stays so
        case protocol::CampaignOwners::Verdict::kUnbound:
          // Kept (the latest of each job) until its sender owns the campaign:
          // a coordinator publishes its jobs before its first announcement.
          held_[from][j.job_id] = j;
          held_since_.emplace(from, Clock::now());
          break;
      }
    }
  }

  // A Job sample of the campaign's owner.
  void on_job(const protocol::Job& j) {
    // The coordinator's word on a job this worker finished: committed (done),
    // or failed for good, which settles only a failure report; a valid
    // result is re-sent until the job is done.
    if (j.state == protocol::JobState::kDone) {
      release(outbox_.acknowledge_done(j.job_id));
      drop_checkpoint_of_done(j.job_id);
    }
    if (j.state == protocol::JobState::kFailed) release(outbox_.acknowledge_failed(j.job_id));
    // The participant of a planner job's worker may send its dataset's chunks.
    if (j.kind == protocol::JobKind::kPlan && !j.worker_participant.empty())
      if (const auto g = protocol::guid_from_hex(j.worker_participant))
        makers_[j.job_id].insert(*g);
    auto it = running_.find(j.job_id);
    if (it != running_.end() &&
        (j.worker_id != id_ || j.attempt != it->second->job.attempt ||
         j.state == protocol::JobState::kDone || j.state == protocol::JobState::kFailed ||
         j.state == protocol::JobState::kPending)) {
      // Re-assigned elsewhere or finished by another attempt: stop ours.
      if (!it->second->cancelled)
        spdlog::info("worker {}: job {} taken back, cancelling", id_, j.job_id);
      it->second->cancelled = true;
    }
    if (j.worker_id != id_ || j.state != protocol::JobState::kAssigned || !accepts(j.kind)) return;
    if (running_.count(j.job_id) || outbox_.contains(j.job_id, j.attempt)) return;
    if (static_cast<int>(running_.size()) >= slots_) return;  // the lease will hand it on
    start(j);
  }

  // A job done here or elsewhere needs no checkpoint (~13 MB) to resume; an
  // attempt still running here (being cancelled) drops it when reaped.
  void drop_checkpoint_of_done(const std::string& job_id) {
    if (running_.count(job_id)) {
      done_elsewhere_.insert(job_id);
      return;
    }
    const std::string dir = cache_dir_ + "/checkpoints/" + job_id;
    std::error_code ec;
    if (!fs::exists(dir, ec)) return;
    fs::remove_all(dir, ec);
    if (ec)
      spdlog::warn("worker {}: cannot remove the checkpoint of done job {} ({}): {}", id_, job_id,
                   dir, ec.message());
    else
      spdlog::info("worker {}: job {} is done; its checkpoint {} removed", id_, job_id, dir);
  }

  void start(const protocol::Job& j) {
    auto r = std::make_unique<Running>(*this, j);
    r->progress.job_id = j.job_id;
    r->progress.attempt = j.attempt;
    r->progress.worker_id = id_;
    r->progress.campaign_id = j.campaign_id;
    r->progress.loss = std::nan("");
    r->progress.accuracy = std::nan("");
    r->progress.message = "starting";
    Running* raw = r.get();
    w_progress_.write(raw->progress);
    spdlog::info("worker {}: starting {} attempt {}", id_, j.job_id, j.attempt);
    raw->thread = std::thread([this, raw] { execute(*raw); });
    running_[j.job_id] = std::move(r);
    announce();
  }

  void heartbeat() {
    for (auto& [id, r] : running_) {
      if (r->finished) continue;
      protocol::Progress p;
      {
        std::lock_guard<std::mutex> lock(r->mu);
        p = r->progress;
      }
      w_progress_.write(p);
    }
  }

  // The job's body, on its own thread. Never throws: errors become a failed result.
  void execute(Running& r) {
    protocol::Result res;
    res.job_id = r.job.job_id;
    res.attempt = r.job.attempt;
    res.worker_id = id_;
    res.campaign_id = r.job.campaign_id;
    const auto t0 = Clock::now();
    try {
      const JobOutput out = run_job(r.job, runner_, r);
      res.ok = true;
      res.payload_json = out.payload_json;
      res.dataset_id = out.dataset_id;
    } catch (const std::exception& e) {
      if (r.cancelled) {  // taken back: no result
        r.finished = true;
        return;
      }
      // A full or unwritable cache is this host's fault, not the job's: no
      // failure is reported (it would use an attempt); the worker stops and
      // the coordinator re-queues the job when its liveliness is lost.
      if (const auto disk = disk_problem(cache_dir_)) {
        set_fatal(*disk + " (job " + r.job.job_id + ": " + e.what() + ")");
        r.finished = true;
        wake_.trigger();
        return;
      }
      res.ok = false;
      res.error = e.what();
      spdlog::warn("worker {}: job {} failed: {}", id_, r.job.job_id, e.what());
    }
    res.run_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    {
      std::lock_guard<std::mutex> lock(done_mu_);
      finished_results_.push_back(res);
    }
    r.finished = true;
    wake_.trigger();
  }

  void publish_dataset(const std::string& campaign, const std::string& id,
                       const std::vector<uint8_t>& bytes, const std::string& hash) {
    const uint32_t n =
        static_cast<uint32_t>((bytes.size() + kDatasetChunkBytes - 1) / kDatasetChunkBytes);
    for (uint32_t i = 0; i < n; ++i) {
      protocol::Dataset c = protocol::dataset_chunk_header(campaign, id, hash, bytes.size(), n, i);
      const size_t begin = i * kDatasetChunkBytes,
                   end = std::min(bytes.size(), begin + kDatasetChunkBytes);
      c.chunk.assign(bytes.begin() + static_cast<long>(begin),
                     bytes.begin() + static_cast<long>(end));
      w_dataset_.write(c);
    }
    // A short wait lets the result usually follow the chunks at once; no
    // longer, because one unreachable worker host would stall every planner
    // (reliable data stays queued for it anyway, and the coordinator ignores a
    // planner result until it holds the whole dataset; the result is re-sent).
    w_dataset_.wait_for_acks(std::chrono::seconds(2));
  }

  // Moves finished jobs' results into the outbox (disk first, then DDS).
  void reap() {
    // Which attempts are over, before their results are taken: a thread
    // queues its result before it sets `finished`, so every attempt erased
    // below has its result in `done` (taken the other way round, one that
    // ended in between would be erased with its result still queued, and a
    // Job sample of it could start it again).
    std::vector<std::string> over;
    for (const auto& [id, r] : running_)
      if (r->finished) over.push_back(id);
    std::vector<protocol::Result> done;
    {
      std::lock_guard<std::mutex> lock(done_mu_);
      done.swap(finished_results_);
    }
    for (auto& res : done) {
      try {
        outbox_.add(res);
      } catch (const std::exception& e) {
        set_fatal(e.what());  // sent once more below, then this worker stops
      }
      // The result is safe on disk: the job's checkpoints (~10 MB) are no
      // longer needed to resume it.
      if (res.ok) {
        std::error_code ec;
        fs::remove_all(cache_dir_ + "/checkpoints/" + res.job_id, ec);
      }
      write_result(res);
      spdlog::info("worker {}: job {} attempt {} {} in {:.1f} s", id_, res.job_id, res.attempt,
                   res.ok ? "finished" : "failed", res.run_seconds);
    }
    for (const std::string& id : over) {
      auto it = running_.find(id);
      if (it->second->thread.joinable()) it->second->thread.join();
      if (done_elsewhere_.erase(id)) {
        std::error_code ec;
        fs::remove_all(cache_dir_ + "/checkpoints/" + id, ec);
      }
      // Its progress (the lease heartbeat) ended with the attempt.
      unregister_quietly(w_progress_, it->second->progress, "progress");
      running_.erase(it);
    }
    if (!over.empty()) announce();
  }

  // Giving an instance back is housekeeping: a DDS error here (a full
  // history, say) must not stop the worker and cancel its running jobs.
  template <class T>
  void unregister_quietly(const dds::Writer<T>& w, const T& sample, const char* what) {
    try {
      w.unregister(sample);
    } catch (const std::exception& e) {
      spdlog::warn("worker {}: could not unregister a {} instance: {}", id_, what, e.what());
    }
  }

  void load_outbox() {
    for (const std::string& problem : outbox_.load(o_.campaign))
      spdlog::warn("worker {}: unreadable outbox file {}", id_, problem);
    outbox_.for_each([&](const protocol::Result& r) {
      spdlog::info("worker {}: outbox holds an unacknowledged result of {} (attempt {})", id_,
                   r.job_id, r.attempt);
    });
  }

  void resend_outbox() {
    outbox_.for_each([&](const protocol::Result& r) {
      // A planner result needs its dataset on the wire too (the coordinator
      // may have restarted before it stored every chunk).
      if (!r.dataset_id.empty()) {
        if (auto path = datasets_.path(r.dataset_id, payload_hash(r.payload_json))) {
          if (!republished_.count(r.dataset_id)) {
            std::ifstream in(*path, std::ios::binary);
            std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                       std::istreambuf_iterator<char>());
            publish_dataset(r.campaign_id, r.dataset_id, bytes, content_hash(bytes));
            republished_.insert(r.dataset_id);
          }
        }
      }
      write_result(r);
    });
  }

  // The content hash a planner result's payload names ("" if none).
  static std::string payload_hash(const std::string& payload) {
    const auto j = nlohmann::json::parse(payload, nullptr, /*allow_exceptions=*/false);
    if (!j.is_object() || !j.contains("content_hash") || !j["content_hash"].is_string()) return "";
    return j["content_hash"].get<std::string>();
  }

  void write_result(const protocol::Result& r) {
    w_result_.write(r);
    results_written_.insert({r.job_id, r.attempt});
  }

  // Results the coordinator has settled are of no use on the wire any more:
  // unregistering their instances frees them in every reader, the
  // coordinator's included, which would otherwise keep one per job of the
  // campaign for as long as this worker lives (docs/performance.md,
  // "Coordinator memory over one run").
  void release(const std::vector<protocol::Result>& settled) {
    for (const protocol::Result& r : settled)
      if (results_written_.erase({r.job_id, r.attempt})) unregister_quietly(w_result_, r, "result");
  }

  WorkerOptions o_;
  const std::atomic<bool>& stop_;
  std::string id_;
  std::string cache_dir_;
  std::set<std::string> done_elsewhere_;  // done jobs with an attempt still running here
  DatasetCache datasets_;
  Outbox outbox_;  // results until the coordinator acknowledges them
  std::set<std::pair<std::string, uint32_t>> results_written_;  // (job, attempt) sent on DDS
  RunnerOptions runner_{cache_dir_, o_.dataset_wait_s};
  int slots_ = 1;
  bool campaign_over_ = false;
  bool withdrawn_ = false;  // stopping: our Worker instance is disposed
  dds::Participant participant_;
  dds::Topic<protocol::Job> t_job_;
  dds::Topic<protocol::Worker> t_worker_;
  dds::Topic<protocol::Progress> t_progress_;
  dds::Topic<protocol::Result> t_result_;
  dds::Topic<protocol::Dataset> t_dataset_;
  dds::Topic<protocol::Campaign> t_campaign_;
  dds::Writer<protocol::Worker> w_worker_;
  dds::Writer<protocol::Progress> w_progress_;
  dds::Writer<protocol::Result> w_result_;
  dds::Writer<protocol::Dataset> w_dataset_;
  dds::Reader<protocol::Job> r_job_;
  dds::Reader<protocol::Dataset> r_dataset_;
  dds::Reader<protocol::Campaign> r_campaign_;
  dds::WaitSet waitset_;
  dds::GuardCondition wake_;
  protocol::Senders senders_{false, protocol::Roster()};  // the participant of each sample's writer
  protocol::CampaignOwners owners_;                       // the coordinator followed per campaign
  // Job samples of participants that do not own their campaign (yet), the
  // latest per job id; dropped when the participant's Job writer is gone.
  std::map<dds::Guid, std::map<std::string, protocol::Job>> held_;
  std::map<dds::Guid, Clock::time_point> held_since_;  // first held sample of each
  std::set<dds::Guid> judged_;                         // held senders already checked for the log
  std::set<std::string> foreign_;                      // "campaign participant" already logged
  std::map<std::string, std::unique_ptr<Running>> running_;
  std::set<std::string> republished_;
  // Dataset chunks: who may send those of each planner job (the participants
  // its Job samples named), chunks waiting for their campaign's coordinator,
  // the (dataset, participant) pairs already logged as rejected.
  static constexpr size_t kHeldChunkBytes = 256u << 20;
  static constexpr auto kRefetchEvery = std::chrono::seconds(3);
  std::map<std::string, std::set<dds::Guid>> makers_;
  std::vector<HeldChunk> held_chunks_;
  size_t held_bytes_ = 0;
  std::set<std::string> rejected_chunks_;
  std::atomic<bool> refetch_wanted_{false};  // set by job threads too
  std::optional<Clock::time_point> last_refetch_;
  std::mutex done_mu_;
  std::vector<protocol::Result> finished_results_;
  std::string fatal_;  // why this worker must stop (a disk fault); guarded by done_mu_

  void set_fatal(const std::string& why) {
    std::lock_guard<std::mutex> lock(done_mu_);
    if (fatal_.empty()) fatal_ = why;
  }
  std::string fatal() {
    std::lock_guard<std::mutex> lock(done_mu_);
    return fatal_;
  }
};

void Running::report(const std::function<void(protocol::Progress&)>& edit) {
  protocol::Progress p;
  {
    std::lock_guard<std::mutex> lock(mu);
    edit(progress);
    p = progress;
  }
  node.w_progress_.write(p);
}

void Running::publish_dataset(const std::string& id, const std::vector<uint8_t>& bytes,
                              const std::string& hash) {
  node.datasets_.put(id, bytes, "this worker (job " + id + ")");
  node.publish_dataset(job.campaign_id, id, bytes, hash);
}

std::optional<std::vector<uint8_t>> Running::await_dataset(const std::string& id,
                                                           const std::string& hash,
                                                           double timeout_s) {
  auto discard = [&](const DatasetCache::Discarded& d) {
    // A file named for the committed hash was stored verified: its bytes
    // changed on disk since, so its record of senders says little.
    const std::string from = d.from.empty() ? "an unknown sender" : d.from;
    spdlog::warn(
        "worker {}: discarded a copy of dataset {} ({}, named for content hash {}, {}): its "
        "bytes do not hash to {}, the hash the coordinator committed; fetching it again",
        node.id(), id, d.path, d.hash,
        d.hash == hash ? "changed on disk since it was stored from " + from : "sent by " + from,
        hash);
    node.refetch_wanted_ = true;
  };
  // Still no verified copy after a minute (an assigned job's inputs are all
  // committed and served): chunks may have been dropped, e.g. before the
  // campaign's coordinator was known. Not sooner: every fetch again moves
  // every served dataset once more.
  auto missing = [&] { node.refetch_wanted_ = true; };
  return node.datasets_.wait(
      id, hash, timeout_s, [this] { return cancelled.load(); }, discard, 60.0, missing);
}

void Running::warn(const std::string& message) {
  spdlog::warn("worker {}: {}", node.id(), message);
}

}  // namespace

int run_worker(const WorkerOptions& options, const std::atomic<bool>& stop) {
  if (options.slots < 0 || options.slots > 256)
    throw InputError("--slots must be in [0, 256] (got " + std::to_string(options.slots) + ")");
  if (!options.plan && !options.train)
    throw InputError("--roles: give at least one of plan, train");
  WorkerNode node(options, stop);
  return node.run();
}

}  // namespace tom::workers
