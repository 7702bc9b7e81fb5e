// Files for tests: read one whole, and scratch folders that no other test
// (or another run of the same test, side by side under ctest) shares.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace tom::test {

// The whole content of the file at `path`, bytes as they are ("" if it cannot
// be read: the caller's EXPECT then shows what was missing).
inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A path under the test temp dir named after `name` and this process, with
// nothing at it (anything a previous run left is removed). For code under
// test that must create the folder itself. Not thread-safe for one `name`.
inline std::string scratch_path(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(testing::TempDir()) /
                                  ("tomsweep_" + name + "_" + std::to_string(getpid()));
  std::filesystem::remove_all(p);
  return p.string();
}

// scratch_path(name), created empty.
inline std::string fresh_dir(const std::string& name) {
  const std::string p = scratch_path(name);
  std::filesystem::create_directories(p);
  return p;
}

// The current test's name ("Suite.Name"), for a fixture's scratch folder.
inline std::string current_test_name() {
  const auto* info = testing::UnitTest::GetInstance()->current_test_info();
  std::string n = std::string(info->test_suite_name()) + "." + info->name();
  for (char& c : n)
    if (c == '/') c = '_';  // parameterized tests: "Suite/Param.Name/0"
  return n;
}

}  // namespace tom::test
