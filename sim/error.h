// Error types shared by every tomsweep library.
#pragma once

#include <stdexcept>
#include <string>

namespace tom::sim {

// Bad input from a user: a setting out of range, a missing or corrupt file, an
// unknown name. The message says what and where. The CLI maps it to exit 2;
// anything else that escapes is a runtime failure (exit 1). Exceptions rather
// than status values because they are caught once, in main, as in the
// cyclonedds-cxx examples; nothing below main needs to inspect them.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace tom::sim
