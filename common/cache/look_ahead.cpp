#include "cache/look_ahead.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace pw::cache {

std::vector<core::View> PredictViews(const std::vector<ViewSample>& history,
                                     const LookAheadOptions& opt) {
  std::vector<core::View> out;
  if (history.empty() || opt.frames <= 0) return out;
  const ViewSample& b = history.back();
  if (history.size() < 2 || !(b.time_s > history[history.size() - 2].time_s)) {
    out.push_back(b.view);
    return out;
  }
  const ViewSample& a = history[history.size() - 2];
  const double dt = b.time_s - a.time_s;
  const core::Vec3d vel = (b.view.position - a.view.position) / dt;
  // Rotation from a to b: dq = qb * conj(qa), as an axis and an angle per second.
  core::Quat qa = core::Normalized(a.view.orientation), qb = core::Normalized(b.view.orientation);
  core::Quat dq = core::Multiply(qb, {qa.w, -qa.x, -qa.y, -qa.z});
  if (dq.w < 0) dq = {-dq.w, -dq.x, -dq.y, -dq.z};
  double s = std::sqrt(dq.x * dq.x + dq.y * dq.y + dq.z * dq.z);
  double angle = 2 * std::atan2(s, dq.w);
  core::Vec3d axis = s > 1e-12 ? core::Vec3d{dq.x / s, dq.y / s, dq.z / s} : core::Vec3d{0, 0, 1};
  double omega = angle / dt;
  for (int k = 1; k <= opt.frames; ++k) {
    double t = std::min(k * opt.frame_dt, opt.max_extrapolation_s);
    core::View v = b.view;
    v.position = b.view.position + vel * t;
    v.orientation = core::Normalized(core::Multiply(core::FromAxisAngle(axis, omega * t), qb));
    out.push_back(v);
  }
  return out;
}

LookAhead::LookAhead(NodeCache& cache, NodesFn nodes_for, const LookAheadOptions& opt)
    : cache_(cache), nodes_for_(std::move(nodes_for)), opt_(opt), thread_([this] { Loop(); }) {}

LookAhead::~LookAhead() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void LookAhead::Update(const core::View& view, double time_s) {
  {
    std::lock_guard<std::mutex> lk(mu_);
    history_.push_back({view, time_s});
    if (history_.size() > 4) history_.erase(history_.begin());
    ++updates_;
  }
  cv_.notify_all();
}

uint64_t LookAhead::predictions() const {
  std::lock_guard<std::mutex> lk(mu_);
  return predictions_;
}

void LookAhead::Sync() {
  std::unique_lock<std::mutex> lk(mu_);
  cv_.wait(lk, [&] { return stop_ || processed_ == updates_; });
}

void LookAhead::Loop() {
  std::unique_lock<std::mutex> lk(mu_);
  for (;;) {
    cv_.wait(lk, [&] { return stop_ || processed_ != updates_; });
    if (stop_) return;
    uint64_t seen = updates_;
    std::vector<ViewSample> hist = history_;
    lk.unlock();
    std::vector<core::View> views = PredictViews(hist, opt_);
    std::vector<NodeRequest> nodes;
    std::unordered_map<int32_t, size_t> have;  // node -> its place in `nodes`
    for (const core::View& v : views)
      for (const NodeRequest& r : nodes_for_(v)) {
        auto [it, fresh] = have.emplace(r.node, nodes.size());
        if (fresh)
          nodes.push_back(r);
        else
          nodes[it->second].points = std::max(nodes[it->second].points, r.points);
      }
    cache_.SetPrefetch(std::span<const NodeRequest>(nodes));
    lk.lock();
    predictions_ += views.size();
    processed_ = seen;
    cv_.notify_all();
  }
}

}  // namespace pw::cache
