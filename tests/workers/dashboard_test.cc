// tomsweep monitor --http: the live web dashboard, during a real tiny
// campaign, in headless Chromium (DDS domains: kDashboard).
// Before httplib.h, whose system headers' macros break Eigen (via sim/).
#include "coordinator/campaign/campaign.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <httplib.h>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>
#include <thread>

#include "tests/headless_chromium.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/cli/dashboard/dashboard.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kDashboard;

namespace fs = std::filesystem;
using e2e::eventually;
using e2e::Process;
using json = nlohmann::json;

// The port the monitor printed ("dashboard at http://127.0.0.1:PORT/"), 0 if none yet.
int dashboard_port(const Process& p) {
  std::smatch m;
  const std::string log = p.log();
  if (std::regex_search(log, m, std::regex("dashboard at http://127\\.0\\.0\\.1:([0-9]+)/")))
    return std::stoi(m[1]);
  return 0;
}

json get_state(int port) {
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(5, 0);
  auto r = c.Get("/api/state");
  if (!r || r->status != 200) return json();
  return json::parse(r->body);
}

json status_db(const std::string& db) {
  std::string out;
  // (...) so that e2e::sh's own 2>&1 does not mix the log into the JSON.
  if (e2e::sh("(" + e2e::kTomsweep + " status --db " + db + " --json 2>/dev/null)", &out) != 0)
    return json();
  return json::parse(out);
}

// The number in <span class="count-NAME">N</span> of the dumped DOM, -1 if none.
int dom_count(const std::string& dom, const std::string& name) {
  std::smatch m;
  if (std::regex_search(dom, m, std::regex("class=\"count-" + name + "\">([0-9]+)<")))
    return std::stoi(m[1]);
  return -1;
}

void expect_no_page_errors(const std::string& dom, const e2e::HeadlessChromium& page,
                           const std::string& stderr_text) {
  EXPECT_NE(dom.find("<div id=\"js-errors\"></div>"), std::string::npos) << "script errors";
  for (const std::string& e : page.page_errors()) ADD_FAILURE() << "page error: " << e;
  EXPECT_EQ(stderr_text.find(":ERROR:CONSOLE"), std::string::npos) << stderr_text;
}

bool has_curve(const std::string& dom) {
  return std::regex_search(dom, std::regex("<polyline points=\"[0-9.]+,[0-9.]+ [0-9.]+,"));
}

// One browser follows the whole campaign in real time (tests/headless_chromium.h
// says why not Chromium's command line and its virtual clock).
TEST(SlowDashboard, FollowsATinyCampaignLiveInHeadlessChromium) {
  if (!fs::exists("/usr/bin/chromium"))
    GTEST_SKIP() << "/usr/bin/chromium is not installed (deploy/setup.sh installs it)";
  const std::string dir = e2e::fresh_dir("dashboard");
  const std::string db = dir + "/ledger.sqlite";
  // Chromium's first start on a fresh machine (font cache, first-run
  // services) has taken minutes: pay for it before the campaign starts, so
  // that the page below sees the campaign live.
  { e2e::HeadlessChromium warmup("about:blank", dir + "/warmup.log", 800, 600); }
  Process mon(
      {"monitor", "--http", "127.0.0.1:0", "--domain", kDomains.arg(0), "--dds-config", "local"},
      dir + "/monitor.log");
  ASSERT_TRUE(eventually(20, [&] { return dashboard_port(mon) > 0; })) << mon.log();
  const int port = dashboard_port(mon);
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/";
  Process coord(e2e::coordinator_args(db, kDomains.arg(0), e2e::kTiny, "30"), dir + "/coord.log");
  Process a(e2e::worker_args(kDomains.arg(0), dir + "/a"), dir + "/a.log");
  Process b(e2e::worker_args(kDomains.arg(0), dir + "/b"), dir + "/b.log");

  // Read-only.
  {
    httplib::Client c("127.0.0.1", port);
    auto r = c.Post("/api/state", "x", "text/plain");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 405);
  }

  // Mid-campaign: the page opens while jobs run.
  ASSERT_TRUE(eventually(120, [&] {
    const json s = get_state(port);
    return !s.is_null() && !s["campaigns"].empty() && s["campaigns"][0]["jobs_done"] > 0;
  })) << mon.log();
  const std::string browser_log = dir + "/chromium.log";
  e2e::HeadlessChromium page(url, browser_log, 1200, 2400);
  ASSERT_TRUE(page.ok()) << page.error() << "\n" << e2e::slurp(browser_log);
  std::string dom;
  ASSERT_TRUE(page.wait_for_dom(
      30, [](const std::string& d) { return dom_count(d, "total") > 0; }, &dom))
      << page.error() << "\n"
      << dom;
  // The page catches up with the ledger within seconds, and never shows more
  // than the ledger holds (DDS brings the monitor each change a moment late).
  const json before = status_db(db);
  ASSERT_FALSE(before.is_null());
  const int done_before = before["states"]["done"].get<int>();
  EXPECT_TRUE(page.wait_for_dom(
      30, [&](const std::string& d) { return dom_count(d, "done") >= done_before; }, &dom))
      << done_before << " done in the ledger\n"
      << dom;
  const json after = status_db(db);
  ASSERT_FALSE(after.is_null());
  EXPECT_EQ(dom_count(dom, "total"), before["jobs"].get<int>()) << dom;
  EXPECT_LE(dom_count(dom, "done"), after["states"]["done"].get<int>()) << dom;
  // A job that finishes while the page is open shows in the DOM without a reload.
  EXPECT_TRUE(page.wait_for_dom(
      240, [](const std::string& d) { return d.find("class=\"change change-done\"") != d.npos; },
      &dom))
      << "no job finished while the page was open: " << page.error() << "\n"
      << dom;

  // Learning curves in a screenshot, once a trainer has two epochs.
  ASSERT_TRUE(page.wait_for_dom(240, has_curve, &dom)) << page.error() << "\n" << dom;
  const std::string shot = dir + "/dashboard.png";
  ASSERT_TRUE(page.screenshot(shot)) << page.error() << "\n" << e2e::slurp(browser_log);
  EXPECT_GT(fs::file_size(shot), 20000u);

  // At the end: the same counts as the ledger, the tables, no failure.
  ASSERT_EQ(coord.wait(240), 0) << coord.log();
  ASSERT_TRUE(eventually(10, [&] {
    const json s = get_state(port);
    return !s.is_null() && s["campaigns"][0]["state"] == "done";
  }));
  const json final_state = get_state(port);
  const json ledger = status_db(db);
  EXPECT_EQ(final_state["campaigns"][0]["jobs_done"], ledger["states"]["done"]);
  EXPECT_EQ(final_state["campaigns"][0]["jobs_total"], ledger["jobs"]);
  EXPECT_NE(final_state["tables_html"].get<std::string>().find("<table"), std::string::npos)
      << final_state["tables_note"];
  const int done = ledger["states"]["done"].get<int>();
  EXPECT_TRUE(page.wait_for_dom(
      30,
      [&](const std::string& d) {
        return dom_count(d, "done") == done && d.find("Table 1") != d.npos;
      },
      &dom))
      << page.error() << "\n"
      << dom;
  expect_no_page_errors(dom, page, e2e::slurp(browser_log));
  EXPECT_NE(dom.find("<li class=\"muted\">none</li>"), std::string::npos) << "no failure";

  mon.terminate();
  EXPECT_EQ(mon.wait(2.0), 0) << mon.log();
}

TEST(Dashboard, AnAdaptiveCampaignShowsItsPlanFromTheCommittedResults) {
  const coord::Campaign c =
      coord::load_campaign(std::string(TOM_SOURCE_DIR) + "/tests/data/adaptive_tiny.toml");
  workers::DashboardState board(1);
  protocol::Campaign m;
  m.campaign_id = c.hash();
  m.name = c.name;
  m.spec_json = c.canonical().dump();
  m.state = protocol::CampaignState::kRunning;
  board.on_campaign(m);
  const json state = json::parse(board.json(0, std::chrono::milliseconds(0)));
  ASSERT_EQ(state["campaigns"].size(), 1u);
  const json& lines = state["campaigns"][0]["adaptive"];
  ASSERT_TRUE(lines.is_array()) << state.dump();
  EXPECT_EQ(lines[0], "8 of 16 trainer runs of the full grid so far");
  EXPECT_EQ(lines[1], "maps=2 bel: rung 1 (2 rates x 2 seeds) running");
  // A campaign without [adaptive] has no such key.
  m.campaign_id = "other";
  m.spec_json = coord::load_campaign(e2e::kTiny).canonical().dump();
  board.on_campaign(m);
  const json both = json::parse(board.json(0, std::chrono::milliseconds(0)));
  for (const json& x : both["campaigns"]) {
    if (x["campaign_id"] == "other") {
      EXPECT_FALSE(x.contains("adaptive"));
    }
  }
}

TEST(Dashboard, APortInUseOrAMalformedAddressExitsWithCodeTwo) {
  const std::string dir = e2e::fresh_dir("dashboard_bad");
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&sa), sizeof sa), 0);
  ASSERT_EQ(::listen(fd, 1), 0);
  socklen_t len = sizeof sa;
  getsockname(fd, reinterpret_cast<sockaddr*>(&sa), &len);
  const std::string busy = "127.0.0.1:" + std::to_string(ntohs(sa.sin_port));
  Process in_use({"monitor", "--http", busy, "--domain", kDomains.arg(1), "--dds-config", "local"},
                 dir + "/busy.log");
  EXPECT_EQ(in_use.wait(30), 2) << in_use.log();
  EXPECT_NE(in_use.log().find("is already in use"), std::string::npos) << in_use.log();
  ::close(fd);
  for (const char* bad : {"127.0.0.1:99999", "nohost:8080", "127.0.0.1:", "1.2.3:80", "8o8o"}) {
    Process p({"monitor", "--http", bad, "--domain", kDomains.arg(1)}, dir + "/bad.log");
    EXPECT_EQ(p.wait(30), 2) << bad << ": " << p.log();
  }
}

// A dashboard on DDS domain kDomains[1], where nothing publishes; *port is the port it
// serves on, 0 if it did not start within 20 s.
std::unique_ptr<Process> idle_dashboard(const std::string& dir, int* port) {
  auto mon = std::make_unique<Process>(
      std::vector<std::string>{"monitor", "--http", "127.0.0.1:0", "--domain", kDomains.arg(1),
                               "--dds-config", "local"},
      dir + "/monitor.log");
  *port = eventually(20, [&] { return dashboard_port(*mon) > 0; }) ? dashboard_port(*mon) : 0;
  return mon;
}

TEST(Dashboard, EndsWithinASecondOfSigtermWhileAPageIsWaiting) {
  const std::string dir = e2e::fresh_dir("dashboard_signal");
  int port = 0;
  const auto mon = idle_dashboard(dir, &port);
  ASSERT_GT(port, 0) << mon->log();
  const json s = get_state(port);
  ASSERT_FALSE(s.is_null());
  // A long poll that would wait 2 s for a change that never comes.
  std::thread poll([&] {
    httplib::Client c("127.0.0.1", port);
    c.Get(("/api/state?since=" + std::to_string(s["version"].get<uint64_t>())).c_str());
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  mon->terminate();
  EXPECT_EQ(mon->wait(1.0), 0) << mon->log();
  poll.join();
}

TEST(Dashboard, ALongPollWithWaitZeroAnswersAtOnceAndABadWaitIsRefused) {
  const std::string dir = e2e::fresh_dir("dashboard_wait");
  int port = 0;
  const auto mon = idle_dashboard(dir, &port);
  ASSERT_GT(port, 0) << mon->log();
  const json s = get_state(port);
  ASSERT_FALSE(s.is_null());
  const std::string since = "/api/state?since=" + std::to_string(s["version"].get<uint64_t>());
  httplib::Client c("127.0.0.1", port);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = c.Get((since + "&wait=0").c_str());
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_LT(waited, 1.0) << "nothing changed, and wait=0 must not hold the request";
  const auto t1 = std::chrono::steady_clock::now();
  r = c.Get(since.c_str());
  ASSERT_TRUE(r);
  EXPECT_GE(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count(), 1.5)
      << "without wait the long poll holds for 2 s";
  for (const char* bad : {"-1", "2001", "x", "", "5ms"}) {
    r = c.Get((since + "&wait=" + bad).c_str());
    ASSERT_TRUE(r) << bad;
    EXPECT_EQ(r->status, 400) << bad;
    EXPECT_NE(r->body.find("wait must be a number of milliseconds in 0..2000"), std::string::npos)
        << r->body;
  }
  mon->terminate();
  EXPECT_EQ(mon->wait(2.0), 0) << mon->log();
}

}  // namespace
}  // namespace tom
