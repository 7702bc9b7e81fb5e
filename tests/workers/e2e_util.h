// Helpers for end-to-end tests: start real tomsweep processes, wait with
// timeouts, read the ledger. Every wait is bounded; no test can hang.
#pragma once

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace tom::e2e {

inline const std::string kTomsweep = std::string(TOM_BINARY_DIR) + "/workers/tomsweep";
inline const std::string kTiny = std::string(TOM_SOURCE_DIR) + "/tests/data/tiny.toml";

// The whole content of a file ("" if it cannot be read).
inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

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

// Polls `cond` every 100 ms for up to `seconds`; true once it holds.
inline bool eventually(double seconds, const std::function<bool()>& cond) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return cond();
}

// A fresh folder under the test temp dir.
inline std::string fresh_dir(const std::string& name) {
  const std::string d =
      std::string(testing::TempDir()) + "/tomsweep_e2e_" + name + "_" + std::to_string(getpid());
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

}  // namespace tom::e2e
