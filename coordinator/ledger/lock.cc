// LedgerLock: one coordinator per ledger, by flock() on LEDGER.lock. No SQLite.
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <utility>

#include "coordinator/ledger/ledger.h"
#include "sim/base/error.h"
#include "sim/base/files.h"

namespace tom::coord {

namespace {

// A bad --db (a folder that is not there, a path through a file, a place
// this user may not write), as opposed to a full or failing disk.
bool is_bad_place(int err) {
  return err == ENOENT || err == ENOTDIR || err == EISDIR || err == EACCES || err == EPERM ||
         err == EROFS || err == ENAMETOOLONG || err == ELOOP;
}

// Opens (creating) the lock file of `ledger_path`; throws InputError for a
// bad place, IoError otherwise.
int open_lock_file(const std::string& ledger_path, const std::string& lock_path) {
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd >= 0) return fd;
  if (is_bad_place(errno))
    throw InputError(ledger_path + ": cannot create the ledger there (" + lock_path + ": " +
                     std::strerror(errno) + ")");
  throw IoError(lock_path + ": cannot create the ledger lock: " + std::strerror(errno));
}

// The holder named in lock file `fd` ("unknown holder" if it is empty).
std::string holder_of(int fd) {
  char buf[512] = {};
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  std::string who = n > 0 ? std::string(buf, static_cast<size_t>(n)) : "unknown holder";
  while (!who.empty() && (who.back() == '\n' || who.back() == ' ')) who.pop_back();
  return who;
}

}  // namespace

std::string LedgerLock::this_holder() {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  return "host " + std::string(host) + " pid " + std::to_string(getpid());
}

std::shared_ptr<LedgerLock> LedgerLock::acquire(const std::string& ledger_path) {
  // This process's locks by the identity (device, inode) of their lock file:
  // every name of one ledger (relative or absolute, through a symlink, made
  // before or after the ledger file exists) finds the lock this process
  // already holds, where a second flock on a new descriptor would refuse it.
  // (A weakly_canonical key of a relative path changed once the file
  // appeared: 'run --db fresh.sqlite' refused itself, issue 28.)
  static std::mutex mu;
  static std::map<std::pair<dev_t, ino_t>, std::weak_ptr<LedgerLock>> held;
  std::lock_guard<std::mutex> g(mu);
  // A ledger path that cannot be looked up (a symlink loop) gets no lock file.
  if (const auto why = path_lookup_problem(ledger_path))
    throw InputError(ledger_path + ": cannot create the ledger there (" + *why + ")");
  const std::string lock_path = ledger_path + ".lock";
  const int fd = open_lock_file(ledger_path, lock_path);
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    throw IoError(lock_path + ": cannot stat the ledger lock: " + std::strerror(err));
  }
  const std::pair<dev_t, ino_t> key{st.st_dev, st.st_ino};
  if (auto l = held[key].lock()) {
    ::close(fd);  // this descriptor holds no lock: closing it releases nothing
    return l;
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const std::string who = holder_of(fd);
    ::close(fd);
    throw InputError(ledger_path + ": ledger in use by another coordinator (" + who + "; lock " +
                     lock_path + ")");
  }
  const std::string me = this_holder() + "\n";
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, me.data(), me.size(), 0) < 0) {
    // The lock itself is held; only the holder's name is missing.
  }
  std::shared_ptr<LedgerLock> l(new LedgerLock(fd));
  held[key] = l;
  return l;
}

LedgerLock::~LedgerLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock
}

}  // namespace tom::coord
