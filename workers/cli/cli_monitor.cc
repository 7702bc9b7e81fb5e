// tomsweep monitor: a live view of campaigns from DDS alone (no ledger access),
// so it works from any host on the domain: campaigns and their job counts,
// workers and their slots, running jobs with progress bars, failures.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include "sim/base/error.h"
#include "workers/cli/cli.h"
#include "workers/cli/dashboard/dashboard.h"
#include "workers/cli/signals.h"
#include "workers/dds/dds.h"
#include "workers/dds/dds_config.h"
#include "workers/nodes/loop.h"
#include "workers/protocol/protocol.h"
#include "workers/protocol/senders.h"

namespace tom::workers {

namespace {

// The longest the loop waits for a sample before it looks at the clock and
// the stop flag again (a signal ends the command within kStopGrace).
constexpr auto kPassTimeout = std::chrono::milliseconds(100);
static_assert(kPassTimeout < kStopGrace, "a stop is seen within the grace");
// The terminal view is redrawn this often.
constexpr auto kRedrawEvery = std::chrono::seconds(1);

struct MonitorOptions {
  long domain = 0;
  std::string config = "auto";
  std::string campaign;  // filter by id; empty = all
  bool once = false;
  double seconds = 3.0;   // --once: how long to listen before printing
  dds::HostOptions host;  // --peers, --interface, --secure (docs/deploy.md)
  std::string http;       // --http: serve the web dashboard instead of printing
  std::string report;     // --report: folder served at /report/
  bool json = false;      // --once --json: print the dashboard's /api/state document
};

std::string bar(double share, int width) {
  share = std::max(0.0, std::min(1.0, share));
  const int filled = static_cast<int>(std::lround(share * width));
  return "[" + std::string(static_cast<size_t>(filled), '#') +
         std::string(static_cast<size_t>(width - filled), ' ') + "]";
}

// The latest sample of every instance seen, by key.
struct View {
  std::map<std::string, protocol::Campaign> campaigns;
  std::map<std::string, protocol::Worker> workers;
  // "alive", "stopped" (the worker disposed its instance on a clean exit) or
  // "LOST" (its writer went away without: crash, kill, network).
  std::map<std::string, std::string> worker_state;
  std::map<std::string, protocol::Job> jobs;
  std::map<std::string, protocol::Progress> progress;
  std::vector<protocol::Result> failures;
  // Samples not from whom the coordinator trusts: the last 10 kinds, and how
  // many samples in all.
  std::vector<std::string> unverified;
  uint64_t unverified_total = 0;
};

// `board` (may be null) gives each adaptive campaign's plan lines.
std::string render(const View& v, const MonitorOptions& o, const DashboardState* board) {
  std::ostringstream s;
  char line[512];
  s << "tomsweep monitor, DDS domain " << o.domain << "\n\n";
  if (v.campaigns.empty()) s << "no campaign seen yet\n";
  for (const auto& [id, c] : v.campaigns) {
    const double share = c.jobs_total ? static_cast<double>(c.jobs_done) / c.jobs_total : 0.0;
    std::snprintf(
        line, sizeof line,
        "campaign %s (%s) %s %s %u/%u done, %u running, %u assigned, %u pending, %u failed, "
        "%u duplicate, %u rejected; coordinator %s\n",
        c.name.c_str(), id.c_str(), protocol::to_string(c.state), bar(share, 20).c_str(),
        c.jobs_done, c.jobs_total, c.jobs_running, c.jobs_assigned, c.jobs_pending, c.jobs_failed,
        c.results_duplicate, c.results_rejected, c.coordinator.c_str());
    s << line;
    if (board)
      for (const std::string& l : board->adaptive_lines(id)) s << "  adaptive: " << l << "\n";
  }
  s << "\nworkers\n";
  for (const auto& [id, w] : v.workers) {
    std::string roles;
    for (auto r : w.roles) roles += std::string(roles.empty() ? "" : ",") + protocol::to_string(r);
    std::snprintf(line, sizeof line,
                  "  %-28s %-7s host %-16s slots %u/%u free  roles %-10s jobs %zu\n", id.c_str(),
                  v.worker_state.at(id).c_str(), w.host.c_str(), w.free_slots, w.total_slots,
                  roles.c_str(), w.running_job_ids.size());
    s << line;
  }
  s << "\nrunning jobs\n";
  for (const auto& [id, j] : v.jobs) {
    if (j.state != protocol::JobState::kRunning && j.state != protocol::JobState::kAssigned)
      continue;
    auto it = v.progress.find(id);
    double share = 0.0;
    std::string detail = protocol::to_string(j.state);
    if (it != v.progress.end() && it->second.attempt == j.attempt) {
      const protocol::Progress& p = it->second;
      if (p.total_epochs)
        share = static_cast<double>(p.epoch) / p.total_epochs;
      else if (p.total_steps)
        share = static_cast<double>(p.step) / static_cast<double>(p.total_steps);
      char acc[32] = "-", eta[32] = "?", d[256];
      if (!std::isnan(p.accuracy)) std::snprintf(acc, sizeof acc, "%.1f%%", 100.0 * p.accuracy);
      if (p.eta_seconds >= 0) std::snprintf(eta, sizeof eta, "%.0fs", p.eta_seconds);
      if (p.total_epochs)
        std::snprintf(d, sizeof d, "%s epoch %u/%u val acc %s eta %s", p.message.c_str(), p.epoch,
                      p.total_epochs, acc, eta);
      else if (p.total_steps)
        std::snprintf(d, sizeof d, "%s %llu/%llu eta %s", p.message.c_str(),
                      static_cast<unsigned long long>(p.step),
                      static_cast<unsigned long long>(p.total_steps), eta);
      else  // e.g. "waiting for dataset ...": nothing to count yet
        std::snprintf(d, sizeof d, "%s", p.message.c_str());
      detail = d;
    }
    std::snprintf(line, sizeof line, "  %s %-5s #%u on %-24s %s %s\n", id.c_str(),
                  protocol::to_string(j.kind), j.attempt, j.worker_id.c_str(),
                  bar(share, 20).c_str(), detail.c_str());
    s << line;
  }
  if (!v.failures.empty()) {
    s << "\nfailures\n";
    for (const auto& r : v.failures)
      s << "  " << r.job_id << " #" << r.attempt << " on " << r.worker_id << ": " << r.error
        << "\n";
  }
  if (v.unverified_total) {
    s << "\nunverified (" << v.unverified_total
      << " samples not from the participant the coordinator trusts; not counted)\n";
    for (const auto& u : v.unverified) s << "  " << u << "\n";
  }
  return s.str();
}

// The monitor's readers of the five campaign topics, woken by one wait set.
struct Feed {
  Feed(uint32_t domain, const std::string& config)
      : p(domain, config),
        tc(p),
        tw(p),
        tj(p),
        tp(p),
        tr(p),
        // Deeper than the writers' keep-last 1: another writer's sample of the
        // same key (a forger's) must not replace the coordinator's or the
        // worker's before it is taken.
        rc(p, tc, protocol::qos::campaign().keep_last(16)),
        rw(p, tw, protocol::qos::worker_reader().keep_last(16)),
        rj(p, tj, protocol::qos::job_reader()),
        rp(p, tp, protocol::qos::progress().keep_last(16)),
        rr(p, tr, protocol::qos::result()),
        ws(p) {
    ws.attach_data(rc, 1);
    ws.attach_data(rw, 2);
    ws.attach_data(rj, 3);
    ws.attach_data(rp, 4);
    ws.attach_data(rr, 5);
  }
  dds::Participant p;
  dds::Topic<protocol::Campaign> tc;
  dds::Topic<protocol::Worker> tw;
  dds::Topic<protocol::Job> tj;
  dds::Topic<protocol::Progress> tp;
  dds::Topic<protocol::Result> tr;
  dds::Reader<protocol::Campaign> rc;
  dds::Reader<protocol::Worker> rw;
  dds::Reader<protocol::Job> rj;
  dds::Reader<protocol::Progress> rp;
  dds::Reader<protocol::Result> rr;
  dds::WaitSet ws;
};

// What the monitor believes: the coordinator's view (docs/security.md,
// "Watchers trust what the coordinator trusts"). Campaign and Job samples
// count only from the participant that owns the campaign (CampaignOwners, the
// workers' rule); a Progress or Result naming a worker counts only from the
// participant the coordinator bound that worker to for that job and attempt
// (Job.worker_participant, the binding of the coordinator's own sender
// check), and a Worker row only from the participant the coordinator's Jobs
// bind its id to (before any Job names it: the first participant that
// announced it, the coordinator's rule). Anything else is unverified: listed
// apart with its sender, never a failure, result, progress or worker row.
class Trust {
 public:
  explicit Trust(bool secure) : senders_(secure, protocol::Roster{}) {}

  // What Trust says of one sample: it counts, it waits for the Job that
  // would vouch for it, or it is listed apart with `why`.
  struct Verdict {
    enum Kind : uint8_t { kTrusted, kHeld, kRefused } kind = kTrusted;
    std::string why;
    static Verdict trusted() { return {}; }
    static Verdict held() { return {kHeld, {}}; }
    static Verdict refused(std::string why) { return {kRefused, std::move(why)}; }
  };

  // A sample refused, for the "unverified" lists.
  struct Refusal {
    std::string topic, job_id, worker_id, detail, reason;
    uint32_t attempt = 0;
  };

  // Learns the writers of every reader and forgets campaign owners with no
  // Campaign writer left (the next announcer takes over, as workers do).
  void learn(const std::vector<const dds::ReaderBase*>& readers, const dds::ReaderBase& campaigns,
             const dds::ReaderBase& workers) {
    for (const dds::ReaderBase* r : readers) senders_.learn(*r);
    std::set<dds::Guid> announcing;
    for (const dds::InstanceHandle h : campaigns.matched_writers())
      if (const auto g = senders_.participant_of(campaigns, h)) announcing.insert(*g);
    owners_.keep_present(announcing);
    senders_.note_announcers(workers);
    announcers_.clear();
    for (const dds::InstanceHandle h : workers.matched_writers())
      if (const auto g = senders_.participant_of(workers, h)) announcers_.insert(*g);
  }

  std::optional<dds::Guid> sender(const dds::ReaderBase& r, dds::InstanceHandle h) {
    return senders_.participant_of(r, h);
  }

  // Trusted if the campaign's owner wrote c (then its Jobs held so far count).
  Verdict campaign(const protocol::Campaign& c, const std::optional<dds::Guid>& p,
                   std::vector<protocol::Job>* released) {
    if (!p) return Verdict::refused("writer unknown (left before its sample was read)");
    // As workers do: a coordinator in its start-up handshake owns nothing yet.
    if (protocol::is_startup_claim(c))
      return Verdict::refused("a coordinator's start-up claim (it may yet give way)");
    if (owners_.announce(c.campaign_id, c.coordinator, c.started_unix_ms, *p)) {
      auto it = held_.find(*p);
      if (it != held_.end()) {
        for (auto j = it->second.begin(); j != it->second.end();) {
          if (j->second.campaign_id != c.campaign_id) {
            ++j;
            continue;
          }
          bind(j->second);
          released->push_back(j->second);
          j = it->second.erase(j);
        }
      }
    }
    if (owners_.judge(c.campaign_id, *p) == protocol::CampaignOwners::Verdict::kOwner)
      return Verdict::trusted();
    return Verdict::refused("not the campaign's coordinator (" + owner_name(c.campaign_id) + ")");
  }

  // Trusted if the campaign's owner wrote j; held if nobody owns its campaign
  // yet (a coordinator publishes its jobs before its first announcement).
  Verdict job(const protocol::Job& j, const std::optional<dds::Guid>& p) {
    if (!p) return Verdict::refused("writer unknown (left before its sample was read)");
    switch (owners_.judge(j.campaign_id, *p)) {
      case protocol::CampaignOwners::Verdict::kOwner:
        bind(j);
        return Verdict::trusted();
      case protocol::CampaignOwners::Verdict::kUnbound:
        held_[*p][j.job_id] = j;
        return Verdict::held();
      case protocol::CampaignOwners::Verdict::kForeign:
        break;
    }
    return Verdict::refused("not the campaign's coordinator (" + owner_name(j.campaign_id) + ")");
  }

  // Trusted if p speaks for worker w.worker_id.
  Verdict worker(const protocol::Worker& w, const std::optional<dds::Guid>& p) {
    if (!p) return Verdict::refused("writer unknown (left before its sample was read)");
    // The coordinator's binding while its participant still announces itself;
    // after that, the coordinator's rule for a restarted worker (Senders).
    if (const auto it = bound_worker_.find(w.worker_id); it != bound_worker_.end()) {
      if (it->second == *p) return Verdict::trusted();
      if (announcers_.count(it->second)) return not_bound(*p, w.worker_id, it->second);
    }
    const auto why = senders_.announce(w.worker_id, w.host, *p);
    return why ? Verdict::refused("sent by " + dds::to_hex(*p) + ": " + *why) : Verdict::trusted();
  }

  // The participant the coordinator's Jobs bound worker_id to; nullopt if none.
  std::optional<dds::Guid> bound_worker(const std::string& worker_id) const {
    const auto it = bound_worker_.find(worker_id);
    if (it == bound_worker_.end()) return std::nullopt;
    return it->second;
  }

  // Trusted if the participant the coordinator bound the sample's worker to
  // for job_id and attempt sent it; held if the job is not known yet.
  Verdict job_sample(const std::string& job_id, uint32_t attempt, const std::string& worker,
                     const std::optional<dds::Guid>& p) const {
    if (!p) return Verdict::refused("writer unknown (left before its sample was read)");
    const auto jt = bound_.find(job_id);
    if (jt == bound_.end()) return Verdict::held();
    const auto at = jt->second.find(attempt);
    if (at == jt->second.end())
      return Verdict::refused("sent by " + dds::to_hex(*p) + ": the coordinator assigned attempt " +
                              std::to_string(attempt) + " of this job to no worker");
    if (at->second.first != worker)
      return Verdict::refused("sent by " + dds::to_hex(*p) +
                              ": the coordinator assigned this attempt to worker '" +
                              at->second.first + "', not '" + worker + "'");
    return at->second.second == *p ? Verdict::trusted() : not_bound(*p, worker, at->second.second);
  }

 private:
  // Notes which participant the coordinator bound each attempt's worker to.
  void bind(const protocol::Job& j) {
    bound_[j.job_id];  // known, even while no worker is assigned
    if (j.worker_id.empty() || j.worker_participant.empty()) return;
    const auto g = protocol::guid_from_hex(j.worker_participant);
    if (!g) return;
    bound_[j.job_id][j.attempt] = {j.worker_id, *g};
    bound_worker_[j.worker_id] = *g;
  }
  static Verdict not_bound(const dds::Guid& p, const std::string& worker, const dds::Guid& bound) {
    return Verdict::refused("sent by participant " + dds::to_hex(p) + ", not by worker '" + worker +
                            "' (the coordinator bound it to participant " + dds::to_hex(bound) +
                            ")");
  }
  std::string owner_name(const std::string& campaign) const {
    const protocol::CampaignOwners::Owner* o = owners_.owner(campaign);
    return o ? "coordinator " + o->coordinator + ", participant " + dds::to_hex(o->participant)
             : "none heard yet";
  }

  protocol::Senders senders_;
  protocol::CampaignOwners owners_;
  std::map<dds::Guid, std::map<std::string, protocol::Job>> held_;
  // job id -> attempt -> (worker id, participant), from the owner's Jobs;
  // every job the owner published has an entry.
  std::map<std::string, std::map<uint32_t, std::pair<std::string, dds::Guid>>> bound_;
  std::map<std::string, dds::Guid> bound_worker_;
  std::set<dds::Guid> announcers_;  // participants with a Worker writer now
};

// Takes every new sample of a Feed into the View and, if there is one, the
// dashboard's state, keeping only what Trust vouches for.
class Watcher {
 public:
  Watcher(const MonitorOptions& o, View& v, DashboardState* board)
      : o_(o), v_(v), board_(board), trust_(!o.host.secure.empty()) {}

  void take(Feed& f) {
    trust_.learn({&f.rc, &f.rw, &f.rj, &f.rp, &f.rr}, f.rc, f.rw);
    take_campaigns(f);
    // Jobs before Workers: the coordinator's binding of a worker id, once
    // known, decides whose Worker sample is the worker's row.
    for (auto& s : f.rj.take())
      if (s.info.valid && wanted(s.data.campaign_id)) {
        const Trust::Verdict v = trust_.job(s.data, trust_.sender(f.rj, s.info.publication));
        if (v.kind == Trust::Verdict::kTrusted)
          on_job(s.data);
        else if (v.kind == Trust::Verdict::kRefused)
          refuse("Job", s.data.job_id, s.data.attempt, s.data.worker_id, "", v.why);
      }
    take_workers(f);
    recheck_workers();
    for (auto& s : f.rp.take())
      if (s.info.valid && wanted(s.data.campaign_id)) on_progress(s.data, f, s.info);
    take_results(f);
  }

 private:
  bool wanted(const std::string& campaign) const {
    return o_.campaign.empty() || campaign == o_.campaign;
  }

  void take_campaigns(Feed& f) {
    for (auto& s : f.rc.take()) {
      if (!s.info.valid || !wanted(s.data.campaign_id)) continue;
      std::vector<protocol::Job> released;
      const Trust::Verdict v =
          trust_.campaign(s.data, trust_.sender(f.rc, s.info.publication), &released);
      if (v.kind != Trust::Verdict::kTrusted) {
        refuse("Campaign", "", 0, "", s.data.campaign_id + " by " + s.data.coordinator, v.why);
        continue;
      }
      v_.campaigns[s.data.campaign_id] = s.data;
      if (board_) board_->on_campaign(s.data);
      for (const protocol::Job& j : released) on_job(j);
    }
  }

  void take_workers(Feed& f) {
    for (auto& s : f.rw.take()) {
      if (s.info.valid) {
        if (!s.data.campaign_id.empty() && !wanted(s.data.campaign_id)) continue;
        const auto from = trust_.sender(f.rw, s.info.publication);
        if (from) heard_[s.data.worker_id][*from] = s.data;
        const Trust::Verdict v = trust_.worker(s.data, from);
        if (v.kind != Trust::Verdict::kTrusted) {
          refuse("Worker", "", 0, s.data.worker_id, "host " + s.data.host, v.why);
          continue;
        }
        show_worker(s.data, *from);
      } else if (v_.workers.count(s.data.worker_id)) {
        const bool stopped = s.info.instance_state == dds::InstanceState::kDisposed;
        v_.worker_state[s.data.worker_id] = stopped ? "stopped" : "LOST";
        if (board_) board_->on_worker_state(s.data.worker_id, stopped ? "stopped" : "lost");
      }
    }
  }

  void show_worker(const protocol::Worker& w, const dds::Guid& from) {
    row_from_[w.worker_id] = from;
    v_.workers[w.worker_id] = w;
    v_.worker_state[w.worker_id] = "alive";
    if (board_) board_->on_worker(w, "alive");
  }

  // A row shown before the coordinator's Jobs bound its worker id to another
  // participant (a forger announced it first): the bound participant's
  // sample replaces it, or the row goes.
  void recheck_workers() {
    for (auto it = row_from_.begin(); it != row_from_.end();) {
      const std::string id = it->first;
      const dds::Guid from = it->second;
      ++it;
      const Trust::Verdict v = trust_.worker(v_.workers[id], from);
      if (v.kind == Trust::Verdict::kTrusted) continue;
      refuse("Worker", "", 0, id, "host " + v_.workers[id].host, v.why);
      const auto bound = trust_.bound_worker(id);
      const auto& heard = heard_[id];
      if (bound && heard.count(*bound)) {
        show_worker(heard.at(*bound), *bound);
        continue;
      }
      row_from_.erase(id);
      v_.workers.erase(id);
      v_.worker_state.erase(id);
      if (board_) board_->drop_worker(id);
    }
  }

  void on_job(const protocol::Job& j) {
    v_.jobs[j.job_id] = j;
    if (board_) board_->on_job(j);
  }

  void on_progress(const protocol::Progress& p, Feed& f, const dds::SampleInfo& info) {
    const Trust::Verdict v =
        trust_.job_sample(p.job_id, p.attempt, p.worker_id, trust_.sender(f.rp, info.publication));
    if (v.kind != Trust::Verdict::kTrusted) {
      refuse("Progress", p.job_id, p.attempt, p.worker_id, p.message,
             v.kind == Trust::Verdict::kHeld ? "job not announced by the campaign's coordinator"
                                             : v.why);
      return;
    }
    v_.progress[p.job_id] = p;
    if (board_) board_->on_progress(p);
  }

  // A Result counts once the coordinator's Job names the worker and the
  // participant of its attempt; until then (at most 1000) it is held.
  void take_results(Feed& f) {
    for (auto& s : f.rr.take())
      if (s.info.valid && wanted(s.data.campaign_id))
        held_.push_back({s.data, trust_.sender(f.rr, s.info.publication)});
    std::vector<std::pair<protocol::Result, std::optional<dds::Guid>>> still;
    for (auto& [r, from] : held_) {
      const Trust::Verdict v = trust_.job_sample(r.job_id, r.attempt, r.worker_id, from);
      if (v.kind == Trust::Verdict::kHeld) {
        still.emplace_back(std::move(r), from);
        continue;
      }
      if (v.kind == Trust::Verdict::kRefused) {
        refuse("Result", r.job_id, r.attempt, r.worker_id, r.ok ? "ok" : "failed: " + r.error,
               v.why);
        continue;
      }
      if (board_) board_->on_result(r);
      if (!r.ok) {
        v_.failures.push_back(r);
        if (v_.failures.size() > 10) v_.failures.erase(v_.failures.begin());
      }
    }
    while (still.size() > 1000) {
      refuse("Result", still.front().first.job_id, still.front().first.attempt,
             still.front().first.worker_id, "", "job not announced by the campaign's coordinator");
      still.erase(still.begin());
    }
    held_ = std::move(still);
  }

  // Lists a refused sample once per topic, job, attempt, worker and reason.
  void refuse(const std::string& topic, const std::string& job, uint32_t attempt,
              const std::string& worker, const std::string& detail, const std::string& why) {
    ++v_.unverified_total;
    const bool first = seen_
                           .insert(topic + "\n" + job + "\n" + std::to_string(attempt) + "\n" +
                                   worker + "\n" + why)
                           .second;
    if (board_) board_->on_unverified({topic, job, attempt, worker, detail, why}, first);
    if (!first) return;
    std::string line = topic;
    if (!job.empty()) line += " " + job + " #" + std::to_string(attempt);
    if (!worker.empty()) line += " worker '" + worker + "'";
    if (!detail.empty()) line += " (" + detail + ")";
    v_.unverified.push_back(line + ": " + why);
    if (v_.unverified.size() > 10) v_.unverified.erase(v_.unverified.begin());
  }

  const MonitorOptions& o_;
  View& v_;
  DashboardState* board_;
  Trust trust_;
  std::vector<std::pair<protocol::Result, std::optional<dds::Guid>>> held_;
  std::set<std::string> seen_;
  // Every Worker sample heard, by worker id and sender; whose sample each row shows.
  std::map<std::string, std::map<dds::Guid, protocol::Worker>> heard_;
  std::map<std::string, dds::Guid> row_from_;
};

// The dashboard of --http: its state and its server, already listening.
struct Dashboard {
  std::unique_ptr<DashboardState> board;
  std::unique_ptr<DashboardServer> server;
};

Dashboard start_dashboard(const HttpAddress& http, const MonitorOptions& o) {
  Dashboard d;
  d.board = std::make_unique<DashboardState>(o.domain);
  d.server = std::make_unique<DashboardServer>(http, *d.board, o.report);
  if (http.host != "127.0.0.1")
    std::fprintf(stderr,
                 "tomsweep monitor: the dashboard on %s is readable by every host that "
                 "can reach it\n",
                 http.host.c_str());
  std::printf("tomsweep monitor: dashboard at http://%s:%d/ (read-only, DDS domain %ld)\n",
              http.host.c_str(), d.server->port(), o.domain);
  std::fflush(stdout);
  return d;
}

void draw(const View& v, const MonitorOptions& o, const DashboardState* board, bool tty) {
  if (tty) std::fputs("\x1b[H\x1b[2J", stdout);
  std::fputs(render(v, o, board).c_str(), stdout);
  if (!tty) std::fputs("\n", stdout);
  std::fflush(stdout);
}

void run_monitor(const MonitorOptions& o) {
  check_domain(o.domain);
  if (o.seconds <= 0) throw InputError("--seconds must be > 0");
  std::optional<HttpAddress> http;
  if (!o.http.empty()) {
    if (o.once) throw InputError("--http and --once cannot be combined");
    http = parse_http_address(o.http);
  }
  if (o.json && !o.once) throw InputError("--json needs --once");
  install_stop_signals(0);
  const auto start = std::chrono::steady_clock::now();
  // --once ends at --seconds whatever DDS is doing (discovery, a security
  // handshake, a participant that will not delete): the view is printed at the
  // deadline, and the watchdog ends the process if even that is stuck.
  if (o.once)
    exit_at(start +
                std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                    std::chrono::duration<double>(o.seconds)) +
                kStopGrace,
            1, "monitor --once: DDS did not let go within --seconds plus 0.8 s");
  Feed feed(static_cast<uint32_t>(o.domain),
            dds::host_config(dds_config(o.config), o.config != "auto", o.host));
  Dashboard dash = http ? start_dashboard(*http, o) : Dashboard{};
  // The text view prints the adaptive plan's lines from the same state.
  if (!dash.board) dash.board = std::make_unique<DashboardState>(o.domain, /*tables=*/o.json);
  View v;
  Watcher watcher(o, v, dash.board.get());
  const bool tty = isatty(STDOUT_FILENO) != 0;
  Ticker redraw(kRedrawEvery);
  const auto& stop = stop_requested();
  while (!stop) {
    feed.ws.wait(kPassTimeout);
    watcher.take(feed);
    if (dash.server) continue;  // the page draws; nothing to print
    const auto now = std::chrono::steady_clock::now();
    if (o.once) {
      if (now - start >= std::chrono::duration<double>(o.seconds)) break;
      continue;
    }
    if (redraw.due(now)) draw(v, o, dash.board.get(), tty);
  }
  if (o.once && o.json)
    std::puts(dash.board->json(0, std::chrono::milliseconds(0)).c_str());
  else if (o.once)
    std::fputs(render(v, o, dash.board.get()).c_str(), stdout);
  std::fflush(stdout);
  // Deleting the participant can block in Cyclone (a receive thread waiting
  // for a datagram a firewall drops): the view is out, so bound it.
  exit_at(std::chrono::steady_clock::now() + kStopGrace, 0,
          "monitor: DDS did not shut down within 0.8 s");
}

}  // namespace

void add_monitor_commands(CLI::App& app) {
  auto o = std::make_shared<MonitorOptions>();
  CLI::App* m = app.add_subcommand(
      "monitor", "Live view of campaigns on a DDS domain: workers, jobs, progress");
  m->add_option("--domain", o->domain, "DDS domain id")->capture_default_str();
  m->add_option("--dds-config", o->config,
                "auto (CYCLONEDDS_URI if set, else loopback), local, '' (CYCLONEDDS_URI), or a "
                "Cyclone XML file")
      ->capture_default_str();
  m->add_option("--campaign", o->campaign, "Show only this campaign id");
  m->add_flag("--once", o->once, "Listen for --seconds, print one view and exit");
  m->add_option("--seconds", o->seconds, "With --once: how long to listen")->capture_default_str();
  m->add_flag("--json", o->json,
              "With --once: print the view as the dashboard's /api/state JSON document");
  m->add_option("--peers", o->host.peers, "Hosts of the campaign for unicast discovery: h1,h2,...");
  m->add_option("--interface", o->host.interface, "Network interface or address (with --peers)");
  m->add_option("--secure", o->host.secure,
                "DDS Security folder made by deploy/security/make-pki.sh");
  m->add_option("--http", o->http,
                "Serve the live web dashboard on [HOST:]PORT instead of printing (HOST "
                "127.0.0.1 unless given; PORT 0: any free port)");
  m->add_option("--report", o->report,
                "With --http: a report folder to link and serve at /report/");
  m->callback([o] { run_monitor(*o); });
}

}  // namespace tom::workers
