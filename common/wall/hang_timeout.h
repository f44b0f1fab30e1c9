// How long a wall rank may wait for the others before the job is ended: relative to how long
// frames take, so that a wall that is slow by nature is not mistaken for a dead one.
#pragma once

#include <cstddef>
#include <deque>

namespace pw::wall {

class HangTimeout {
 public:
  // seconds() = max(min_s, factor x median of the last `window` frames' slowest tile times).
  HangTimeout(double min_s, double factor, size_t window = 31);
  // Adds one frame's slowest tile time in milliseconds (non-finite or negative values are ignored).
  void AddFrame(double slowest_tile_ms);
  double seconds() const;
  double median_ms() const;  // 0 before the first frame
  size_t frames() const { return recent_.size(); }

 private:
  double min_s_, factor_;
  size_t window_;
  std::deque<double> recent_;
};

}  // namespace pw::wall
