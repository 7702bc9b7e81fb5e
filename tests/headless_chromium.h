// One headless Chromium showing one page, driven in real time over the
// DevTools protocol on a pipe (--remote-debugging-pipe: requests on fd 3,
// answers and events on fd 4, each message a JSON text ended by '\0').
//
// Why not the command line's --dump-dom/--screenshot with
// --virtual-time-budget: under a loaded full test run, Chromium 156 twice in a
// row never ended a --screenshot session (its virtual-time budget never
// expired while the dashboard kept a long poll open), in CI and here. Over the
// protocol every wait is a condition on the live DOM with a real deadline, and
// one browser serves the whole test instead of a launch per look.
//
// Not thread-safe: one test thread drives one page.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tests/eventually.h"

namespace tom {
namespace e2e {

class HeadlessChromium {
 public:
  using json = nlohmann::json;
  using Clock = std::chrono::steady_clock;

  // Starts /usr/bin/chromium with a fresh profile at log_path + ".profile",
  // stderr to log_path, a window of width × height, showing `url`, and
  // attaches to its page. A browser that has no page within 60 s is killed and
  // started once more (a first start on a fresh, loaded machine — font cache,
  // first-run services — was seen to take minutes). ok() says whether it
  // worked; error() says why not.
  HeadlessChromium(const std::string& url, const std::string& log_path, int width, int height)
      : log_path_(log_path) {
    for (int attempt = 0; attempt < 2 && session_.empty(); ++attempt) {
      stop();
      if (start(url, width, height)) attach(Clock::now() + std::chrono::seconds(60));
    }
  }
  ~HeadlessChromium() { stop(); }
  HeadlessChromium(const HeadlessChromium&) = delete;
  HeadlessChromium& operator=(const HeadlessChromium&) = delete;

  bool ok() const { return !session_.empty(); }
  const std::string& error() const { return error_; }

  // The value of a JavaScript expression evaluated in the page, nullopt if it
  // threw or no answer came within `seconds` (error() says which).
  std::optional<json> eval(const std::string& expression, double seconds = 30) {
    const auto r =
        call("Runtime.evaluate", {{"expression", expression}, {"returnByValue", true}}, seconds);
    if (!r) return std::nullopt;
    if (r->contains("exceptionDetails")) {
      error_ = "the expression threw: " + (*r)["exceptionDetails"].dump();
      return std::nullopt;
    }
    const json& v = (*r)["result"];
    return v.contains("value") ? v["value"] : json();
  }

  // The page's whole DOM as HTML, "" if it has none yet.
  std::string dom() {
    const auto v = eval("document.documentElement ? document.documentElement.outerHTML : ''", 30);
    return v && v->is_string() ? v->get<std::string>() : std::string();
  }

  // Polls the DOM (e2e::eventually) until `pred(dom)` holds; false after `seconds`.
  template <class Pred>
  bool wait_for_dom(double seconds, Pred pred, std::string* last_dom = nullptr) {
    return eventually(seconds, [&] {
      const std::string d = dom();
      if (last_dom) *last_dom = d;
      return pred(d);
    });
  }

  // Writes a PNG of the page's viewport to `path`; false (and error()) if none came.
  bool screenshot(const std::string& path, double seconds = 60) {
    const auto r = call("Page.captureScreenshot", {{"format", "png"}}, seconds);
    if (!r || !(*r)["data"].is_string()) return false;
    const std::string png = base64_decode((*r)["data"].get<std::string>());
    std::ofstream(path, std::ios::binary).write(png.data(), static_cast<long>(png.size()));
    return !png.empty();
  }

  // Uncaught exceptions and console errors the page reported since it attached.
  const std::vector<std::string>& page_errors() const { return page_errors_; }

 private:
  bool start(const std::string& url, int width, int height) {
    int to_chrome[2], from_chrome[2];
    if (pipe2(to_chrome, O_CLOEXEC) != 0 || pipe2(from_chrome, O_CLOEXEC) != 0) {
      error_ = "pipe failed";
      return false;
    }
    const std::string profile = log_path_ + ".profile";
    std::filesystem::remove_all(profile);
    const std::vector<std::string> args{
        "/usr/bin/chromium",
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--enable-logging=stderr",
        "--v=0",
        "--remote-debugging-pipe",
        "--user-data-dir=" + profile,
        "--window-size=" + std::to_string(width) + "," + std::to_string(height),
        url};
    pid_ = fork();
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      setpgid(0, 0);  // its own group, so that stop() reaches every Chromium process
      // Through fds above 4 first: pipe2 may itself have returned 3 or 4.
      const int in = fcntl(to_chrome[0], F_DUPFD, 10);
      const int out = fcntl(from_chrome[1], F_DUPFD, 10);
      dup2(in, 3);
      dup2(out, 4);
      close(in);
      close(out);
      const int log = open(log_path_.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (log >= 0) dup2(log, STDERR_FILENO);
      const int null = open("/dev/null", O_WRONLY);
      if (null >= 0) dup2(null, STDOUT_FILENO);
      std::vector<char*> argv;
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    close(to_chrome[0]);
    close(from_chrome[1]);
    to_ = to_chrome[1];
    from_ = from_chrome[0];
    return pid_ > 0;
  }

  // Finds the page target and attaches to it with a flat session.
  void attach(Clock::time_point end) {
    while (Clock::now() < end) {
      const double left = std::chrono::duration<double>(end - Clock::now()).count();
      const auto targets = call("Target.getTargets", json::object(), left, /*browser=*/true);
      if (!targets) return;
      for (const auto& t : (*targets)["targetInfos"]) {
        if (t["type"] != "page") continue;
        const auto a = call("Target.attachToTarget",
                            {{"targetId", t["targetId"]}, {"flatten", true}}, left, true);
        if (!a) return;
        session_ = (*a)["sessionId"].get<std::string>();
        if (!call("Runtime.enable", json::object(), left)) session_.clear();
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    error_ = "Chromium showed no page within 60 s";
  }

  void stop() {
    if (pid_ > 0) {
      if (to_ >= 0) send("Browser.close", json::object(), true);
      int status = 0;
      eventually(5, [&] { return waitpid(pid_, &status, WNOHANG) != 0; });
      ::kill(-pid_, SIGKILL);
      ::kill(pid_, SIGKILL);
      waitpid(pid_, &status, 0);
      pid_ = -1;
    }
    if (to_ >= 0) close(to_);
    if (from_ >= 0) close(from_);
    to_ = from_ = -1;
    session_.clear();
    buffer_.clear();
  }

  int send(const std::string& method, const json& params, bool browser) {
    json m{{"id", ++last_id_}, {"method", method}, {"params", params}};
    if (!browser) m["sessionId"] = session_;
    const std::string text = m.dump() + '\0';
    // A browser that ended has closed its pipe: the write must fail with
    // EPIPE (then call() reports it), not kill the test process. Ignored only
    // for the write, so that the programs a test starts keep the default.
    struct sigaction ignore {
    }, before{};
    ignore.sa_handler = SIG_IGN;
    sigaction(SIGPIPE, &ignore, &before);
    size_t done = 0;
    while (done < text.size()) {
      const ssize_t n = write(to_, text.data() + done, text.size() - done);
      if (n <= 0) break;
      done += static_cast<size_t>(n);
    }
    sigaction(SIGPIPE, &before, nullptr);
    return last_id_;
  }

  // Sends a request and waits for its answer, recording page errors from the
  // events that arrive meanwhile. The answer's "result", or nullopt.
  std::optional<json> call(const std::string& method, const json& params, double seconds,
                           bool browser = false) {
    if (to_ < 0) {
      error_ = "no browser";
      return std::nullopt;
    }
    const int id = send(method, params, browser);
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    for (;;) {
      size_t zero;
      while ((zero = buffer_.find('\0')) != std::string::npos) {
        const json m = json::parse(buffer_.substr(0, zero), nullptr, false);
        buffer_.erase(0, zero + 1);
        if (m.is_discarded()) continue;
        note_event(m);
        if (m.value("id", -1) != id) continue;
        if (m.contains("error")) {
          error_ = method + ": " + m["error"].dump();
          return std::nullopt;
        }
        return m["result"];
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
      pollfd p{from_, POLLIN, 0};
      if (left.count() <= 0 || ::poll(&p, 1, static_cast<int>(left.count())) <= 0) {
        error_ = method + ": no answer within " + std::to_string(seconds) + " s";
        return std::nullopt;
      }
      char chunk[1 << 16];
      const ssize_t n = read(from_, chunk, sizeof chunk);
      if (n <= 0) {
        error_ = method + ": Chromium closed the pipe (it ended)";
        return std::nullopt;
      }
      buffer_.append(chunk, static_cast<size_t>(n));
    }
  }

  void note_event(const json& m) {
    if (!m.contains("method") || !m.contains("params")) return;
    const json& p = m["params"];
    if (m["method"] == "Runtime.exceptionThrown") {
      page_errors_.push_back(p.value("exceptionDetails", json()).dump());
    } else if (m["method"] == "Runtime.consoleAPICalled" && p.value("type", "") == "error") {
      page_errors_.push_back(p.value("args", json()).dump());
    }
  }

  static std::string base64_decode(const std::string& in) {
    std::string out;
    int bits = 0, value = 0;
    for (const char c : in) {
      int d;
      if (c >= 'A' && c <= 'Z')
        d = c - 'A';
      else if (c >= 'a' && c <= 'z')
        d = c - 'a' + 26;
      else if (c >= '0' && c <= '9')
        d = c - '0' + 52;
      else if (c == '+')
        d = 62;
      else if (c == '/')
        d = 63;
      else
        continue;  // '=' padding
      value = (value << 6) | d;
      bits += 6;
      if (bits >= 8) {
        bits -= 8;
        out.push_back(static_cast<char>((value >> bits) & 0xff));
      }
    }
    return out;
  }

  std::string log_path_;
  pid_t pid_ = -1;
  int to_ = -1, from_ = -1;
  int last_id_ = 0;
  std::string session_;
  std::string buffer_;
  std::string error_;
  std::vector<std::string> page_errors_;
};

}  // namespace e2e
}  // namespace tom
