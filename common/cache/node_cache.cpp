#include "cache/node_cache.h"

#include <algorithm>

namespace pw::cache {

namespace {
// The points a request asks for, given what a node's data holds.
bool Enough(const NodeData& d, uint64_t points) {
  return d.complete || (d.points && d.points->size() >= points);
}
void Unqueue(std::deque<int32_t>& q, int32_t node) {
  auto it = std::find(q.begin(), q.end(), node);
  if (it != q.end()) q.erase(it);
}
}  // namespace

NodeCache::NodeCache(const CacheOptions& opt, Loader loader)
    : NodeCache(opt, PrefixLoader([whole = std::move(loader)](int32_t node, const NodeData*,
                                                              uint64_t, LoadKind kind) {
                  core::Result<NodeData> r = whole(node, kind);
                  if (r.ok()) {
                    r.value().complete = true;
                    if (r.value().disk_bytes == 0) r.value().disk_bytes = r.value().bytes;
                  }
                  return r;
                })) {}

NodeCache::NodeCache(const CacheOptions& opt, PrefixLoader loader)
    : opt_(opt), loader_(std::move(loader)) {
  for (int i = 0; i < std::max(1, opt_.fetch_threads); ++i)
    threads_.emplace_back([this] { FetchLoop(); });
  for (int i = 0; i < std::max(0, opt_.prefetch_threads); ++i)
    threads_.emplace_back([this] { PrefetchLoop(); });
}

NodeCache::~NodeCache() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    stop_ = true;
    stats_.cancelled += fetch_queue_.size() + prefetch_queue_.size();
    fetch_queue_.clear();
    prefetch_queue_.clear();
    fetch_queued_.clear();
    prefetch_queued_.clear();
  }
  fetch_cv_.notify_all();
  prefetch_cv_.notify_all();
  done_cv_.notify_all();
  for (auto& t : threads_) t.join();
}

bool NodeCache::Satisfied(int32_t node, uint64_t points) const {
  auto it = entries_.find(node);
  return it != entries_.end() && Enough(it->second.data, points);
}

bool NodeCache::Loading(int32_t node, uint64_t points) const {
  auto it = in_flight_.find(node);
  return it != in_flight_.end() && it->second.points >= points;
}

void NodeCache::QueueFetch(int32_t node, uint64_t points) {
  auto q = fetch_queued_.find(node);
  if (q != fetch_queued_.end()) {
    q->second = std::max(q->second, points);
    return;
  }
  if (in_flight_.count(node) || Blocked(node)) return;
  if (prefetch_queued_.erase(node)) Unqueue(prefetch_queue_, node);
  fetch_queue_.push_back(node);
  fetch_queued_.emplace(node, points);
  fetch_cv_.notify_one();
}

std::shared_ptr<const octree::NodePoints> NodeCache::Get(int32_t node, uint64_t points) {
  std::lock_guard<std::mutex> lk(mu_);
  auto it = entries_.find(node);
  if (it != entries_.end()) {
    Entry& e = it->second;
    if (e.prefetched && !e.used) ++stats_.prefetch_hits;
    e.used = true;
    lru_.splice(lru_.begin(), lru_, e.lru);
    if (Enough(e.data, points)) {
      ++stats_.hits;
    } else {
      ++stats_.partial_hits;
      QueueFetch(node, points);
    }
    return e.data.points;
  }
  ++stats_.misses;
  QueueFetch(node, points);
  return nullptr;
}

bool NodeCache::Resident(int32_t node) const {
  std::lock_guard<std::mutex> lk(mu_);
  return entries_.count(node) > 0;
}

uint64_t NodeCache::ResidentPoints(int32_t node) const {
  std::lock_guard<std::mutex> lk(mu_);
  auto it = entries_.find(node);
  return it == entries_.end() || !it->second.data.points ? 0 : it->second.data.points->size();
}

namespace {
std::vector<NodeRequest> Whole(std::span<const int32_t> nodes) {
  std::vector<NodeRequest> r;
  r.reserve(nodes.size());
  for (int32_t n : nodes) r.push_back({n, kWholeNode});
  return r;
}
}  // namespace

void NodeCache::RequestFrame(std::span<const int32_t> nodes) { RequestFrame(Whole(nodes)); }
void NodeCache::SetPrefetch(std::span<const int32_t> nodes) { SetPrefetch(Whole(nodes)); }

void NodeCache::RequestFrame(std::span<const NodeRequest> nodes) {
  std::lock_guard<std::mutex> lk(mu_);
  std::unordered_map<int32_t, uint64_t> want;
  std::deque<int32_t> q;
  for (const NodeRequest& r : nodes) {
    auto [it, fresh] = want.emplace(r.node, r.points);
    if (!fresh) {
      it->second = std::max(it->second, r.points);
      continue;
    }
    q.push_back(r.node);
  }
  std::deque<int32_t> kept;
  std::unordered_map<int32_t, uint64_t> queued;
  for (int32_t n : q) {
    const uint64_t p = want[n];
    if (Satisfied(n, p) || Loading(n, p) || in_flight_.count(n) || Blocked(n)) continue;
    kept.push_back(n);
    queued.emplace(n, p);
  }
  for (int32_t n : fetch_queue_)
    if (!queued.count(n)) ++stats_.cancelled;
  fetch_queue_.swap(kept);
  fetch_queued_.swap(queued);
  // A node now fetched is no longer a prefetch.
  if (!prefetch_queue_.empty()) {
    std::deque<int32_t> pq;
    for (int32_t n : prefetch_queue_)
      if (!fetch_queued_.count(n))
        pq.push_back(n);
      else
        prefetch_queued_.erase(n);
    prefetch_queue_.swap(pq);
  }
  if (!fetch_queue_.empty()) fetch_cv_.notify_all();
}

void NodeCache::SetPrefetch(std::span<const NodeRequest> nodes) {
  std::lock_guard<std::mutex> lk(mu_);
  std::unordered_map<int32_t, uint64_t> want;
  std::deque<int32_t> q;
  for (const NodeRequest& r : nodes) {
    auto [it, fresh] = want.emplace(r.node, r.points);
    if (!fresh) {
      it->second = std::max(it->second, r.points);
      continue;
    }
    q.push_back(r.node);
  }
  std::deque<int32_t> kept;
  std::unordered_map<int32_t, uint64_t> queued;
  for (int32_t n : q) {
    const uint64_t p = want[n];
    if (Satisfied(n, p) || in_flight_.count(n) || Blocked(n) || fetch_queued_.count(n)) continue;
    kept.push_back(n);
    queued.emplace(n, p);
  }
  for (int32_t n : prefetch_queue_)
    if (!queued.count(n)) ++stats_.cancelled;
  prefetch_queue_.swap(kept);
  prefetch_queued_.swap(queued);
  if (!prefetch_queue_.empty()) prefetch_cv_.notify_all();
}

void NodeCache::BeginFrame() {
  std::lock_guard<std::mutex> lk(mu_);
  prefetch_bytes_frame_ = 0;
  prefetch_cv_.notify_all();
}

void NodeCache::CancelAll() {
  std::lock_guard<std::mutex> lk(mu_);
  stats_.cancelled += fetch_queue_.size() + prefetch_queue_.size();
  fetch_queue_.clear();
  prefetch_queue_.clear();
  fetch_queued_.clear();
  prefetch_queued_.clear();
  done_cv_.notify_all();
}

void NodeCache::Drain() {
  std::unique_lock<std::mutex> lk(mu_);
  // Prefetches that the per-frame budget holds back do not count as pending work.
  done_cv_.wait(lk, [&] {
    bool prefetch_blocked =
        prefetch_bytes_frame_ >= opt_.prefetch_bytes_per_frame || opt_.prefetch_threads <= 0;
    return stop_ || (fetch_queue_.empty() && in_flight_.empty() &&
                     (prefetch_queue_.empty() || prefetch_blocked));
  });
}

core::Result<std::shared_ptr<const octree::NodePoints>> NodeCache::Wait(int32_t node,
                                                                        uint64_t points) {
  std::unique_lock<std::mutex> lk(mu_);
  for (;;) {
    auto it = entries_.find(node);
    if (it != entries_.end() && Enough(it->second.data, points)) {
      ++stats_.hits;
      Entry& e = it->second;
      if (e.prefetched && !e.used) ++stats_.prefetch_hits;
      e.used = true;
      lru_.splice(lru_.begin(), lru_, e.lru);
      return e.data.points;
    }
    auto f = failed_.find(node);
    if (f != failed_.end() && f->second.gave_up) return core::Fail(f->second.message);
    if (stop_) return core::Fail("cache: node ", std::to_string(node), ": cache is shutting down");
    if (!in_flight_.count(node)) {
      if (f == failed_.end() || std::chrono::steady_clock::now() >= f->second.retry_at) break;
      done_cv_.wait_until(lk, f->second.retry_at);  // its backoff, then this thread retries
      continue;
    }
    done_cv_.wait(lk);  // loading on another thread: it lands in the cache (or failed_)
    if (!in_flight_.count(node) && !failed_.count(node) && !Satisfied(node, points))
      break;  // too big to be cached, or a shorter prefix than needed: load it here
  }
  ++stats_.misses;
  if (fetch_queued_.erase(node)) Unqueue(fetch_queue_, node);
  if (prefetch_queued_.erase(node)) Unqueue(prefetch_queue_, node);
  NodeData have;
  if (auto it = entries_.find(node); it != entries_.end()) have = it->second.data;
  in_flight_[node] = {LoadKind::kWait, points};
  NoteAttempt(node);
  ++in_flight_fetches_;  // a blocking load is a pending fetch: prefetch threads keep off the disk
  lk.unlock();
  core::Result<NodeData> r = loader_(node, have.points ? &have : nullptr, points, LoadKind::kWait);
  if (r.ok()) Throttle(r.value().disk_bytes);
  lk.lock();
  std::shared_ptr<const octree::NodePoints> out;
  if (r.ok()) out = r.value().points;
  Finish(node, LoadKind::kWait, r);
  if (!r.ok()) {
    auto f = failed_.find(node);
    if (f == failed_.end() || f->second.gave_up) return r.error();
    lk.unlock();
    return Wait(node, points);  // bounded: every failure brings it closer to giving up
  }
  return out;
}

bool NodeCache::Blocked(int32_t node) const {
  auto f = failed_.find(node);
  if (f == failed_.end()) return false;
  return f->second.gave_up || std::chrono::steady_clock::now() < f->second.retry_at;
}

void NodeCache::NoteAttempt(int32_t node) {
  if (failed_.count(node)) ++stats_.retries;
}

void NodeCache::Throttle(uint64_t disk_bytes) {
  if (opt_.read_bytes_per_second == 0 || disk_bytes == 0) return;
  std::chrono::steady_clock::time_point until;
  {
    std::lock_guard<std::mutex> g(disk_mu_);
    const auto now = std::chrono::steady_clock::now();
    const auto busy = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(double(disk_bytes) / double(opt_.read_bytes_per_second)));
    disk_free_ = std::max(disk_free_, now) + busy;
    until = disk_free_;
  }
  std::this_thread::sleep_until(until);
}

void NodeCache::Finish(int32_t node, LoadKind kind, core::Result<NodeData>& r) {
  in_flight_.erase(node);
  if (kind != LoadKind::kPrefetch) --in_flight_fetches_;
  if (!r.ok()) {
    ++stats_.errors;
    Failure& f = failed_[node];
    f.message = r.error().message;
    ++f.attempts;
    const int doublings = std::min(f.attempts - 1, 5);
    f.retry_at = std::chrono::steady_clock::now() + opt_.retry_backoff * (1 << doublings);
    if (f.attempts >= std::max(1, opt_.max_load_attempts) && !f.gave_up) {
      f.gave_up = true;
      ++stats_.gave_up;
    }
  } else {
    if (failed_.erase(node)) ++stats_.recovered;
    NodeData& d = r.value();
    auto old = entries_.find(node);
    const uint64_t before = old == entries_.end() ? 0 : old->second.data.bytes;
    stats_.bytes_read += d.bytes > before ? d.bytes - before : 0;
    stats_.disk_bytes += d.disk_bytes;
    if (old != entries_.end()) ++stats_.grown;
    if (kind == LoadKind::kFetch) ++stats_.fetched;
    if (kind == LoadKind::kPrefetch) {
      ++stats_.prefetched;
      prefetch_bytes_frame_ += d.disk_bytes;
    }
    if (kind == LoadKind::kWait) ++stats_.waited;
    Insert(node, d, kind == LoadKind::kPrefetch);
  }
  done_cv_.notify_all();
  prefetch_cv_.notify_all();  // a finished fetch may open the disk to prefetching
}

void NodeCache::Insert(int32_t node, NodeData data, bool prefetched) {
  auto old = entries_.find(node);
  if (old != entries_.end()) {
    const NodeData& o = old->second.data;
    const uint64_t have = o.points ? o.points->size() : 0;
    if (o.complete || !data.points || data.points->size() <= have) return;  // nothing new
    if (data.bytes > opt_.capacity_bytes) {
      ++stats_.uncacheable;
      return;  // the shorter prefix stays
    }
    stats_.resident_bytes -= o.bytes;
    old->second.data = std::move(data);
    stats_.resident_bytes += old->second.data.bytes;
    lru_.splice(lru_.begin(), lru_, old->second.lru);
    // Evict others (never the grown entry, now at the front) until it fits.
    while (stats_.resident_bytes > opt_.capacity_bytes && lru_.size() > 1) {
      int32_t victim = lru_.back();
      lru_.pop_back();
      auto it = entries_.find(victim);
      stats_.resident_bytes -= it->second.data.bytes;
      entries_.erase(it);
      ++stats_.evictions;
    }
    stats_.peak_resident_bytes = std::max(stats_.peak_resident_bytes, stats_.resident_bytes);
    return;
  }
  if (data.bytes > opt_.capacity_bytes) {
    ++stats_.uncacheable;
    return;
  }
  while (stats_.resident_bytes + data.bytes > opt_.capacity_bytes && !lru_.empty()) {
    int32_t victim = lru_.back();
    lru_.pop_back();
    auto it = entries_.find(victim);
    stats_.resident_bytes -= it->second.data.bytes;
    entries_.erase(it);
    ++stats_.evictions;
  }
  lru_.push_front(node);
  Entry e;
  e.lru = lru_.begin();
  e.prefetched = prefetched;
  stats_.resident_bytes += data.bytes;
  e.data = std::move(data);
  entries_.emplace(node, std::move(e));
  stats_.peak_resident_bytes = std::max(stats_.peak_resident_bytes, stats_.resident_bytes);
}

void NodeCache::Load(std::unique_lock<std::mutex>& lk, int32_t node, uint64_t points,
                     LoadKind kind) {
  NodeData have;
  if (auto it = entries_.find(node); it != entries_.end()) have = it->second.data;
  in_flight_[node] = {kind, points};
  NoteAttempt(node);
  if (kind != LoadKind::kPrefetch) ++in_flight_fetches_;
  lk.unlock();
  core::Result<NodeData> r = loader_(node, have.points ? &have : nullptr, points, kind);
  if (r.ok()) Throttle(r.value().disk_bytes);
  lk.lock();
  Finish(node, kind, r);
}

void NodeCache::FetchLoop() {
  std::unique_lock<std::mutex> lk(mu_);
  for (;;) {
    fetch_cv_.wait(lk, [&] { return stop_ || !fetch_queue_.empty(); });
    if (stop_) return;
    int32_t node = fetch_queue_.front();
    fetch_queue_.pop_front();
    auto q = fetch_queued_.find(node);
    const uint64_t points = q == fetch_queued_.end() ? kWholeNode : q->second;
    if (q != fetch_queued_.end()) fetch_queued_.erase(q);
    if (Satisfied(node, points) || in_flight_.count(node) || Blocked(node)) continue;
    Load(lk, node, points, LoadKind::kFetch);
  }
}

void NodeCache::PrefetchLoop() {
  std::unique_lock<std::mutex> lk(mu_);
  for (;;) {
    prefetch_cv_.wait(lk, [&] {
      return stop_ || (!prefetch_queue_.empty() && !FetchPending() &&
                       prefetch_bytes_frame_ < opt_.prefetch_bytes_per_frame);
    });
    if (stop_) return;
    int32_t node = prefetch_queue_.front();
    prefetch_queue_.pop_front();
    auto q = prefetch_queued_.find(node);
    const uint64_t points = q == prefetch_queued_.end() ? kWholeNode : q->second;
    if (q != prefetch_queued_.end()) prefetch_queued_.erase(q);
    if (Satisfied(node, points) || in_flight_.count(node) || Blocked(node)) continue;
    Load(lk, node, points, LoadKind::kPrefetch);
  }
}

CacheStats NodeCache::stats() const {
  std::lock_guard<std::mutex> lk(mu_);
  CacheStats s = stats_;
  s.resident_nodes = entries_.size();
  s.queued_fetches = fetch_queue_.size();
  s.queued_prefetches = prefetch_queue_.size();
  s.in_flight = in_flight_.size();
  return s;
}

std::string NodeCache::error(int32_t node) const {
  std::lock_guard<std::mutex> lk(mu_);
  auto it = failed_.find(node);
  return it == failed_.end() || !it->second.gave_up ? std::string() : it->second.message;
}

std::vector<int32_t> NodeCache::LruOrder() const {
  std::lock_guard<std::mutex> lk(mu_);
  return {lru_.begin(), lru_.end()};
}

}  // namespace pw::cache
