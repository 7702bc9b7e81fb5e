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
#include <sstream>
#include <thread>

#include "sim/base/error.h"
#include "workers/cli/cli.h"
#include "workers/cli/dashboard/dashboard.h"
#include "workers/dds/dds.h"
#include "workers/dds/dds_config.h"
#include "workers/protocol/protocol.h"
#include "workers/cli/signals.h"

namespace tom::workers {

namespace {

struct MonitorOptions {
  long domain = 0;
  std::string config = "auto";
  std::string campaign;  // filter by id; empty = all
  bool once = false;
  double seconds = 3.0;   // --once: how long to listen before printing
  dds::HostOptions host;  // --peers, --interface, --secure (docs/deploy.md)
  std::string http;       // --http: serve the web dashboard instead of printing
  std::string report;     // --report: folder served at /report/
};

std::string bar(double share, int width) {
  share = std::max(0.0, std::min(1.0, share));
  const int filled = static_cast<int>(std::lround(share * width));
  return "[" + std::string(static_cast<size_t>(filled), '#') +
         std::string(static_cast<size_t>(width - filled), ' ') + "]";
}

// The latest sample of every instance seen, by key.
struct View {
  std::map<std::string, dds::Campaign> campaigns;
  std::map<std::string, dds::Worker> workers;
  // "alive", "stopped" (the worker disposed its instance on a clean exit) or
  // "LOST" (its writer went away without: crash, kill, network).
  std::map<std::string, std::string> worker_state;
  std::map<std::string, dds::Job> jobs;
  std::map<std::string, dds::Progress> progress;
  std::vector<dds::Result> failures;
};

std::string render(const View& v, const MonitorOptions& o) {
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
        c.name.c_str(), id.c_str(), dds::to_string(c.state), bar(share, 20).c_str(), c.jobs_done,
        c.jobs_total, c.jobs_running, c.jobs_assigned, c.jobs_pending, c.jobs_failed,
        c.results_duplicate, c.results_rejected, c.coordinator.c_str());
    s << line;
  }
  s << "\nworkers\n";
  for (const auto& [id, w] : v.workers) {
    std::string roles;
    for (auto r : w.roles) roles += std::string(roles.empty() ? "" : ",") + dds::to_string(r);
    std::snprintf(line, sizeof line,
                  "  %-28s %-7s host %-16s slots %u/%u free  roles %-10s jobs %zu\n", id.c_str(),
                  v.worker_state.at(id).c_str(), w.host.c_str(), w.free_slots, w.total_slots,
                  roles.c_str(), w.running_job_ids.size());
    s << line;
  }
  s << "\nrunning jobs\n";
  for (const auto& [id, j] : v.jobs) {
    if (j.state != dds::JobState::kRunning && j.state != dds::JobState::kAssigned) continue;
    auto it = v.progress.find(id);
    double share = 0.0;
    std::string detail = dds::to_string(j.state);
    if (it != v.progress.end() && it->second.attempt == j.attempt) {
      const dds::Progress& p = it->second;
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
                  dds::to_string(j.kind), j.attempt, j.worker_id.c_str(), bar(share, 20).c_str(),
                  detail.c_str());
    s << line;
  }
  if (!v.failures.empty()) {
    s << "\nfailures\n";
    for (const auto& r : v.failures)
      s << "  " << r.job_id << " #" << r.attempt << " on " << r.worker_id << ": " << r.error
        << "\n";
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
        rc(p, tc, dds::qos::campaign()),
        rw(p, tw, dds::qos::worker_reader()),
        rj(p, tj, dds::qos::job()),
        rp(p, tp, dds::qos::progress()),
        rr(p, tr, dds::qos::result()),
        ws(p) {
    ws.attach_data(rc, 1);
    ws.attach_data(rw, 2);
    ws.attach_data(rj, 3);
    ws.attach_data(rp, 4);
    ws.attach_data(rr, 5);
  }
  dds::Participant p;
  dds::Topic<dds::Campaign> tc;
  dds::Topic<dds::Worker> tw;
  dds::Topic<dds::Job> tj;
  dds::Topic<dds::Progress> tp;
  dds::Topic<dds::Result> tr;
  dds::Reader<dds::Campaign> rc;
  dds::Reader<dds::Worker> rw;
  dds::Reader<dds::Job> rj;
  dds::Reader<dds::Progress> rp;
  dds::Reader<dds::Result> rr;
  dds::WaitSet ws;
};

// Takes every new sample of `f` of the campaigns `o` watches into `v` and,
// if there is one, the dashboard's state.
void take_samples(Feed& f, const MonitorOptions& o, View& v, DashboardState* board) {
  auto wanted = [&](const std::string& campaign) {
    return o.campaign.empty() || campaign == o.campaign;
  };
  for (auto& s : f.rc.take())
    if (s.info.valid && wanted(s.data.campaign_id)) {
      v.campaigns[s.data.campaign_id] = s.data;
      if (board) board->on_campaign(s.data);
    }
  for (auto& s : f.rw.take()) {
    if (s.info.valid) {
      if (!s.data.campaign_id.empty() && !wanted(s.data.campaign_id)) continue;
      v.workers[s.data.worker_id] = s.data;
      v.worker_state[s.data.worker_id] = "alive";
      if (board) board->on_worker(s.data, "alive");
    } else if (v.workers.count(s.data.worker_id)) {
      const bool stopped = s.info.instance_state == dds::InstanceState::kDisposed;
      v.worker_state[s.data.worker_id] = stopped ? "stopped" : "LOST";
      if (board) board->on_worker_state(s.data.worker_id, stopped ? "stopped" : "lost");
    }
  }
  for (auto& s : f.rj.take())
    if (s.info.valid && wanted(s.data.campaign_id)) {
      v.jobs[s.data.job_id] = s.data;
      if (board) board->on_job(s.data);
    }
  for (auto& s : f.rp.take())
    if (s.info.valid && wanted(s.data.campaign_id)) {
      v.progress[s.data.job_id] = s.data;
      if (board) board->on_progress(s.data);
    }
  for (auto& s : f.rr.take()) {
    if (!s.info.valid || !wanted(s.data.campaign_id)) continue;
    if (board) board->on_result(s.data);
    if (!s.data.ok) {
      v.failures.push_back(s.data);
      if (v.failures.size() > 10) v.failures.erase(v.failures.begin());
    }
  }
}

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

void draw(const View& v, const MonitorOptions& o, bool tty) {
  if (tty) std::fputs("\x1b[H\x1b[2J", stdout);
  std::fputs(render(v, o).c_str(), stdout);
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
  const Dashboard dash = http ? start_dashboard(*http, o) : Dashboard{};
  View v;
  const bool tty = isatty(STDOUT_FILENO) != 0;
  auto last_draw = start - std::chrono::seconds(10);
  const auto& stop = stop_requested();
  while (!stop) {
    feed.ws.wait(std::chrono::milliseconds(100));
    take_samples(feed, o, v, dash.board.get());
    if (dash.board) continue;  // the page draws; nothing to print
    const auto now = std::chrono::steady_clock::now();
    if (o.once) {
      if (now - start >= std::chrono::duration<double>(o.seconds)) break;
      continue;
    }
    if (now - last_draw >= std::chrono::seconds(1)) {
      last_draw = now;
      draw(v, o, tty);
    }
  }
  if (o.once) std::fputs(render(v, o).c_str(), stdout);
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
