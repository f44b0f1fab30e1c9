#include "soi/cut_cache.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

namespace pw::soi {
namespace {
constexpr int kTrackSamples = 8;
}  // namespace

CutCache::CutCache(const SoiReader& reader, const CutCacheOptions& options)
    : reader_(reader), options_(options) {
  const auto& nodes = reader_.index().nodes;
  image_.resize(nodes.size());
  cached_.assign(nodes.size(), 0);
  box_lo_.assign(nodes.size(), {1e300, 1e300, 1e300});
  box_hi_.assign(nodes.size(), {-1e300, -1e300, -1e300});
  // Leaves come first and parents after their children: one pass grows the boxes upwards.
  for (size_t i = 0; i < nodes.size(); ++i) {
    const auto& p = nodes[i].pose.position;
    for (int k = 0; k < 3; ++k) {
      box_lo_[i][k] = std::min(box_lo_[i][k], p[k]);
      box_hi_[i][k] = std::max(box_hi_[i][k], p[k]);
    }
    for (int c : nodes[i].tree.child)
      if (c >= 0)
        for (int k = 0; k < 3; ++k) {
          box_lo_[i][k] = std::min(box_lo_[i][k], box_lo_[size_t(c)][k]);
          box_hi_[i][k] = std::max(box_hi_[i][k], box_hi_[size_t(c)][k]);
        }
  }
}

core::Result<std::unique_ptr<CutCache>> CutCache::Create(const SoiReader& reader,
                                                         const CutCacheOptions& options) {
  std::unique_ptr<CutCache> c(new CutCache(reader, options));
  const int root = int(reader.index().header.root);
  PW_TRY(c->Load(root));
  return c;
}

CutCache::~CutCache() { Stop(); }

uint64_t CutCache::Cost(int node) const {
  const auto& n = reader_.index().nodes[size_t(node)];
  if (n.tree.kind == FrameKind::kReference) return 0;
  const auto& cam = reader_.index().header.camera;
  return uint64_t(cam.width) * uint64_t(cam.height) * 3;
}

core::Status CutCache::Load(int node) {
  // Only Update() (under update_mu_) and Create() change the cached set, so the parent and the
  // reference of `node` stay cached while it is read and decoded without mu_.
  const auto& n = reader_.index().nodes[size_t(node)].tree;
  std::shared_ptr<const Pixels8> img;
  uint64_t read = 0;
  if (n.kind == FrameKind::kReference) {
    std::lock_guard<std::mutex> lock(mu_);
    img = image_[size_t(n.parent)];  // the parent is cached (ancestor closure)
  } else {
    std::shared_ptr<const Pixels8> ref;
    if (n.kind == FrameKind::kPredicted) {
      std::lock_guard<std::mutex> lock(mu_);
      ref = image_[size_t(n.reference)];
    }
    PW_TRY_ASSIGN(auto bytes, reader_.ReadFrame(node));
    read = bytes.size();
    PW_TRY_ASSIGN(auto decoded, reader_.DecodeFrame(node, bytes, ref.get()));
    img = std::make_shared<const Pixels8>(std::move(decoded));
  }
  std::lock_guard<std::mutex> lock(mu_);
  image_[size_t(node)] = std::move(img);
  cached_[size_t(node)] = 1;
  bytes_ += Cost(node);
  ++stats_.fetched;
  if (n.kind != FrameKind::kReference) {
    ++stats_.frames_read;
    stats_.bytes_read += read;
  }
  return core::Ok();
}

void CutCache::Evict(int node) {
  image_[size_t(node)].reset();
  cached_[size_t(node)] = 0;
  bytes_ -= Cost(node);
  ++stats_.evicted;
}

double CutCache::Score(int node, const Observer& o) const {
  // d: the distance from the node's box to the eye's predicted track, from its position now to
  // p + v * lookahead (sampled), so the images around the eye now are kept while those ahead
  // come in. phi: the angle between the view direction and the box centre seen from the eye.
  const core::Vec3d& lo = box_lo_[size_t(node)];
  const core::Vec3d& hi = box_hi_[size_t(node)];
  const core::Vec3d step = o.velocity * (options_.lookahead / double(kTrackSamples));
  double d = 1e300;
  for (int i = 0; i <= kTrackSamples; ++i) {
    const core::Vec3d p = o.position + step * double(i);
    core::Vec3d q;
    for (int k = 0; k < 3; ++k) q[k] = std::clamp(p[k], lo[k], hi[k]);
    d = std::min(d, core::Norm(q - p));
  }
  const core::Vec3d to = (lo + hi) * 0.5 - o.position;
  const double nv = core::Norm(o.view), nt = core::Norm(to);
  const double cos_phi = (nv > 0 && nt > 1e-9) ? core::Dot(o.view, to) / (nv * nt) : 1.0;
  const double w = std::clamp(options_.view_weight, 0.0, 1.0);
  return std::exp(-d / options_.sigma) * ((1 - w) + w * (1 + cos_phi) / 2);
}

std::vector<int> CutCache::FetchList() const {
  std::vector<int> out;
  const auto& nodes = reader_.index().nodes;
  for (size_t i = 0; i < nodes.size(); ++i)
    if (cached_[i])
      for (int c : nodes[i].tree.child)
        if (c >= 0 && !cached_[size_t(c)]) out.push_back(c);
  return out;
}

std::vector<int> CutCache::EvictList() const {
  std::vector<int> out;
  const auto& nodes = reader_.index().nodes;
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (!cached_[i] || int(i) == int(reader_.index().header.root)) continue;
    bool child_cached = false;
    for (int c : nodes[i].tree.child) child_cached |= c >= 0 && cached_[size_t(c)];
    if (!child_cached) out.push_back(int(i));
  }
  return out;
}

int CutCache::PlanFetch(const Observer& o) {
  const auto& nodes = reader_.index().nodes;
  const std::vector<int> fetch = FetchList();
  if (fetch.empty()) return -1;
  std::vector<double> score(nodes.size(), 0);
  for (int f : fetch) score[size_t(f)] = Score(f, o);
  const int best = *std::max_element(fetch.begin(), fetch.end(), [&](int a, int b) {
    return score[size_t(a)] < score[size_t(b)];
  });
  const uint64_t need = Cost(best);
  while (bytes_ + need > options_.capacity_bytes) {
    int worst = -1;
    double worst_score = 0;
    for (int e : EvictList()) {
      if (e == nodes[size_t(best)].tree.parent) continue;
      const double s = Score(e, o);
      if (worst < 0 || s < worst_score) {
        worst = e;
        worst_score = s;
      }
    }
    if (worst < 0 || worst_score >= score[size_t(best)]) return -1;
    Evict(worst);
  }
  return best;
}

core::Status CutCache::Update() {
  std::lock_guard<std::mutex> updating(update_mu_);
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++stats_.updates;
  }
  for (int round = 0; round < options_.max_fetches_per_update; ++round) {
    if (abort_.load()) break;
    int best = -1;
    {
      std::lock_guard<std::mutex> lock(mu_);
      best = PlanFetch(observer_);  // the newest observer: it may have moved during a read
    }
    if (best < 0) break;
    PW_TRY(Load(best));
  }
  return core::Ok();
}

core::Status CutCache::Fill(int max_updates) {
  for (int i = 0; i < max_updates; ++i) {
    const uint64_t before = Stats().fetched;
    PW_TRY(Update());
    if (Stats().fetched == before) break;
  }
  return core::Ok();
}

void CutCache::SetObserver(const Observer& o) {
  std::lock_guard<std::mutex> lock(mu_);
  observer_ = o;
}

void CutCache::Start() {
  if (thread_.joinable()) return;
  stop_ = false;
  thread_ = std::thread([this] {
    const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(1.0 / std::max(1.0, options_.rate_hz)));
    std::unique_lock<std::mutex> lock(mu_);
    while (!stop_) {
      const auto next = std::chrono::steady_clock::now() + period;
      lock.unlock();
      core::Status s = Update();
      lock.lock();
      if (!s) {
        thread_status_ = std::move(s);
        break;  // a bad record: keep what is cached
      }
      cv_.wait_until(lock, next, [this] { return stop_; });
    }
  });
}

void CutCache::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  abort_ = true;  // a running update stops after its current fetch
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  abort_ = false;
}

core::Status CutCache::ThreadStatus() const {
  std::lock_guard<std::mutex> lock(mu_);
  return thread_status_;
}

std::vector<CutEntry> CutCache::Cut() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<CutEntry> out;
  const auto& nodes = reader_.index().nodes;
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (!cached_[i]) continue;
    bool child_cached = false;
    for (int c : nodes[i].tree.child) child_cached |= c >= 0 && cached_[size_t(c)];
    if (!child_cached) out.push_back({int(i), nodes[i].pose, image_[i]});
  }
  return out;
}

CutStats CutCache::Stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  CutStats s = stats_;
  s.bytes = bytes_;
  s.cached = uint64_t(std::count(cached_.begin(), cached_.end(), uint8_t(1)));
  return s;
}

core::Status CutCache::CheckInvariants() const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto& nodes = reader_.index().nodes;
  uint64_t bytes = 0;
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (!cached_[i]) continue;
    const int p = nodes[i].tree.parent;
    if (p >= 0 && !cached_[size_t(p)])
      return core::Fail("cut cache: node ", std::to_string(i), " is cached but its parent is not");
    if (!image_[i]) return core::Fail("cut cache: node ", std::to_string(i), " has no image");
    bytes += Cost(int(i));
  }
  if (!cached_[reader_.index().header.root]) return core::Fail("cut cache: the root is not cached");
  if (bytes != bytes_) return core::Fail("cut cache: byte count drifted");
  if (bytes > options_.capacity_bytes && bytes > Cost(int(reader_.index().header.root)))
    return core::Fail("cut cache: ", std::to_string(bytes), " bytes over the capacity");
  for (int f : FetchList()) {
    if (cached_[size_t(f)] || !cached_[size_t(nodes[size_t(f)].tree.parent)])
      return core::Fail("cut cache: fetch list holds node ", std::to_string(f));
  }
  // fetch = children(cached) \ cached: every uncached node with a cached parent is listed.
  const auto fetch = FetchList();
  for (size_t i = 0; i < nodes.size(); ++i) {
    const int p = nodes[i].tree.parent;
    if (!cached_[i] && p >= 0 && cached_[size_t(p)] &&
        std::find(fetch.begin(), fetch.end(), int(i)) == fetch.end())
      return core::Fail("cut cache: node ", std::to_string(i), " is missing from the fetch list");
  }
  for (int e : EvictList())
    for (int c : nodes[size_t(e)].tree.child)
      if (c >= 0 && cached_[size_t(c)])
        return core::Fail("cut cache: evict list holds node ", std::to_string(e),
                          " with a cached child");
  return core::Ok();
}

double CutCache::QualityRatio(double x, double y) const {
  // The 3 nearest cut images against the 3 nearest of all images: cut viewpoints are a subset
  // of the leaves' viewpoints, so the ratio is >= 1, and 1 when the cut is the leaves.
  const auto cut = Cut();
  const auto& nodes = reader_.index().nodes;
  auto mean3 = [&](std::vector<double> d) {
    const size_t k = std::min<size_t>(3, d.size());
    std::partial_sort(d.begin(), d.begin() + long(k), d.end());
    double s = 0;
    for (size_t i = 0; i < k; ++i) s += d[i];
    return k ? s / double(k) : 0.0;
  };
  std::vector<double> dc, da;
  for (const auto& e : cut) dc.push_back(std::hypot(e.pose.position.x - x, e.pose.position.y - y));
  for (const auto& n : nodes)
    if (n.tree.leaf()) da.push_back(std::hypot(n.pose.position.x - x, n.pose.position.y - y));
  const double all = mean3(da);
  return all > 0 ? mean3(dc) / all : 1.0;
}

}  // namespace pw::soi
