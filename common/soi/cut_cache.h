// The cut cache of the image tree (docs/algorithms.md section 8): a set of decoded node images
// closed under ancestors and bounded in bytes. The evict list is the cut (cached nodes without a
// cached child, never the root); the fetch list is every uncached child of any cached node. Each
// update re-scores both lists from the observer (score = exp(-d / sigma) * ((1 - w) + w (1 +
// cos phi) / 2), d the distance from the box around the node's subtree to the eye's predicted
// track from p to p + v * lookahead, phi the angle between the view direction and the direction
// to the box, w = view_weight) and, while the best fetch outscores the worst evictable cut node
// (or fits in the free space), evicts and fetches; never the parent of the node being fetched.
// Decoding happens here, on the prefetch side. Start() runs updates on a thread of its own at
// `rate_hz`; reads and decodes run without the lock that Cut(), Stats() and SetObserver() take,
// so a slow (or throttled: SoiReader::SetReadBytesPerSecond) read never stalls the render
// thread, and every fetch of an update re-scores from the newest observer.
#pragma once

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "core/result.h"
#include "soi/soi_file.h"

namespace pw::soi {

struct CutCacheOptions {
  uint64_t capacity_bytes = 64ull << 20;  // decoded RGB bytes of the cached images
  double sigma = 1.0;                     // metres
  double lookahead = 0.5;                 // seconds
  // The share of the score that depends on the view direction: the images behind the eye still
  // form its surrounding triangle, so they are not scored down to nothing (1: the plain
  // (1 + cos phi) / 2 factor).
  double view_weight = 0.5;
  double rate_hz = 20;  // updates a second on the cache thread
  int max_fetches_per_update = 32;
};

struct Observer {
  core::Vec3d position, velocity;  // metres, metres a second
  core::Vec3d view{1, 0, 0};       // view direction (need not be unit)
};

struct CutEntry {
  int node = -1;
  Pose pose;
  std::shared_ptr<const Pixels8> image;
};

struct CutStats {
  uint64_t updates = 0, fetched = 0, evicted = 0, bytes = 0, cached = 0;
  uint64_t frames_read = 0, bytes_read = 0;  // coded frames read for the fetches, and their bytes
};

class CutCache {
 public:
  // Caches the root at once (its decode error, if any, is the result's error).
  static core::Result<std::unique_ptr<CutCache>> Create(const SoiReader& reader,
                                                        const CutCacheOptions& options);
  ~CutCache();
  void SetObserver(const Observer& o);
  // One re-score and fetch/evict round; the first decode error stops it and is returned.
  core::Status Update();
  // Updates until one fetches nothing (or `max_updates`): the first load of a walk's start.
  core::Status Fill(int max_updates = 1000);
  void Start();  // updates on the cache thread
  void Stop();
  // The cache thread's first error (it stops there, keeping what is cached); Ok otherwise.
  core::Status ThreadStatus() const;
  // The cut: cached nodes without a cached child, with their images.
  std::vector<CutEntry> Cut() const;
  CutStats Stats() const;
  // Ancestor closure, the fetch and evict lists against their definitions, bytes <= capacity;
  // the message names the first node that breaks one.
  core::Status CheckInvariants() const;
  // Mean distance from (x, y) to the 3 nearest cut images over the mean distance to the 3 nearest
  // of all images (>= 1; 1.0 when the cut is the leaves).
  double QualityRatio(double x, double y) const;

 private:
  CutCache(const SoiReader& reader, const CutCacheOptions& options);
  // Reads and decodes a node (without mu_) and adds it to the cached set.
  core::Status Load(int node);
  // Picks the next fetch for `o` and makes room for it (under mu_); -1 when none is worth it.
  int PlanFetch(const Observer& o);
  void Evict(int node);
  double Score(int node, const Observer& o) const;
  uint64_t Cost(int node) const;
  std::vector<int> FetchList() const;
  std::vector<int> EvictList() const;

  const SoiReader& reader_;
  CutCacheOptions options_;
  std::vector<std::shared_ptr<const Pixels8>> image_;  // per node, null when not cached
  std::vector<uint8_t> cached_;
  std::vector<core::Vec3d> box_lo_, box_hi_;
  uint64_t bytes_ = 0;
  CutStats stats_;
  Observer observer_;
  mutable std::mutex mu_;  // the cached set, the stats and the observer
  std::mutex update_mu_;   // one Update() at a time (reads and decodes run under it alone)
  std::condition_variable cv_;
  std::thread thread_;
  bool stop_ = false;
  std::atomic<bool> abort_{false};
  core::Status thread_status_ = core::Ok();
};

}  // namespace pw::soi
