#include "workers/cli/progress.h"

#include <cstdio>

namespace tom::workers {

ProgressBar::ProgressBar(std::string label, bool enabled)
    : label_(std::move(label)),
      enabled_(enabled),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

void ProgressBar::update(long done, long total, const std::string& extra) {
  if (!enabled_ || total <= 0) return;
  const auto now = std::chrono::steady_clock::now();
  if (done < total && drawn_ && now - last_ < std::chrono::milliseconds(100)) return;
  last_ = now;
  drawn_ = true;
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(kWidth * done / total);
  const double secs = std::chrono::duration<double>(now - start_).count();
  const double eta =
      done > 0 ? secs * static_cast<double>(total - done) / static_cast<double>(done) : 0.0;
  std::fprintf(stderr, "\r%s [%.*s%*s] %ld/%ld %.0fs eta %.0fs %s", label_.c_str(), filled,
               "##############################", kWidth - filled, "", done, total, secs, eta,
               extra.c_str());
  std::fflush(stderr);
}

void ProgressBar::finish() {
  if (drawn_) std::fputc('\n', stderr);
  drawn_ = false;
}

}  // namespace tom::workers
