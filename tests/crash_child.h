// Crash tests of tom::write_file_atomically: the test runs one other test of
// the same program as a child process (fork + exec, so the child starts with
// no threads of the parent's), which pauses after a temporary file is written
// and fsynced and before it is renamed into place; the parent then kills it
// with SIGKILL, as a crash or a power cut would, and checks what is on disk.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "sim/base/files.h"

extern char** environ;

namespace tom::crash_test {

inline const char kFdEnv[] = "TOM_CRASH_TEST_FD";
inline const char kArgEnv[] = "TOM_CRASH_TEST_ARG";

// In the child: the argument the parent gave (a folder, say); empty when this
// process is not a crash child (the child test then skips itself).
inline std::string child_arg() {
  const char* v = std::getenv(kArgEnv);
  return v && std::getenv(kFdEnv) ? v : "";
}

// In the child: from now on, the atomic write of a file whose path ends in
// `suffix` tells the parent (one byte on the pipe) and waits to be killed
// just before its rename.
inline void pause_before_rename_of(const std::string& suffix) {
  static std::string wanted;
  wanted = suffix;
  files_testing::before_rename = [](const std::string& path) {
    if (path.size() < wanted.size() ||
        path.compare(path.size() - wanted.size(), wanted.size(), wanted) != 0)
      return;
    const int fd = std::atoi(std::getenv(kFdEnv));
    const char c = 'p';
    if (::write(fd, &c, 1) != 1) std::_Exit(3);
    for (;;) ::pause();
  };
}

// In the parent: runs the test `name` ("Suite.Test") of this program as a
// child with `arg`, its output going to `log`, waits (at most `seconds`) until
// it pauses before a rename, kills it with SIGKILL and reaps it. True if it
// paused and was killed; false if it ended first or took too long.
inline bool run_child_and_kill_before_rename(const std::string& name, const std::string& arg,
                                             const std::string& log, int seconds = 300) {
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) return false;
  // Everything the child needs is made before fork(): between fork and exec
  // it calls only async-signal-safe functions.
  const std::string exe = "/proc/self/exe", filter = "--gtest_filter=" + name;
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e) env.emplace_back(*e);
  env.push_back(std::string(kFdEnv) + "=" + std::to_string(p[1]));
  env.push_back(std::string(kArgEnv) + "=" + arg);
  std::vector<char*> envp;
  for (std::string& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);
  char* argv[] = {const_cast<char*>(exe.c_str()), const_cast<char*>(filter.c_str()), nullptr};
  const int out = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (out >= 0) {
      ::dup2(out, 1);
      ::dup2(out, 2);
    }
    ::fcntl(p[1], F_SETFD, 0);  // the write end survives exec
    ::execve(exe.c_str(), argv, envp.data());
    ::_exit(127);
  }
  ::close(p[1]);
  if (out >= 0) ::close(out);
  if (pid < 0) {
    ::close(p[0]);
    return false;
  }
  pollfd pfd{p[0], POLLIN, 0};
  char c = 0;
  const bool paused = ::poll(&pfd, 1, seconds * 1000) == 1 && ::read(p[0], &c, 1) == 1;
  ::close(p[0]);
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return paused && WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
}

}  // namespace tom::crash_test
