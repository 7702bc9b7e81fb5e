#include "workers/cli/signals.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <thread>

namespace tom::workers {

namespace {

using Clock = std::chrono::steady_clock;

std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
std::atomic<int> g_stop_code{1};
// Deadline as steady-clock ticks; max = none.
std::atomic<Clock::rep> g_deadline{Clock::time_point::max().time_since_epoch().count()};
std::atomic<int> g_deadline_code{1};
std::atomic<const char*> g_deadline_what{""};

// The self-pipe behind stop_fd(): [0] read end, [1] write end (non-blocking).
int g_pipe[2] = {-1, -1};

void on_signal(int sig) {
  int none = 0;
  g_signal.compare_exchange_strong(none, sig);
  g_stop = true;
  // write(2) is async-signal-safe; a full pipe is readable already. The
  // interrupted code's errno is kept.
  const int saved = errno;
  const char byte = 1;
  ssize_t n = ::write(g_pipe[1], &byte, 1);
  (void)n;
  errno = saved;
}

void say(const char* text) {
  // write(2), not stdio: the main thread may hold the stdio lock.
  ssize_t n = ::write(STDERR_FILENO, text, std::strlen(text));
  (void)n;
}

void watchdog() {
  Clock::time_point stop_seen{};
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const auto now = Clock::now();
    if (g_stop && stop_seen == Clock::time_point{}) stop_seen = now;
    if (stop_seen != Clock::time_point{} && now - stop_seen >= kStopGrace) {
      char line[128];
      std::snprintf(line, sizeof line, "tomsweep: still busy %.1f s after %s; exiting\n",
                    std::chrono::duration<double>(kStopGrace).count(),
                    g_signal == SIGINT ? "SIGINT" : "SIGTERM");
      say(line);
      _exit(g_stop_code);
    }
    if (now.time_since_epoch().count() >= g_deadline.load()) {
      char line[160];
      std::snprintf(line, sizeof line, "tomsweep: %s; exiting\n", g_deadline_what.load());
      say(line);
      _exit(g_deadline_code);
    }
  }
}

}  // namespace

void install_stop_signals(int exit_code) {
  g_stop_code = exit_code;
  static std::once_flag once;
  std::call_once(once, [] {
    if (::pipe2(g_pipe, O_CLOEXEC) == 0) ::fcntl(g_pipe[1], F_SETFL, O_NONBLOCK);
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    std::thread(watchdog).detach();
  });
}

const std::atomic<bool>& stop_requested() {
  return g_stop;
}

int stop_fd() {
  return g_pipe[0];
}

int stop_signal() {
  return g_signal;
}

void exit_at(std::chrono::steady_clock::time_point deadline, int exit_code, const char* what) {
  g_deadline_code = exit_code;
  g_deadline_what = what;
  g_deadline = deadline.time_since_epoch().count();
}

}  // namespace tom::workers
