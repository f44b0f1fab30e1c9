// The look-ahead thread of paper 000 section 6: from the viewer's recent views it predicts where
// the eye will be in the next frames (constant linear and angular velocity), asks `nodes_for` for
// the nodes each predicted view needs, and hands them to the cache as prefetches, the nearest
// future first.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "cache/node_cache.h"
#include "core/camera.h"

namespace pw::cache {

struct ViewSample {
  core::View view;
  double time_s = 0;
};

struct LookAheadOptions {
  int frames = 8;              // predicted views
  double frame_dt = 1.0 / 30;  // seconds between predicted views
  double max_extrapolation_s = 2.0;
};

// Views at t_last + k * dt, k = 1..frames, extrapolated from the last two samples (with fewer
// than two samples, or no time between them, the last view itself).
std::vector<core::View> PredictViews(const std::vector<ViewSample>& history,
                                     const LookAheadOptions& opt);

class LookAhead {
 public:
  // Called on the look-ahead thread only: the nodes a view needs (and how many of their
  // points), most important first.
  using NodesFn = std::function<std::vector<NodeRequest>(const core::View&)>;
  LookAhead(NodeCache& cache, NodesFn nodes_for, const LookAheadOptions& opt);
  ~LookAhead();
  LookAhead(const LookAhead&) = delete;
  LookAhead& operator=(const LookAhead&) = delete;

  // Render thread: the view just drawn. The thread works on the newest sample only.
  void Update(const core::View& view, double time_s);
  uint64_t predictions() const;  // views predicted so far
  // Waits until the latest Update has been processed (tests).
  void Sync();

 private:
  void Loop();
  NodeCache& cache_;
  NodesFn nodes_for_;
  LookAheadOptions opt_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<ViewSample> history_;
  uint64_t updates_ = 0, processed_ = 0, predictions_ = 0;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace pw::cache
