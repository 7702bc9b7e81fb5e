// Polling with a real deadline, for tests that wait on another process.
#pragma once

#include <chrono>
#include <functional>
#include <thread>

namespace tom::e2e {

// Calls `cond` every 100 ms until it returns true (true) or `seconds` have
// passed (then one last call decides).
inline bool eventually(double seconds, const std::function<bool()>& cond) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return cond();
}

}  // namespace tom::e2e
