// Dashboard state, its JSON, and the HTTP server (cpp-httplib, Debian's
// libcpp-httplib-dev). See dashboard.h.
#include "workers/cli/dashboard/dashboard.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <map>
#include <vector>

#include <nlohmann/json.hpp>

#include "coordinator/adaptive/plan.h"
#include "coordinator/analysis/results.h"
#include "coordinator/analysis/tables.h"
#include "coordinator/campaign/jobs.h"
#include "sim/base/error.h"
// Last: its macros (via the OpenSSL and zlib headers) break Eigen's templates.
#include <httplib.h>

namespace tom::workers {

namespace {

using Json = nlohmann::json;

int64_t now_unix_ms() {
  using namespace std::chrono;
  return duration_cast<milliseconds>(system_clock::now().time_since_epoch()).count();
}

Json number_or_null(double v) {
  if (!std::isfinite(v)) return nullptr;
  return v;
}

// Points of a learning curve: validation accuracy by epoch.
struct Curve {
  std::string label;
  uint32_t attempt = 0;
  std::map<uint32_t, double> points;
  bool final = false;  // from the result's history: exact and complete
};

struct JobView {
  protocol::Job job;
  std::string point;  // grid point (coord::job_summary of the descriptor)
  bool has_progress = false;
  protocol::Progress progress;  // latest of the current attempt
};

}  // namespace

struct DashboardState::Data {
  long domain = 0;
  std::map<std::string, protocol::Campaign> campaigns;
  std::map<std::string, std::pair<protocol::Worker, std::string>> workers;
  std::map<std::string, JobView> jobs;
  std::map<std::string, Curve> curves;
  std::vector<protocol::Result> failures;
  // Verified results of trainers the coordinator has not said done yet.
  std::map<std::string, protocol::Result> uncommitted;
  std::vector<UnverifiedSample> unverified;  // the last 50 kinds
  uint64_t unverified_total = 0;
  std::map<std::string, coord::RunRecord> records;
  // Adaptive campaigns: the full grid's jobs, and the plan's status lines,
  // replayed on the committed results as the coordinator plans them.
  std::map<std::string, std::pair<coord::Campaign, std::vector<coord::Job>>> grids;
  std::map<std::string, std::vector<std::string>> adaptive;
  std::string tables_html;
  std::string tables_note = "no trainer result yet";
  std::string report;  // link to the report, "" if none

  bool tables = true;  // render the tables as results come (DashboardState's `tables`)

  void update_adaptive();

  void add_record(const protocol::Result& r, const JobView& jv) {
    try {
      const coord::TrainResult res = coord::train_result(Json::parse(r.payload_json));
      coord::RunRecord rec = coord::record_from_json(r.job_id, Json::parse(jv.job.descriptor_json),
                                                     res.run, res.metrics);
      Curve& c = curves[r.job_id];
      c.label = jv.point;
      c.points.clear();
      for (size_t i = 0; i < rec.val_curve.size(); ++i)
        c.points[static_cast<uint32_t>(i + 1)] = rec.val_curve[i];
      c.final = true;
      records[r.job_id] = std::move(rec);
    } catch (const std::exception& e) {
      tables_note = "result of " + r.job_id + " could not be read: " + e.what();
      return;
    }
    update_adaptive();
    if (!tables) return;
    std::vector<coord::RunRecord> all;
    for (const auto& [id, rec] : records) all.push_back(rec);
    try {
      tables_html = coord::render_html_tables(coord::build_tables(all));
      tables_note = std::to_string(all.size()) + " trainer result(s)";
    } catch (const std::exception& e) {
      tables_html.clear();
      tables_note =
          std::to_string(all.size()) + " trainer result(s); no table yet (" + e.what() + ")";
    }
  }
};

void DashboardState::Data::update_adaptive() {
  for (const auto& [id, grid] : grids) {
    try {
      const coord::AdaptivePlan p = coord::plan_adaptive(grid.first, grid.second, records);
      std::vector<std::string> lines = {
          std::to_string(p.trainer_wanted) + " of " + std::to_string(p.trainer_jobs) +
          " trainer runs of the full grid" + (p.complete ? ", complete" : " so far")};
      for (const std::string& l : p.status_lines()) lines.push_back(l);
      adaptive[id] = lines;
    } catch (const std::exception& e) {
      adaptive[id] = {std::string("adaptive plan not known: ") + e.what()};
    }
  }
}

DashboardState::DashboardState(long domain, bool tables) : d_(std::make_unique<Data>()) {
  d_->domain = domain;
  d_->tables = tables;
}

DashboardState::~DashboardState() = default;

void DashboardState::on_campaign(const protocol::Campaign& c) {
  std::lock_guard<std::mutex> lock(mu_);
  d_->campaigns[c.campaign_id] = c;
  if (!d_->grids.count(c.campaign_id) && c.spec_json.find("\"adaptive\"") != std::string::npos) {
    try {
      coord::Campaign spec = coord::campaign_from_spec(Json::parse(c.spec_json));
      if (spec.adaptive.present) {
        auto jobs = coord::expand_jobs(spec, coord::kDefaultMaxJobs);
        d_->grids[c.campaign_id] = {std::move(spec), std::move(jobs)};
        d_->update_adaptive();
      }
    } catch (const std::exception& e) {
      d_->adaptive[c.campaign_id] = {std::string("adaptive plan not known: ") + e.what()};
    }
  }
  ++version_;
  changed_.notify_all();
}

void DashboardState::on_worker(const protocol::Worker& w, const std::string& state) {
  std::lock_guard<std::mutex> lock(mu_);
  d_->workers[w.worker_id] = {w, state};
  ++version_;
  changed_.notify_all();
}

void DashboardState::on_worker_state(const std::string& worker_id, const std::string& state) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = d_->workers.find(worker_id);
  if (it == d_->workers.end()) return;
  it->second.second = state;
  ++version_;
  changed_.notify_all();
}

void DashboardState::drop_worker(const std::string& worker_id) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!d_->workers.erase(worker_id)) return;
  ++version_;
  changed_.notify_all();
}

void DashboardState::on_job(const protocol::Job& j) {
  std::lock_guard<std::mutex> lock(mu_);
  JobView& v = d_->jobs[j.job_id];
  if (v.point.empty()) {
    try {
      v.point = coord::job_summary(Json::parse(j.descriptor_json));
    } catch (const std::exception&) {
      v.point = "?";
    }
  }
  if (v.job.attempt != j.attempt) v.has_progress = false;
  v.job = j;
  if (auto it = d_->uncommitted.find(j.job_id); it != d_->uncommitted.end()) {
    if (j.state == protocol::JobState::kDone && j.attempt == it->second.attempt &&
        j.kind == protocol::JobKind::kTrain)
      d_->add_record(it->second, v);
    if (j.state == protocol::JobState::kDone || j.attempt > it->second.attempt)
      d_->uncommitted.erase(it);
  }
  ++version_;
  changed_.notify_all();
}

void DashboardState::on_progress(const protocol::Progress& p) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = d_->jobs.find(p.job_id);
  if (it == d_->jobs.end() || p.attempt != it->second.job.attempt) return;  // stale attempt
  it->second.progress = p;
  it->second.has_progress = true;
  if (it->second.job.kind == protocol::JobKind::kTrain && p.epoch > 0 && !std::isnan(p.accuracy)) {
    Curve& c = d_->curves[p.job_id];
    if (!c.final) {
      if (c.attempt != p.attempt) c.points.clear();  // a new attempt starts over
      c.attempt = p.attempt;
      c.label = it->second.point;
      c.points[p.epoch] = p.accuracy;
    }
  }
  ++version_;
  changed_.notify_all();
}

void DashboardState::on_result(const protocol::Result& r) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!r.ok) {
    d_->failures.push_back(r);
    if (d_->failures.size() > 50) d_->failures.erase(d_->failures.begin());
  } else {
    // Committed only when the coordinator says so: its Job sample done with
    // this attempt (now, or when it comes).
    auto it = d_->jobs.find(r.job_id);
    if (it != d_->jobs.end() && it->second.job.state == protocol::JobState::kDone &&
        it->second.job.attempt == r.attempt) {
      if (it->second.job.kind == protocol::JobKind::kTrain) d_->add_record(r, it->second);
    } else {
      d_->uncommitted[r.job_id] = r;
    }
  }
  ++version_;
  changed_.notify_all();
}

void DashboardState::on_unverified(const UnverifiedSample& u, bool first) {
  std::lock_guard<std::mutex> lock(mu_);
  ++d_->unverified_total;
  if (!first) return;
  d_->unverified.push_back(u);
  if (d_->unverified.size() > 50) d_->unverified.erase(d_->unverified.begin());
  ++version_;
  changed_.notify_all();
}

void DashboardState::set_report_link(const std::string& url) {
  std::lock_guard<std::mutex> lock(mu_);
  d_->report = url;
  ++version_;
  changed_.notify_all();
}

uint64_t DashboardState::version() const {
  std::lock_guard<std::mutex> lock(mu_);
  return version_;
}

void DashboardState::wake_all() {
  std::lock_guard<std::mutex> lock(mu_);
  closing_ = true;
  changed_.notify_all();
}

namespace {

// One campaign of /api/state, with its ETA: linear in finished jobs since the
// first start, unknown (-1) before one finished, 0 once it is not running.
Json campaign_json(const std::string& id, const protocol::Campaign& c, int64_t now,
                   const std::vector<std::string>* adaptive) {
  Json x;
  if (adaptive) x["adaptive"] = *adaptive;
  x["campaign_id"] = id;
  x["name"] = c.name;
  x["state"] = protocol::to_string(c.state);
  x["jobs_total"] = c.jobs_total;
  x["jobs_pending"] = c.jobs_pending;
  x["jobs_assigned"] = c.jobs_assigned;
  x["jobs_running"] = c.jobs_running;
  x["jobs_done"] = c.jobs_done;
  x["jobs_failed"] = c.jobs_failed;
  x["results_duplicate"] = c.results_duplicate;
  x["results_rejected"] = c.results_rejected;
  x["coordinator"] = c.coordinator;
  x["started_unix_ms"] = c.started_unix_ms;
  double eta = -1;
  const uint32_t finished = c.jobs_done + c.jobs_failed;
  if (c.state == protocol::CampaignState::kRunning && finished > 0 && c.started_unix_ms > 0 &&
      c.jobs_total >= finished) {
    const double elapsed = static_cast<double>(now - c.started_unix_ms) / 1000.0;
    eta = elapsed / finished * (c.jobs_total - finished);
  } else if (c.state != protocol::CampaignState::kRunning) {
    eta = 0;
  }
  x["eta_seconds"] = eta;
  return x;
}

Json worker_json(const std::string& id, const protocol::Worker& w, const std::string& state) {
  Json roles = Json::array();
  for (auto r : w.roles) roles.push_back(protocol::to_string(r));
  return {{"worker_id", id},
          {"host", w.host},
          {"pid", w.pid},
          {"state", state},
          {"roles", roles},
          {"total_slots", w.total_slots},
          {"free_slots", w.free_slots},
          {"running_job_ids", w.running_job_ids},
          {"campaign_id", w.campaign_id},
          {"version", w.version}};
}

// One job with its latest progress; a trainer's recorded result (`record`,
// may be null) gives the accuracy.
Json job_json(const std::string& id, const JobView& v, const coord::RunRecord* record) {
  Json x;
  x["job_id"] = id;
  x["campaign_id"] = v.job.campaign_id;
  x["kind"] = protocol::to_string(v.job.kind);
  x["point"] = v.point;
  x["state"] = protocol::to_string(v.job.state);
  x["attempt"] = v.job.attempt;
  x["worker_id"] = v.job.worker_id;
  const bool p = v.has_progress;
  x["epoch"] = p ? v.progress.epoch : 0;
  x["total_epochs"] = p ? v.progress.total_epochs : 0;
  x["step"] = p ? v.progress.step : 0;
  x["total_steps"] = p ? v.progress.total_steps : 0;
  x["accuracy"] = p ? number_or_null(v.progress.accuracy) : Json(nullptr);
  x["loss"] = p ? number_or_null(v.progress.loss) : Json(nullptr);
  x["eta_seconds"] = p ? number_or_null(v.progress.eta_seconds) : Json(nullptr);
  x["message"] = p ? v.progress.message : "";
  if (record) x["accuracy"] = number_or_null(record->val_accuracy);
  return x;
}

Json curve_json(const std::string& id, const Curve& c, const std::map<std::string, JobView>& jobs) {
  Json pts = Json::array();
  for (const auto& [e, a] : c.points) pts.push_back({e, a});
  auto jt = jobs.find(id);
  const bool running = jt != jobs.end() && (jt->second.job.state == protocol::JobState::kRunning ||
                                            jt->second.job.state == protocol::JobState::kAssigned);
  return {{"job_id", id}, {"label", c.label}, {"running", running}, {"points", pts}};
}

}  // namespace

std::vector<std::string> DashboardState::adaptive_lines(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = d_->adaptive.find(id);
  return it == d_->adaptive.end() ? std::vector<std::string>{} : it->second;
}

std::string DashboardState::json(uint64_t since, std::chrono::milliseconds max_wait) const {
  std::unique_lock<std::mutex> lock(mu_);
  if (since > 0) changed_.wait_for(lock, max_wait, [&] { return closing_ || version_ > since; });
  const Data& d = *d_;
  const int64_t now = now_unix_ms();
  Json j;
  j["domain"] = d.domain;
  j["version"] = version_;
  j["now_unix_ms"] = now;
  j["campaigns"] = Json::array();
  for (const auto& [id, c] : d.campaigns) {
    const auto a = d.adaptive.find(id);
    j["campaigns"].push_back(
        campaign_json(id, c, now, a == d.adaptive.end() ? nullptr : &a->second));
  }
  j["workers"] = Json::array();
  for (const auto& [id, w] : d.workers) j["workers"].push_back(worker_json(id, w.first, w.second));
  j["jobs"] = Json::array();
  for (const auto& [id, v] : d.jobs) {
    const auto r = d.records.find(id);
    j["jobs"].push_back(job_json(id, v, r == d.records.end() ? nullptr : &r->second));
  }
  j["failures"] = Json::array();
  for (const auto& r : d.failures)
    j["failures"].push_back({{"job_id", r.job_id},
                             {"attempt", r.attempt},
                             {"worker_id", r.worker_id},
                             {"error", r.error}});
  j["unverified"] = Json::array();
  for (const auto& u : d.unverified)
    j["unverified"].push_back({{"topic", u.topic},
                               {"job_id", u.job_id},
                               {"attempt", u.attempt},
                               {"worker_id", u.worker_id},
                               {"detail", u.detail},
                               {"reason", u.reason}});
  j["unverified_total"] = d.unverified_total;
  j["curves"] = Json::array();
  for (const auto& [id, c] : d.curves) j["curves"].push_back(curve_json(id, c, d.jobs));
  j["results"] = d.records.size();
  j["tables_html"] = d.tables_html;
  j["tables_note"] = d.tables_note;
  j["report"] = d.report;
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

HttpAddress parse_http_address(const std::string& value) {
  const std::string what = "--http '" + value + "'";
  std::string host = "127.0.0.1", port = value;
  const auto colon = value.rfind(':');
  if (colon != std::string::npos) {
    host = value.substr(0, colon);
    port = value.substr(colon + 1);
  }
  if (host == "localhost") host = "127.0.0.1";
  in_addr a{};
  if (inet_pton(AF_INET, host.c_str(), &a) != 1)
    throw InputError(what + ": host must be an IPv4 address or localhost, as HOST:PORT");
  if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos)
    throw InputError(what + ": port must be a number 0..65535, as HOST:PORT");
  const int p = std::stoi(port);
  if (p > 65535) throw InputError(what + ": port must be 0..65535");
  return {host, p};
}

struct DashboardServer::Impl {
  httplib::Server server;
};

namespace {

// Binds a probe socket to `address` first: httplib only says "false", the
// errno says why (a port in use, an address not of this host).
void probe_port(const HttpAddress& address, const std::string& where) {
  if (address.port == 0) return;
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return;
  int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(static_cast<uint16_t>(address.port));
  inet_pton(AF_INET, address.host.c_str(), &sa.sin_addr);
  const int rc = ::bind(fd, reinterpret_cast<sockaddr*>(&sa), sizeof sa);
  const int err = errno;
  ::close(fd);
  if (rc == 0) return;
  if (err == EADDRINUSE)
    throw InputError(where + ": port " + std::to_string(address.port) +
                     " is already in use (pick another, or 0 for any free port)");
  throw InputError(where + ": cannot listen there: " + std::strerror(err));
}

// GET /api/state?since=V&wait=MS: the state's JSON, long-polled.
void serve_state(const DashboardState& state, const httplib::Request& req, httplib::Response& res) {
  uint64_t since = 0;
  if (req.has_param("since")) {
    try {
      since = std::stoull(req.get_param_value("since"));
    } catch (const std::exception&) {
      res.status = 400;
      res.set_content("since must be a number\n", "text/plain");
      return;
    }
  }
  // wait=MS (0..2000, default 2000) bounds the long poll: 0 answers at once,
  // for clients whose clock stops while a request is open (headless capture).
  long wait_ms = 2000;
  if (req.has_param("wait")) {
    const std::string w = req.get_param_value("wait");
    char* end = nullptr;
    wait_ms = std::strtol(w.c_str(), &end, 10);
    if (w.empty() || *end != '\0' || wait_ms < 0 || wait_ms > 2000) {
      res.status = 400;
      res.set_content("wait must be a number of milliseconds in 0..2000\n", "text/plain");
      return;
    }
  }
  res.set_header("Cache-Control", "no-store");
  res.set_content(state.json(since, std::chrono::milliseconds(wait_ms)), "application/json");
}

// Read-only: nothing but GET (and HEAD) is served.
void refuse_writes(httplib::Server& s) {
  auto refuse = [](const httplib::Request&, httplib::Response& res) {
    res.status = 405;
    res.set_header("Allow", "GET, HEAD");
    res.set_content("the dashboard is read-only\n", "text/plain");
  };
  s.Post(R"(.*)", refuse);
  s.Put(R"(.*)", refuse);
  s.Patch(R"(.*)", refuse);
  s.Delete(R"(.*)", refuse);
}

}  // namespace

DashboardServer::DashboardServer(const HttpAddress& address, DashboardState& state,
                                 const std::string& report_dir)
    : impl_(std::make_unique<Impl>()) {
  const std::string where = "--http " + address.host + ":" + std::to_string(address.port);
  probe_port(address, where);
  httplib::Server& s = impl_->server;
  // No keep-alive and a short read timeout: an idle connection must not
  // hold a server thread (and so delay a stop) for long.
  s.set_keep_alive_max_count(1);
  s.set_keep_alive_timeout(1);
  s.set_read_timeout(0, 500000);
  s.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(dashboard_page(), "text/html; charset=utf-8");
  });
  s.Get("/api/state", [&state](const httplib::Request& req, httplib::Response& res) {
    serve_state(state, req, res);
  });
  if (!report_dir.empty()) {
    if (!s.set_mount_point("/report", report_dir))
      throw InputError("--report: no such folder '" + report_dir + "'");
    state.set_report_link("/report/index.html");
  }
  refuse_writes(s);
  if (address.port == 0) {
    port_ = s.bind_to_any_port(address.host);
  } else {
    port_ = s.bind_to_port(address.host, address.port) ? address.port : -1;
  }
  if (port_ <= 0) throw InputError(where + ": cannot listen there");
  thread_ = std::thread([this] { impl_->server.listen_after_bind(); });
  state_ = &state;
}

DashboardServer::~DashboardServer() {
  if (state_) state_->wake_all();
  impl_->server.stop();
  if (thread_.joinable()) thread_.join();
}

}  // namespace tom::workers
