// What the event loops share (the nodes, `monitor`, `topics`): which
// conditions of a WaitSet pass fired, and the once-a-period step of a loop
// that otherwise waits on events. Header only; not thread-safe (each object
// belongs to one loop).
#pragma once

#include <algorithm>
#include <chrono>
#include <utility>
#include <vector>

#include "workers/dds/dds.h"

namespace tom::workers {

// The tokens one dds::WaitSet::wait returned.
class Fired {
 public:
  explicit Fired(std::vector<dds::WaitSet::Token> tokens) : tokens_(std::move(tokens)) {}
  bool operator()(dds::WaitSet::Token t) const {
    return std::find(tokens_.begin(), tokens_.end(), t) != tokens_.end();
  }

 private:
  std::vector<dds::WaitSet::Token> tokens_;
};

// The once-a-period step: the coordinator's ledger check and counts, the
// monitor's redraw, the topics view's reprint.
class Ticker {
 public:
  using Clock = std::chrono::steady_clock;

  explicit Ticker(Clock::duration period) : period_(period) {}

  // True on the first call and then once a period has passed since the last
  // true; a true restarts the period at `now`.
  bool due(Clock::time_point now = Clock::now()) {
    if (started_ && now - last_ < period_) return false;
    started_ = true;
    last_ = now;
    return true;
  }

 private:
  Clock::duration period_;
  Clock::time_point last_{};
  bool started_ = false;
};

}  // namespace tom::workers
