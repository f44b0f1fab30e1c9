#include "cache/node_cache.h"

#include <algorithm>

namespace pw::cache {

NodeCache::NodeCache(const CacheOptions& opt, Loader loader)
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

std::shared_ptr<const octree::NodePoints> NodeCache::Get(int32_t node) {
  std::lock_guard<std::mutex> lk(mu_);
  auto it = entries_.find(node);
  if (it != entries_.end()) {
    ++stats_.hits;
    Entry& e = it->second;
    if (e.prefetched && !e.used) ++stats_.prefetch_hits;
    e.used = true;
    lru_.splice(lru_.begin(), lru_, e.lru);
    return e.data.points;
  }
  ++stats_.misses;
  if (!fetch_queued_.count(node) && !in_flight_.count(node) && !Blocked(node)) {
    if (prefetch_queued_.erase(node)) {
      prefetch_queue_.erase(std::find(prefetch_queue_.begin(), prefetch_queue_.end(), node));
    }
    fetch_queue_.push_back(node);
    fetch_queued_.insert(node);
    fetch_cv_.notify_one();
  }
  return nullptr;
}

bool NodeCache::Resident(int32_t node) const {
  std::lock_guard<std::mutex> lk(mu_);
  return entries_.count(node) > 0;
}

void NodeCache::RequestFrame(std::span<const int32_t> nodes) {
  std::lock_guard<std::mutex> lk(mu_);
  std::unordered_set<int32_t> want;
  std::deque<int32_t> q;
  for (int32_t n : nodes) {
    if (!want.insert(n).second) continue;
    if (entries_.count(n) || in_flight_.count(n) || Blocked(n)) continue;
    q.push_back(n);
  }
  for (int32_t n : fetch_queue_)
    if (!want.count(n)) ++stats_.cancelled;
  fetch_queue_.swap(q);
  fetch_queued_.clear();
  fetch_queued_.insert(fetch_queue_.begin(), fetch_queue_.end());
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

void NodeCache::SetPrefetch(std::span<const int32_t> nodes) {
  std::lock_guard<std::mutex> lk(mu_);
  std::unordered_set<int32_t> want;
  std::deque<int32_t> q;
  for (int32_t n : nodes) {
    if (!want.insert(n).second) continue;
    if (entries_.count(n) || in_flight_.count(n) || Blocked(n) || fetch_queued_.count(n)) continue;
    q.push_back(n);
  }
  for (int32_t n : prefetch_queue_)
    if (!want.count(n)) ++stats_.cancelled;
  prefetch_queue_.swap(q);
  prefetch_queued_.clear();
  prefetch_queued_.insert(prefetch_queue_.begin(), prefetch_queue_.end());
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

core::Result<std::shared_ptr<const octree::NodePoints>> NodeCache::Wait(int32_t node) {
  std::unique_lock<std::mutex> lk(mu_);
  for (;;) {
    auto it = entries_.find(node);
    if (it != entries_.end()) {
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
    if (!entries_.count(node) && !failed_.count(node) && !in_flight_.count(node)) break;  // too big
  }
  ++stats_.misses;
  if (fetch_queued_.erase(node))
    fetch_queue_.erase(std::find(fetch_queue_.begin(), fetch_queue_.end(), node));
  if (prefetch_queued_.erase(node))
    prefetch_queue_.erase(std::find(prefetch_queue_.begin(), prefetch_queue_.end(), node));
  in_flight_[node] = LoadKind::kWait;
  NoteAttempt(node);
  ++in_flight_fetches_;  // a blocking load is a pending fetch: prefetch threads keep off the disk
  lk.unlock();
  core::Result<NodeData> r = loader_(node, LoadKind::kWait);
  lk.lock();
  std::shared_ptr<const octree::NodePoints> out;
  if (r.ok()) out = r.value().points;
  Finish(node, LoadKind::kWait, r);
  if (!r.ok()) {
    auto f = failed_.find(node);
    if (f == failed_.end() || f->second.gave_up) return r.error();
    lk.unlock();
    return Wait(node);  // bounded: every failure brings it closer to giving up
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
    stats_.bytes_read += d.bytes;
    if (kind == LoadKind::kFetch) ++stats_.fetched;
    if (kind == LoadKind::kPrefetch) {
      ++stats_.prefetched;
      prefetch_bytes_frame_ += d.bytes;
    }
    if (kind == LoadKind::kWait) ++stats_.waited;
    Insert(node, d, kind == LoadKind::kPrefetch);
  }
  done_cv_.notify_all();
  prefetch_cv_.notify_all();  // a finished fetch may open the disk to prefetching
}

void NodeCache::Insert(int32_t node, NodeData data, bool prefetched) {
  if (entries_.count(node)) return;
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

void NodeCache::FetchLoop() {
  std::unique_lock<std::mutex> lk(mu_);
  for (;;) {
    fetch_cv_.wait(lk, [&] { return stop_ || !fetch_queue_.empty(); });
    if (stop_) return;
    int32_t node = fetch_queue_.front();
    fetch_queue_.pop_front();
    fetch_queued_.erase(node);
    if (entries_.count(node) || in_flight_.count(node) || Blocked(node)) continue;
    in_flight_[node] = LoadKind::kFetch;
    NoteAttempt(node);
    ++in_flight_fetches_;
    lk.unlock();
    core::Result<NodeData> r = loader_(node, LoadKind::kFetch);
    lk.lock();
    Finish(node, LoadKind::kFetch, r);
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
    prefetch_queued_.erase(node);
    if (entries_.count(node) || in_flight_.count(node) || Blocked(node)) continue;
    in_flight_[node] = LoadKind::kPrefetch;
    NoteAttempt(node);
    lk.unlock();
    core::Result<NodeData> r = loader_(node, LoadKind::kPrefetch);
    lk.lock();
    Finish(node, LoadKind::kPrefetch, r);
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
