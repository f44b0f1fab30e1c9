#include "core/progress.h"

#include <unistd.h>

#include <cstdio>

namespace pw::core {

ProgressLine::ProgressLine(bool force) : enabled_(force || isatty(STDERR_FILENO)) {}

void ProgressLine::operator()(const Progress& p) {
  if (!enabled_) return;
  auto now = std::chrono::steady_clock::now();
  if (p.stage != stage_) {
    if (drawn_) std::fputc('\n', stderr);
    stage_ = p.stage;
    stage_start_ = now;
    last_ = {};
  }
  if (now - last_ < std::chrono::milliseconds(500) && !(p.total && p.done == p.total)) return;
  last_ = now;
  double secs = std::chrono::duration<double>(now - stage_start_).count();
  double rate = secs > 0 ? p.done / secs : 0;
  if (p.total) {
    double frac = double(p.done) / double(p.total);
    double eta = (rate > 0) ? (p.total - p.done) / rate : 0;
    std::fprintf(stderr, "\r%-16s %5.1f%%  %8.2f M %s/s  ETA %4.0f s   ", p.stage.c_str(),
                 100.0 * frac, rate / 1e6, p.unit, eta);
  } else {
    std::fprintf(stderr, "\r%-16s %12llu %s  %8.2f M %s/s   ", p.stage.c_str(),
                 static_cast<unsigned long long>(p.done), p.unit, rate / 1e6, p.unit);
  }
  drawn_ = true;
}

void ProgressLine::Finish() {
  if (enabled_ && drawn_) std::fputc('\n', stderr);
  drawn_ = false;
}

}  // namespace pw::core
