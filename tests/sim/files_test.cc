// tom::write_file_atomically: bytes in place, no temporary file left, the
// old file kept and an IoError naming the path and the errno text on failure.
#include "sim/base/files.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/base/error.h"
#include "tests/support/files.h"

namespace tom {
namespace {

namespace fs = std::filesystem;

// A fresh, empty folder per test.
std::string folder(const std::string& name) {
  return test::fresh_dir("files_" + name);
}

using test::slurp;

// The names in `dir`, to see that no temporary file is left.
std::vector<std::string> names(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

// Expects `write` to fail with the IoError "cannot write 'PATH': REASON".
void expect_io_error(const std::function<void()>& write, const std::string& path,
                     const std::string& reason) {
  try {
    write();
    ADD_FAILURE() << "no IoError for " << path;
  } catch (const IoError& e) {
    EXPECT_EQ(std::string(e.what()), "cannot write '" + path + "': " + reason);
  }
}

TEST(Files, WritesTheBytesAndReplacesTheOldFileLeavingNoTemporaryFile) {
  const std::string dir = folder("replace"), path = dir + "/a.json";
  write_file_atomically(path, std::string("old"));
  EXPECT_EQ(slurp(path), "old");
  const std::vector<uint8_t> bytes = {0, 1, 2, 255, '\n'};
  write_file_atomically(path, bytes);
  EXPECT_EQ(slurp(path), std::string("\0\1\2\xff\n", 5));
  write_file_atomically(path, "", 0);
  EXPECT_EQ(slurp(path), "");
  EXPECT_EQ(names(dir), std::vector<std::string>{"a.json"});
}

TEST(Files, AFileInTheWorkingFolderHasNoFolderInItsPath) {
  const std::string dir = folder("cwd");
  const fs::path was = fs::current_path();
  fs::current_path(dir);
  write_file_atomically("here.txt", std::string("x"));
  fs::current_path(was);
  EXPECT_EQ(slurp(dir + "/here.txt"), "x");
}

TEST(Files, AMissingFolderIsAnIoErrorNamingThePathAndTheReason) {
  const std::string path = folder("missing") + "/no/such/a.json";
  expect_io_error([&] { write_file_atomically(path, std::string("x")); }, path,
                  std::strerror(ENOENT));
}

TEST(Files, AFailedRenameKeepsWhatWasThereAndRemovesTheTemporaryFile) {
  const std::string dir = folder("rename");
  fs::create_directories(dir + "/a.json/inside");  // a folder, not empty, where the file goes
  expect_io_error([&] { write_file_atomically(dir + "/a.json", std::string("x")); },
                  dir + "/a.json", std::strerror(EISDIR));
  EXPECT_TRUE(fs::is_directory(dir + "/a.json/inside"));
  EXPECT_EQ(names(dir), std::vector<std::string>{"a.json"});
}

TEST(Files, AWriteThatRunsOutOfRoomKeepsTheOldFileAndRemovesTheTemporaryFile) {
  // A file size limit fails write() as a full disk does (EFBIG, not ENOSPC,
  // but the same path through the code).
  const std::string dir = folder("full"), path = dir + "/d.tsds";
  write_file_atomically(path, std::string("old"));
  rlimit was{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &was), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = was;
  small.rlim_cur = 1024;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  expect_io_error([&] { write_file_atomically(path, std::string(4096, 'n')); }, path,
                  std::strerror(EFBIG));
  ::setrlimit(RLIMIT_FSIZE, &was);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_EQ(slurp(path), "old");
  EXPECT_EQ(names(dir), std::vector<std::string>{"d.tsds"});
}

TEST(Files, AWriterThatTakesAFileNameWritesTheTemporaryFile) {
  const std::string dir = folder("via"), path = dir + "/m.pt";
  std::string given;
  write_file_atomically_via(path, [&](const std::string& tmp) {
    given = tmp;
    std::ofstream(tmp, std::ios::binary) << "model";
  });
  EXPECT_EQ(slurp(path), "model");
  EXPECT_EQ(given.rfind(path + ".tmp", 0), 0u) << given;
  // No dot after ".tmp": LibTorch names an archive's records by the file
  // name up to its last dot, so they stay "m.pt/...".
  EXPECT_EQ(given.find('.', path.size() + 1), std::string::npos) << given;
  EXPECT_EQ(names(dir), std::vector<std::string>{"m.pt"});
}

TEST(Files, AWriterThatThrowsLeavesTheOldFileAndNoTemporaryFile) {
  const std::string dir = folder("via_throws"), path = dir + "/m.pt";
  write_file_atomically(path, std::string("old"));
  EXPECT_THROW(write_file_atomically_via(path,
                                         [&](const std::string& tmp) {
                                           std::ofstream(tmp) << "half";
                                           throw std::logic_error("broken");
                                         }),
               std::logic_error);
  EXPECT_EQ(slurp(path), "old");
  EXPECT_EQ(names(dir), std::vector<std::string>{"m.pt"});
}

TEST(Files, AWriterThatWritesNothingIsAnIoError) {
  const std::string dir = folder("via_nothing"), path = dir + "/m.pt";
  expect_io_error([&] { write_file_atomically_via(path, [](const std::string&) {}); }, path,
                  std::strerror(ENOENT));
  EXPECT_TRUE(names(dir).empty());
}

// A pid no process has: a child that has exited and been reaped.
pid_t dead_pid() {
  const pid_t pid = ::fork();
  if (pid == 0) ::_exit(0);
  ::waitpid(pid, nullptr, 0);
  return pid;
}

TEST(Files, LeftoversOfKilledWritesAreRemovedAndALiveWritersTemporaryFileIsKept) {
  const std::string dir = folder("stale");
  const std::string dead = std::to_string(dead_pid()), live = std::to_string(::getpid());
  auto touch = [&](const std::string& name) {
    std::ofstream(dir + "/" + name) << "x";
    return dir + "/" + name;
  };
  touch("a.tsds.tmp" + dead + "-0");                        // its writer was killed
  touch("b.tsds.tmp" + live + "-3");                        // a live writer's, being written
  const std::string old = touch("c.pt.tmp" + live + "-4");  // a live pid, but two days old
  fs::last_write_time(old, fs::file_time_type::clock::now() - std::chrono::hours(48));
  for (const char* other : {"notes.tmp", "x.tmpabc-1", "y.tmp12", "z.tmp-1", "d.tsds"})
    touch(other);
  fs::create_directories(dir + "/sub");
  touch("sub/e.tsds.tmp" + dead + "-1");

  std::vector<std::string> removed = remove_stale_temporaries(dir);
  std::sort(removed.begin(), removed.end());
  EXPECT_EQ(removed, (std::vector<std::string>{dir + "/a.tsds.tmp" + dead + "-0", old}));
  EXPECT_EQ(names(dir), (std::vector<std::string>{"b.tsds.tmp" + live + "-3", "d.tsds", "notes.tmp",
                                                  "sub", "x.tmpabc-1", "y.tmp12", "z.tmp-1"}));
  // Not recursive unless asked; then the subfolder's leftover goes too.
  EXPECT_TRUE(fs::exists(dir + "/sub/e.tsds.tmp" + dead + "-1"));
  EXPECT_EQ(remove_stale_temporaries(dir, true),
            std::vector<std::string>{dir + "/sub/e.tsds.tmp" + dead + "-1"});
  EXPECT_TRUE(remove_stale_temporaries(dir + "/missing", true).empty());
}

TEST(Files, ACreatedFileAppearsWholeAndNeverReplacesOneThatIsThere) {
  const std::string dir = folder("create");
  const std::string path = dir + "/new.db";
  bool absent_before_link = false;
  EXPECT_TRUE(create_file_atomically_via(path, [&](const std::string& tmp) {
    std::ofstream(tmp) << "whole";
    absent_before_link = !fs::exists(path);
  }));
  EXPECT_TRUE(absent_before_link);
  EXPECT_EQ(slurp(path), "whole");
  EXPECT_FALSE(create_file_atomically_via(
      path, [&](const std::string& tmp) { std::ofstream(tmp) << "second"; }));
  EXPECT_EQ(slurp(path), "whole");
  EXPECT_EQ(names(dir), std::vector<std::string>{"new.db"});
}

TEST(Files, SqliteCompanionsOfAKilledWriteGoAndAPrefixLimitsWhatIsLookedAt) {
  const std::string dir = folder("companions");
  const std::string dead = std::to_string(dead_pid());
  for (const std::string& name : std::vector<std::string>{
           "l.sqlite.tmp" + dead + "-0", "l.sqlite.tmp" + dead + "-0-wal",
           "l.sqlite.tmp" + dead + "-0-shm", "m.pt.tmp" + dead + "-1", "l.sqlite-wal"})
    std::ofstream(dir + "/" + name) << "x";
  std::vector<std::string> removed = remove_stale_temporaries(dir, false, "l.sqlite.tmp");
  EXPECT_EQ(removed.size(), 3u);
  EXPECT_EQ(names(dir), (std::vector<std::string>{"l.sqlite-wal", "m.pt.tmp" + dead + "-1"}));
}

}  // namespace
}  // namespace tom
