#include "soi/lru_baseline.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

namespace pw::soi {

LruBaseline::LruBaseline(const SoiReader& reader, const LruOptions& options)
    : reader_(reader), options_(options) {
  const auto& cam = reader_.index().header.camera;
  image_bytes_ = uint64_t(cam.width) * uint64_t(cam.height) * 3;
  const auto& nodes = reader_.index().nodes;
  for (size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].tree.leaf()) {
      leaves_.push_back(int(i));
      owner_.push_back(reader_.Owner(int(i)));
    }
}

core::Result<std::unique_ptr<LruBaseline>> LruBaseline::Create(const SoiReader& reader,
                                                               const LruOptions& options) {
  if (options.nearest < 1) return core::Fail("lru baseline: nearest must be at least 1");
  std::unique_ptr<LruBaseline> b(new LruBaseline(reader, options));
  const uint64_t need = uint64_t(options.nearest + 1) * b->image_bytes_;
  if (options.capacity_bytes < need)
    return core::Fail("lru baseline: a capacity of ", std::to_string(options.capacity_bytes),
                      " bytes holds fewer than ", std::to_string(options.nearest + 1),
                      " images of ", std::to_string(b->image_bytes_), " bytes");
  return b;
}

LruBaseline::~LruBaseline() { Stop(); }

std::vector<int> LruBaseline::Wanted(double x, double y) const {
  const auto& nodes = reader_.index().nodes;
  std::vector<std::pair<double, size_t>> d(leaves_.size());
  for (size_t i = 0; i < leaves_.size(); ++i) {
    const auto& p = nodes[size_t(leaves_[i])].pose.position;
    d[i] = {std::hypot(p.x - x, p.y - y), i};
  }
  const size_t k = std::min(d.size(), size_t(options_.nearest));
  std::partial_sort(d.begin(), d.begin() + long(k), d.end());
  std::vector<int> out;
  for (size_t i = 0; i < k; ++i) out.push_back(owner_[d[i].second]);
  return out;
}

void LruBaseline::Request(double x, double y) {
  std::vector<int> w = Wanted(x, y);
  {
    std::lock_guard<std::mutex> lock(mu_);
    want_ = std::move(w);
    ++stats_.requests;
  }
  cv_.notify_all();
}

int LruBaseline::NextMissing() const {
  for (int o : want_)
    if (!resident_.count(o)) return o;
  return -1;
}

void LruBaseline::Touch(int owner) {
  auto it = resident_.find(owner);
  if (it == resident_.end()) return;
  lru_.splice(lru_.begin(), lru_, it->second.lru);
}

void LruBaseline::Insert(int owner, std::shared_ptr<const Pixels8> img) {
  if (resident_.count(owner)) {
    Touch(owner);
    return;
  }
  // Least recently used first, but never an image the newest request wants.
  auto victim = lru_.end();
  while ((resident_.size() + 1) * image_bytes_ > options_.capacity_bytes &&
         victim != lru_.begin()) {
    --victim;
    if (std::find(want_.begin(), want_.end(), *victim) != want_.end()) continue;
    resident_.erase(*victim);
    victim = lru_.erase(victim);
    ++stats_.evicted;
  }
  lru_.push_front(owner);
  resident_[owner] = {std::move(img), lru_.begin()};
}

core::Result<std::shared_ptr<const Pixels8>> LruBaseline::Decode(
    int owner, std::shared_ptr<const Pixels8> reference) {
  PW_TRY_ASSIGN(auto bytes, reader_.ReadFrame(owner));
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++stats_.frames_read;
    stats_.bytes_read += bytes.size();
  }
  PW_TRY_ASSIGN(auto img, reader_.DecodeFrame(owner, bytes, reference.get()));
  return std::make_shared<const Pixels8>(std::move(img));
}

core::Status LruBaseline::LoadOne(int owner) {
  const auto& n = reader_.index().nodes[size_t(owner)].tree;
  std::shared_ptr<const Pixels8> ref;
  if (n.kind == FrameKind::kPredicted) {
    const int r = reader_.Owner(n.reference);
    {
      std::lock_guard<std::mutex> lock(mu_);
      auto it = resident_.find(r);
      if (it != resident_.end()) {
        ref = it->second.image;
        Touch(r);
      }
    }
    if (!ref) {
      PW_TRY_ASSIGN(ref, Decode(r, nullptr));
      std::lock_guard<std::mutex> lock(mu_);
      Insert(r, ref);
      ++stats_.reference_loads;
    }
  }
  PW_TRY_ASSIGN(auto img, Decode(owner, ref));
  std::lock_guard<std::mutex> lock(mu_);
  Insert(owner, std::move(img));
  ++stats_.loads;
  return core::Ok();
}

core::Result<bool> LruBaseline::LoadNext() {
  std::lock_guard<std::mutex> loading(load_mu_);
  int next = -1;
  {
    std::lock_guard<std::mutex> lock(mu_);
    next = NextMissing();
  }
  if (next < 0) return false;
  PW_TRY(LoadOne(next));
  return true;
}

core::Status LruBaseline::Load() {
  std::lock_guard<std::mutex> loading(load_mu_);
  for (;;) {
    int next = -1;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (stop_ && thread_.joinable()) break;
      next = NextMissing();  // the newest request: it may have changed during a load
    }
    if (next < 0) break;
    PW_TRY(LoadOne(next));
  }
  return core::Ok();
}

void LruBaseline::Start() {
  if (thread_.joinable()) return;
  stop_ = false;
  thread_ = std::thread([this] {
    std::unique_lock<std::mutex> lock(mu_);
    while (!stop_) {
      cv_.wait(lock, [this] { return stop_ || NextMissing() >= 0; });
      if (stop_) break;
      lock.unlock();
      core::Status s = Load();
      lock.lock();
      if (!s) {
        thread_status_ = std::move(s);
        break;
      }
    }
  });
}

void LruBaseline::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  std::lock_guard<std::mutex> lock(mu_);
  stop_ = false;
}

core::Status LruBaseline::ThreadStatus() const {
  std::lock_guard<std::mutex> lock(mu_);
  return thread_status_;
}

LruFrame LruBaseline::Use(double x, double y) {
  const std::vector<int> wanted = Wanted(x, y);
  const auto& nodes = reader_.index().nodes;
  auto dist = [&](int node) {
    const auto& p = nodes[size_t(node)].pose.position;
    return std::hypot(p.x - x, p.y - y);
  };
  LruFrame f;
  std::lock_guard<std::mutex> lock(mu_);
  for (int o : wanted) f.missing |= !resident_.count(o);
  std::vector<std::pair<double, int>> d;
  for (const auto& [o, e] : resident_) d.push_back({dist(o), o});
  const size_t k = std::min(d.size(), size_t(options_.nearest));
  std::partial_sort(d.begin(), d.begin() + long(k), d.end());
  double used = 0, best = 0;
  for (size_t i = 0; i < k; ++i) {
    f.images.push_back(d[i].second);
    f.pixels.push_back(resident_[d[i].second].image);
    used += d[i].first;
    Touch(d[i].second);
  }
  for (int o : wanted) best += dist(o);
  if (k == 0)
    f.ratio = std::numeric_limits<double>::infinity();
  else
    f.ratio = best > 0 ? (used / double(k)) / (best / double(wanted.size())) : 1.0;
  return f;
}

std::vector<int> LruBaseline::Resident() const {
  std::lock_guard<std::mutex> lock(mu_);
  return {lru_.begin(), lru_.end()};
}

LruStats LruBaseline::Stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  LruStats s = stats_;
  s.resident = resident_.size();
  s.bytes = resident_.size() * image_bytes_;
  return s;
}

core::Status LruBaseline::CheckInvariants() const {
  std::lock_guard<std::mutex> lock(mu_);
  if (resident_.size() * image_bytes_ > options_.capacity_bytes)
    return core::Fail("lru baseline: ", std::to_string(resident_.size()),
                      " images over the capacity");
  if (lru_.size() != resident_.size())
    return core::Fail("lru baseline: the LRU list holds ", std::to_string(lru_.size()),
                      " entries for ", std::to_string(resident_.size()), " images");
  for (auto it = lru_.begin(); it != lru_.end(); ++it) {
    auto r = resident_.find(*it);
    if (r == resident_.end() || r->second.lru != it || !r->second.image)
      return core::Fail("lru baseline: node ", std::to_string(*it), " is listed but not resident");
  }
  return core::Ok();
}

}  // namespace pw::soi
