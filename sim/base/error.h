// Error types shared by every tomsweep library (sim is the bottom one, so the
// header lives here; the types are in tom:: because every library uses them).
#pragma once

#include <stdexcept>
#include <string>

namespace tom {

// Bad input from a user: a setting out of range, a missing or corrupt file, an
// unknown name. The message says what and where. The CLI maps it to exit 2.
// Exceptions rather than status values because they are caught once, in main,
// as in the cyclonedds-cxx examples; nothing below main needs to inspect them.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

// A failure of the machine rather than of the input: a file or directory that
// cannot be written (full disk, lost permission). The CLI maps it to exit 1,
// like any other runtime failure, so a full disk is not reported as bad input.
class IoError : public std::runtime_error {
 public:
  explicit IoError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace tom
