#include "sim/base/files.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>

#include "sim/base/error.h"

namespace tom {

namespace files_testing {
void (*before_rename)(const std::string& path) = nullptr;
}  // namespace files_testing

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& why) {
  throw IoError("cannot write '" + path + "': " + why);
}

// No dot after ".tmp": LibTorch names an archive's records after the file
// name up to its last dot, so "m.pt.tmp<pid>-<n>" holds the same bytes as a
// direct save to "m.pt.tmp" did.
std::string temp_path(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  return path + ".tmp" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

std::string folder_of(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

// fsync of the file at `tmp`; false with errno set on failure.
bool sync_file(const std::string& tmp) {
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  const int e = errno;
  ::close(fd);
  errno = e;
  return ok;
}

// fsync of `path`'s folder, so that the rename itself survives a crash.
void sync_folder(const std::string& path) {
  const int fd = ::open(folder_of(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) fail(path, std::string("cannot open its folder: ") + std::strerror(errno));
  // EINVAL: a file system that cannot sync folders (some network ones).
  const bool ok = ::fsync(fd) == 0 || errno == EINVAL;
  const int e = errno;
  ::close(fd);
  if (!ok) fail(path, std::string("cannot sync its folder: ") + std::strerror(e));
}

}  // namespace

bool write_all(int fd, const void* data, size_t size) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += n;
    size -= static_cast<size_t>(n);
  }
  return true;
}

namespace {

// The temporary file beside `path`, written by `write_to` and fsynced; on
// failure it is removed and the error thrown.
std::string write_temporary(const std::string& path,
                            const std::function<void(const std::string& tmp)>& write_to) {
  const std::string tmp = temp_path(path);
  try {
    write_to(tmp);
  } catch (...) {
    ::unlink(tmp.c_str());
    throw;
  }
  if (!sync_file(tmp)) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    fail(path, why);
  }
  if (files_testing::before_rename) files_testing::before_rename(path);
  return tmp;
}

}  // namespace

void write_file_atomically_via(const std::string& path,
                               const std::function<void(const std::string& tmp)>& write_to) {
  const std::string tmp = write_temporary(path, write_to);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    fail(path, why);
  }
  sync_folder(path);
}

bool create_file_atomically_via(const std::string& path,
                                const std::function<void(const std::string& tmp)>& write_to) {
  const std::string tmp = write_temporary(path, write_to);
  const bool linked = ::link(tmp.c_str(), path.c_str()) == 0;
  const int e = errno;
  ::unlink(tmp.c_str());
  if (!linked) {
    if (e == EEXIST) return false;
    fail(path, std::strerror(e));
  }
  sync_folder(path);
  return true;
}

void write_file_atomically(const std::string& path, const void* data, size_t size) {
  write_file_atomically_via(path, [&](const std::string& tmp) {
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0) fail(path, std::strerror(errno));
    const bool ok = write_all(fd, data, size);
    const int e = errno;
    // close() reports a deferred write error (NFS) as well.
    if (::close(fd) != 0 || !ok) fail(path, std::strerror(ok ? errno : e));
  });
}

namespace {

// The pid of a temporary file's name ("NAME.tmp<pid>-<n>"), or 0 if the name
// is not of that form.
pid_t temporary_pid(std::string name) {
  for (const char* companion : {"-wal", "-shm", "-journal"}) {
    const size_t n = std::strlen(companion);
    if (name.size() > n && name.compare(name.size() - n, n, companion) == 0) {
      name.resize(name.size() - n);
      break;
    }
  }
  const size_t at = name.rfind(".tmp");
  if (at == std::string::npos) return 0;
  const size_t dash = name.find('-', at + 4);
  if (dash == std::string::npos || dash == at + 4 || dash + 1 == name.size()) return 0;
  for (size_t i = at + 4; i < name.size(); ++i)
    if (i != dash && !std::isdigit(static_cast<unsigned char>(name[i]))) return 0;
  if (dash - (at + 4) > 9) return 0;  // past any pid
  return static_cast<pid_t>(std::stol(name.substr(at + 4, dash - at - 4)));
}

bool process_alive(pid_t pid) {
  return ::kill(pid, 0) == 0 || errno == EPERM;
}

}  // namespace

std::vector<std::string> remove_stale_temporaries(const std::string& dir, bool recursive,
                                                  const std::string& name_prefix) {
  namespace fs = std::filesystem;
  std::vector<std::string> removed;
  std::error_code ec;
  const auto now = fs::file_time_type::clock::now();
  auto visit = [&](const fs::directory_entry& e) {
    std::error_code fec;
    if (!e.is_regular_file(fec)) return;
    const std::string name = e.path().filename().string();
    if (name.compare(0, name_prefix.size(), name_prefix) != 0) return;
    const pid_t pid = temporary_pid(name);
    if (pid <= 0) return;
    const auto written = e.last_write_time(fec);
    const bool old = !fec && now - written > std::chrono::seconds(kStaleTemporarySeconds);
    if (process_alive(pid) && !old) return;
    if (fs::remove(e.path(), fec)) removed.push_back(e.path().string());
  };
  if (recursive) {
    for (fs::recursive_directory_iterator
             it(dir, fs::directory_options::skip_permission_denied, ec),
         end;
         !ec && it != end; it.increment(ec))
      visit(*it);
  } else {
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) visit(*it);
  }
  return removed;
}

void write_file_atomically(const std::string& path, const std::string& bytes) {
  write_file_atomically(path, bytes.data(), bytes.size());
}

void write_file_atomically(const std::string& path, const std::vector<uint8_t>& bytes) {
  write_file_atomically(path, bytes.data(), bytes.size());
}

}  // namespace tom
