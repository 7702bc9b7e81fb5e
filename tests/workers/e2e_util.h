// Helpers for end-to-end tests: start real tomsweep processes, wait with
// timeouts, read the ledger. Every wait is bounded; no test can hang.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/eventually.h"
#include "tests/support/files.h"

namespace tom::e2e {

inline const std::string kTomsweep = std::string(TOM_BINARY_DIR) + "/workers/tomsweep";
inline const std::string kTiny = std::string(TOM_SOURCE_DIR) + "/tests/data/tiny.toml";

using tom::test::slurp;

// A child process running tomsweep with `args`, output appended to `log`.
// Killed with SIGKILL on destruction if still running.
class Process {
 public:
  Process(const std::vector<std::string>& args, const std::string& log) : log_(log) {
    pid_ = fork();
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      std::FILE* f = std::freopen(log.c_str(), "a", stdout);
      if (f) dup2(fileno(stdout), STDERR_FILENO);
      std::vector<char*> argv{const_cast<char*>(kTomsweep.c_str())};
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(kTomsweep.c_str(), argv.data());
      _exit(127);
    }
  }
  ~Process() { kill9(); }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  pid_t pid() const { return pid_; }
  void kill9() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      waitpid(pid_, &status_, 0);
      exited_ = true;
    }
  }
  void terminate() {
    if (pid_ > 0 && !exited_) ::kill(pid_, SIGTERM);
  }
  // Waits up to `seconds` for the process to exit; returns its exit code, or
  // -1 on timeout (the process is left running), -2 if killed by a signal.
  int wait(double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (!exited_) {
      const pid_t r = waitpid(pid_, &status_, WNOHANG);
      if (r == pid_) {
        exited_ = true;
        break;
      }
      if (std::chrono::steady_clock::now() > end) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return WIFEXITED(status_) ? WEXITSTATUS(status_) : -2;
  }
  std::string log() const { return slurp(log_); }

 private:
  std::string log_;
  pid_t pid_ = -1;
  int status_ = 0;
  bool exited_ = false;
};

// Runs a shell command; returns its exit status (-1 if it did not exit) and
// puts its stdout+stderr in *out.
inline int sh(const std::string& cmd, std::string* out = nullptr) {
  std::FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  std::string text;
  std::array<char, 512> buf{};
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) text.append(buf.data(), n);
  const int st = pclose(p);
  if (out) *out = text;
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

// Arguments of a one-slot `tomsweep worker` on loopback DDS domain `domain`
// with its dataset cache in `cache`.
inline std::vector<std::string> worker_args(const std::string& domain, const std::string& cache) {
  return {"worker", "--domain", domain, "--dds-config", "local", "--slots", "1", "--cache", cache};
}

// `tomsweep coordinator` of `campaign` on ledger `db`, loopback DDS domain
// `domain`, with a lease of `lease` seconds (the command's default is 30) and
// the options `more` (e.g. --secure DIR).
inline std::vector<std::string> coordinator_args(const std::string& db, const std::string& domain,
                                                 const std::string& campaign = kTiny,
                                                 const std::string& lease = "8",
                                                 const std::vector<std::string>& more = {}) {
  std::vector<std::string> args{"coordinator", campaign,       "--db",  db,        "--domain",
                                domain,        "--dds-config", "local", "--lease", lease};
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

// A fresh folder under the test temp dir (tests/support/files.h).
inline std::string fresh_dir(const std::string& name) {
  return tom::test::fresh_dir("e2e_" + name);
}

// `first`, then `prefix` + key + "=" + value for every setting: the
// environment a SelfChild reads its role and settings from.
inline std::vector<std::string> prefixed_env(const std::string& prefix,
                                             const std::map<std::string, std::string>& settings,
                                             std::vector<std::string> first = {}) {
  std::vector<std::string> env = std::move(first);
  for (const auto& [k, v] : settings) env.push_back(prefix + k + "=" + v);
  return env;
}

// This test binary re-executed with `vars` added to the environment (and
// every inherited variable starting with `drop_prefix` removed) and
// GoogleTest filtered to nothing, so a hook that runs before main plays the
// child's role and exits. A fresh exec, not a bare fork: LibTorch and OpenMP
// run threads in this binary. Its stdout goes to output(); its stderr is
// appended to `stderr_path` ("" keeps the parent's). SIGKILLed and reaped on
// destruction. Not thread-safe.
class SelfChild {
 public:
  SelfChild(const std::vector<std::string>& vars, const std::string& drop_prefix,
            const std::string& stderr_path = "") {
    // Everything exec needs is prepared before fork.
    std::vector<std::string> env = vars;
    for (char** e = environ; *e; ++e)
      if (std::strncmp(*e, drop_prefix.c_str(), drop_prefix.size()) != 0) env.emplace_back(*e);
    std::vector<char*> envp;
    for (auto& e : env) envp.push_back(e.data());
    envp.push_back(nullptr);
    std::string exe = "/proc/self/exe", filter = "--gtest_filter=-*";
    char* argv[] = {exe.data(), filter.data(), nullptr};
    int fds[2];
    if (pipe(fds) != 0) throw std::runtime_error("pipe failed");
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fds[1], STDOUT_FILENO);
      if (!stderr_path.empty()) {
        const int err = open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (err >= 0) dup2(err, STDERR_FILENO);
      }
      execve(exe.c_str(), argv, envp.data());
      _exit(127);
    }
    close(fds[1]);
    fd_ = fds[0];
  }
  ~SelfChild() {
    if (pid_ > 0 && !reaped_) {
      ::kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (fd_ >= 0) close(fd_);
  }
  SelfChild(const SelfChild&) = delete;
  SelfChild& operator=(const SelfChild&) = delete;

  // Waits up to `seconds` for exit; returns the exit code, -1 on timeout
  // (the child keeps running), -2 if a signal ended it.
  int wait(double seconds) {
    int st = 0;
    if (!eventually(seconds, [&] { return waitpid(pid_, &st, WNOHANG) == pid_; })) return -1;
    reaped_ = true;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -2;
  }
  // Everything the child printed on stdout (call after wait()).
  std::string output() {
    std::string s;
    std::array<char, 256> b{};
    ssize_t n;
    while ((n = read(fd_, b.data(), b.size())) > 0) s.append(b.data(), static_cast<size_t>(n));
    return s;
  }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  bool reaped_ = false;
};

}  // namespace tom::e2e
