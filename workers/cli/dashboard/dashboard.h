// The live web dashboard of `tomsweep monitor --http`: campaign state as the
// DDS topics show it (never the ledger, so it runs on any host of the domain),
// served read-only over HTTP as one offline page and a JSON endpoint
// (README "Watching a campaign"; docs/topics.md documents /api/state).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "workers/dds/dds.h"
#include "workers/protocol/protocol.h"

namespace tom::workers {

// A sample the monitor did not count: not from the participant the campaign's
// coordinator trusts for it (cli_monitor.cc, class Trust).
struct UnverifiedSample {
  std::string topic;  // "Result", "Progress", "Worker", "Job", "Campaign"
  std::string job_id;
  uint32_t attempt = 0;
  std::string worker_id;
  std::string detail;  // what it claimed (a failure's error, a progress message)
  std::string reason;  // who sent it and why that does not count
};

// What the dashboard knows, fed sample by sample from the DDS readers of the
// monitor loop, only with samples the coordinator would trust (the monitor
// checks their senders; the rest come through on_unverified). A trainer's
// result counts (results, tables, curves) only once the coordinator's Job
// sample says the job is done with that attempt. Thread-safe: one thread
// updates, HTTP threads read.
class DashboardState {
 public:
  // Without `tables` the results' tables are never rendered (the text
  // monitor, which shows only the adaptive lines, would pay for them on
  // every result); json() then holds an empty "tables_html".
  explicit DashboardState(long domain, bool tables = true);
  ~DashboardState();

  void on_campaign(const protocol::Campaign& c);
  // state: "alive", "stopped" or "lost".
  void on_worker(const protocol::Worker& w, const std::string& state);
  void on_worker_state(const std::string& worker_id, const std::string& state);
  // The worker's row goes (it was not the worker's: monitor's Trust).
  void drop_worker(const std::string& worker_id);
  void on_job(const protocol::Job& j);
  void on_progress(const protocol::Progress& p);
  void on_result(const protocol::Result& r);
  // A sample not counted; `first`: the first of its kind (topic, job, attempt,
  // worker, reason), listed; every one is counted.
  void on_unverified(const UnverifiedSample& u, bool first);
  // The adaptive plan's status lines of campaign `id` (the page's lines under
  // its progress bar; the text monitor prints them too); empty for a
  // campaign that is not adaptive or not seen. Thread-safe.
  std::vector<std::string> adaptive_lines(const std::string& id) const;
  // The link the page shows for the final report ("" : none).
  void set_report_link(const std::string& url);

  // The JSON document of /api/state (schema in docs/topics.md, "Dashboard
  // JSON"). Blocks up to max_wait until the state changed past version
  // `since` (long polling); since 0 returns at once.
  std::string json(uint64_t since, std::chrono::milliseconds max_wait) const;
  // Increments on every change.
  uint64_t version() const;
  // Wakes every waiting json() call (shutdown).
  void wake_all();

 private:
  struct Data;
  std::unique_ptr<Data> d_;
  mutable std::mutex mu_;
  mutable std::condition_variable changed_;
  uint64_t version_ = 1;
  bool closing_ = false;
};

// Parses an --http value: "PORT" (127.0.0.1:PORT) or "HOST:PORT" with HOST an
// IPv4 address or "localhost"; PORT 0..65535 (0: any free port). Throws
// InputError naming the value otherwise.
struct HttpAddress {
  std::string host;
  int port = 0;
};
HttpAddress parse_http_address(const std::string& value);

// An HTTP server of the dashboard on its own threads: GET / (the page),
// GET /api/state (JSON), GET /report/... (files of `report_dir` if given);
// every other method gets 405. Construction binds the socket: throws
// InputError if the address is in use or cannot be bound (exit 2).
// Destruction stops the server and joins its threads.
class DashboardServer {
 public:
  DashboardServer(const HttpAddress& address, DashboardState& state,
                  const std::string& report_dir = {});
  ~DashboardServer();
  DashboardServer(const DashboardServer&) = delete;
  DashboardServer& operator=(const DashboardServer&) = delete;

  // The port actually bound (useful with port 0).
  int port() const { return port_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
  DashboardState* state_ = nullptr;
  std::thread thread_;
};

// The dashboard page (HTML, CSS and JavaScript in one document, nothing
// fetched from elsewhere): workers/cli/dashboard/page.html, compiled in at
// build time. A static NUL-terminated string; thread-safe.
const char* dashboard_page();

}  // namespace tom::workers
