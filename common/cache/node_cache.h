// The node cache of paper 000 section 6 (docs/architecture.md design decision 6, docs/algorithms.md
// section 5 "Runtime"): an LRU cache bounded in bytes, fetch threads that load the nodes the render
// thread asks for, and prefetch threads that load what the look-ahead thread predicts, but only
// while no fetch is pending and within a per-frame byte budget. The render thread never blocks on
// disk unless it calls Wait (the `--complete` mode for reference renders).
//
// Memory: resident bytes never exceed the capacity. Data handed out by Get/Wait is shared: an
// entry evicted while the renderer still holds it lives until the renderer lets go, so the peak
// is the capacity plus what one frame holds plus one node per loading thread.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "core/result.h"
#include "octree/model.h"

namespace pw::cache {

// Points wanted of a node: every point, or a prefix (points are in random order within a node,
// so a prefix is a uniform subsample: docs/formats/model.md).
inline constexpr uint64_t kWholeNode = UINT64_MAX;

struct NodeData {
  std::shared_ptr<const octree::NodePoints> points;
  uint64_t bytes = 0;       // memory it holds, for the byte budget
  uint64_t disk_bytes = 0;  // bytes this load read from the model (throttle, statistics)
  bool complete = true;     // holds every point of the node (false: a prefix)
};

struct NodeRequest {
  int32_t node = -1;
  uint64_t points = kWholeNode;  // at least this many of its first points (clamped to the node)
};

enum class LoadKind { kFetch, kPrefetch, kWait };

// Loads one whole node; called on the cache's threads (or on the caller's thread for Wait), so
// it must be thread-safe (octree::Model::ReadNode is).
using Loader = std::function<core::Result<NodeData>(int32_t node, LoadKind kind)>;
// Loads at least the first `points` points of a node (NodeData::complete when that is all of
// them), extending `have` (its resident prefix, or null) by reading only the points after it.
using PrefixLoader = std::function<core::Result<NodeData>(int32_t node, const NodeData* have,
                                                          uint64_t points, LoadKind kind)>;

struct CacheOptions {
  uint64_t capacity_bytes = 512ull << 20;
  int fetch_threads = 2;
  int prefetch_threads = 1;
  uint64_t prefetch_bytes_per_frame = 32ull << 20;  // I/O budget of the prefetch threads
  // A node that failed to load is tried again when asked for after a backoff (retry_backoff,
  // doubled after each failure, at most 32x), at most max_load_attempts times in all; then the
  // cache gives up on it and error() reports it.
  int max_load_attempts = 4;
  std::chrono::milliseconds retry_backoff{100};
  // Disk-speed emulation (benchmarks; 0 = off): the loads' disk_bytes are delivered as by one
  // disk of this many bytes per second shared by all loading threads. A load finishes no
  // earlier than such a disk, busy with the loads before it, would have read its bytes; until
  // then its data is not resident. Models that sit in the page cache then behave like a disk.
  uint64_t read_bytes_per_second = 0;
};
struct CacheStats {
  uint64_t hits = 0, misses = 0;
  uint64_t fetched = 0, prefetched = 0, waited = 0;  // loads completed, by kind
  uint64_t prefetch_hits = 0;  // first use of a node that a prefetch brought in
  uint64_t bytes_read = 0;     // memory the completed loads added to their entries
  uint64_t disk_bytes = 0;     // bytes the completed loads read from the model
  uint64_t partial_hits = 0;   // resident with fewer points than asked for (a grow is queued)
  uint64_t grown = 0;          // loads that extended a resident prefix
  uint64_t evictions = 0, cancelled = 0, uncacheable = 0;
  uint64_t errors = 0;     // failed loads (every attempt)
  uint64_t retries = 0;    // loads of a node that had failed before
  uint64_t gave_up = 0;    // nodes that failed max_load_attempts times
  uint64_t recovered = 0;  // nodes that loaded after failing
  uint64_t resident_bytes = 0, peak_resident_bytes = 0, resident_nodes = 0;
  uint64_t queued_fetches = 0, queued_prefetches = 0, in_flight = 0;
};

class NodeCache {
 public:
  NodeCache(const CacheOptions& opt, Loader loader);  // whole nodes only
  NodeCache(const CacheOptions& opt, PrefixLoader loader);
  ~NodeCache();  // cancels queued work, waits for loads in flight, joins the threads
  NodeCache(const NodeCache&) = delete;
  NodeCache& operator=(const NodeCache&) = delete;

  // Render thread. The node's resident data (it becomes most recently used), possibly fewer
  // than `points` points: then a fetch that grows it is queued (a partial hit). Null when
  // nothing of it is resident; a fetch is queued unless one is queued or running already.
  std::shared_ptr<const octree::NodePoints> Get(int32_t node, uint64_t points = kWholeNode);
  bool Resident(int32_t node) const;
  // The points of the node that are resident (0 when none).
  uint64_t ResidentPoints(int32_t node) const;

  // The fetches of this frame, most important first: queued fetches of other nodes are
  // cancelled, and each listed node that is not resident with enough points, not loading and
  // not failed is queued.
  void RequestFrame(std::span<const NodeRequest> nodes);
  void RequestFrame(std::span<const int32_t> nodes);  // whole nodes
  // Blocks until at least `points` of the node are loaded (on this thread when it is only
  // queued) and returns them, even when they are too large to be cached; a failed load is
  // retried here after its backoff, up to max_load_attempts in all, then the error is returned.
  core::Result<std::shared_ptr<const octree::NodePoints>> Wait(int32_t node,
                                                               uint64_t points = kWholeNode);

  // Look-ahead thread: the nodes it expects soon, most urgent first. Queued prefetches of other
  // nodes are cancelled.
  void SetPrefetch(std::span<const NodeRequest> nodes);
  void SetPrefetch(std::span<const int32_t> nodes);  // whole nodes
  // Starts a frame: the prefetch threads get a fresh per-frame byte budget.
  void BeginFrame();
  // Cancels every queued fetch and prefetch (loads in flight finish).
  void CancelAll();
  // Waits until nothing is queued or loading (tests, benchmarks).
  void Drain();

  CacheStats stats() const;
  // The last failure of a node the cache gave up on (empty while it may still be retried).
  std::string error(int32_t node) const;
  // Resident nodes from most to least recently used (tests).
  std::vector<int32_t> LruOrder() const;

 private:
  struct Entry {
    NodeData data;
    std::list<int32_t>::iterator lru;
    bool prefetched = false, used = false;
  };
  struct InFlight {
    LoadKind kind = LoadKind::kFetch;
    uint64_t points = kWholeNode;
  };
  void FetchLoop();
  void PrefetchLoop();
  // The load of one node on this thread (with mu_ held on entry and exit, released while
  // loading): the resident prefix handed to the loader, the disk-speed emulation, Finish.
  void Load(std::unique_lock<std::mutex>& lk, int32_t node, uint64_t points, LoadKind kind);
  void Throttle(uint64_t disk_bytes);  // without mu_ held
  bool FetchPending() const { return !fetch_queue_.empty() || in_flight_fetches_ > 0; }
  // With mu_ held: whether the node is resident with at least `points` points.
  bool Satisfied(int32_t node, uint64_t points) const;
  // With mu_ held: whether a load in flight brings at least `points` of the node.
  bool Loading(int32_t node, uint64_t points) const;
  // With mu_ held: queues a fetch of the node (or raises a queued one's points).
  void QueueFetch(int32_t node, uint64_t points);
  // With mu_ held: stores a loaded node (evicting LRU entries to fit), replacing a shorter
  // resident prefix.
  void Insert(int32_t node, NodeData data, bool prefetched);
  void Finish(int32_t node, LoadKind kind, core::Result<NodeData>& r);  // with mu_ held
  // With mu_ held: whether a request for the node must not load it now (it failed and is in
  // its backoff, or the cache gave up on it).
  bool Blocked(int32_t node) const;
  // With mu_ held: counts a load of a node that failed before.
  void NoteAttempt(int32_t node);

  CacheOptions opt_;
  PrefixLoader loader_;
  mutable std::mutex mu_;
  std::condition_variable fetch_cv_, prefetch_cv_, done_cv_;
  bool stop_ = false;
  std::unordered_map<int32_t, Entry> entries_;
  std::list<int32_t> lru_;  // front = most recently used
  std::deque<int32_t> fetch_queue_, prefetch_queue_;
  // The queued nodes and the points wanted of each.
  std::unordered_map<int32_t, uint64_t> fetch_queued_, prefetch_queued_;
  std::unordered_map<int32_t, InFlight> in_flight_;
  int in_flight_fetches_ = 0;
  struct Failure {
    std::string message;  // of the last failed load
    int attempts = 0;
    std::chrono::steady_clock::time_point retry_at;
    bool gave_up = false;
  };
  std::unordered_map<int32_t, Failure> failed_;
  uint64_t prefetch_bytes_frame_ = 0;
  CacheStats stats_;
  std::mutex disk_mu_;  // the emulated disk's schedule (read_bytes_per_second)
  std::chrono::steady_clock::time_point disk_free_{};
  std::vector<std::thread> threads_;
};

}  // namespace pw::cache
