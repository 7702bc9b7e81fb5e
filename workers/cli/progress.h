// A one-line progress bar on stderr, drawn only when stderr is a terminal.
#pragma once

#include <chrono>
#include <string>

namespace tom::workers {

// Not thread-safe: call update() from one thread at a time.
class ProgressBar {
 public:
  ProgressBar(std::string label, bool enabled);
  // Redraws at most ~10 times a second, and always on the last item.
  void update(long done, long total, const std::string& extra = "");
  // Ends the line if anything was drawn.
  void finish();

 private:
  std::string label_;
  bool enabled_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace tom::workers
