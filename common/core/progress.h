// Progress reporting: libraries call a callback and never print; tools draw a line.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>

namespace pw::core {

struct Progress {
  std::string stage;   // "reading", "writing nodes", ...
  uint64_t done = 0;   // items done in this stage
  uint64_t total = 0;  // 0 when unknown
  const char* unit = "points";
};

using ProgressFn = std::function<void(const Progress&)>;

// Draws "stage  42.0%  1.23 M points/s  ETA 12 s" on stderr at most twice a second, only when
// stderr is a terminal (or when forced). Finish() ends the line.
class ProgressLine {
 public:
  explicit ProgressLine(bool force = false);
  void operator()(const Progress& p);
  void Finish();
  ProgressFn fn() {
    return [this](const Progress& p) { (*this)(p); };
  }

 private:
  bool enabled_;
  bool drawn_ = false;
  std::string stage_;
  std::chrono::steady_clock::time_point stage_start_, last_;
};

}  // namespace pw::core
