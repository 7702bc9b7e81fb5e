// The one way tomsweep writes a file: atomically and durably. Every file the
// project writes (datasets, checkpoints, models, run and metrics JSON, outbox
// entries, cached and logged datasets, reports) goes through here, so a crash
// leaves either the old file or the whole new one, never a torn or empty one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace tom {

// Writes `size` bytes to `path` atomically: a temporary file beside it
// ("PATH.tmp<pid>-<n>", so concurrent writers never share one), write, fsync
// of the file, rename over `path`, fsync of the folder. On any failure the
// temporary file is removed and tom::IoError "cannot write 'PATH': REASON"
// (REASON the errno text, e.g. "No space left on device") is thrown; the old
// file, if any, is left as it was.
void write_file_atomically(const std::string& path, const void* data, size_t size);
void write_file_atomically(const std::string& path, const std::string& bytes);
void write_file_atomically(const std::string& path, const std::vector<uint8_t>& bytes);

// The same for writers that take a file name (LibTorch's
// OutputArchive::save_to): `write_to` creates and fills the temporary file
// whose path it is given; then fsync, rename and folder fsync as above. An
// exception from `write_to` passes through after the temporary file is
// removed.
void write_file_atomically_via(const std::string& path,
                               const std::function<void(const std::string& tmp)>& write_to);

// The same, but for a file that must not be replaced: the temporary file is
// linked to `path` instead of renamed over it. Returns false (the temporary
// file removed, nothing else touched) if `path` already exists; throws as
// above otherwise. For files opened by their readers the moment they appear
// (a new ledger): they see no file or the whole one.
bool create_file_atomically_via(const std::string& path,
                                const std::function<void(const std::string& tmp)>& write_to);

// write() of all `size` bytes to `fd`, retrying on EINTR and short writes;
// false with errno set on failure (for appends to an open file: the results
// log).
bool write_all(int fd, const void* data, size_t size);

// Removes what a killed write_file_atomically left in `dir` (and, if
// `recursive`, its subfolders): files named "NAME.tmp<pid>-<n>" whose pid is
// no live process on this host, or that are older than kStaleTemporary (the
// pid may since have been given to another process), and SQLite's companions
// of such a file ("...-<n>-wal", "-shm", "-journal"). If `name_prefix` is
// given, only files whose name starts with it are looked at. A live writer's
// temporary file is younger and its pid alive, so it is never touched. A
// folder shared by several hosts is not supported (a pid is only checked
// here). Returns the paths removed; a missing `dir` is no error; a file that
// cannot be removed is left (it is tried again at the next open).
// Thread-safe.
constexpr int64_t kStaleTemporarySeconds = 24 * 3600;
std::vector<std::string> remove_stale_temporaries(const std::string& dir, bool recursive = false,
                                                  const std::string& name_prefix = "");

namespace files_testing {
// Test only (crash tests): when set, called with the final path after the
// temporary file is written and fsynced and before the rename. Null in
// every release path: the cost there is one load and branch per write.
extern void (*before_rename)(const std::string& path);
}  // namespace files_testing

}  // namespace tom
