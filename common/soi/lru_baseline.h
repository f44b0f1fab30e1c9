// The on-demand baseline of the prefetch benchmark (docs/algorithms.md section 8, "Prefetching"):
// no tree and no prediction. A frame at (x, y) wants the images of the `nearest` leaf viewpoints
// closest to it; the missing ones are read and decoded on demand (by the loader thread, or by
// Load()) through the same SoiReader, and so through its disk-speed emulation. A P-coded image
// needs the decoded I-frame it predicts from: when that is not resident it is read and decoded
// first, and its bytes count like any other. Decoded images are kept in one LRU list bounded by
// `capacity_bytes` (the images the current request wants are never evicted for each other).
#pragma once

#include <atomic>
#include <condition_variable>
#include <list>
#include <memory>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

#include "core/result.h"
#include "soi/soi_file.h"

namespace pw::soi {

struct LruOptions {
  uint64_t capacity_bytes = 64ull << 20;  // decoded RGB bytes of the resident images
  int nearest = 3;
};

struct LruStats {
  uint64_t requests = 0;
  uint64_t loads = 0;            // images decoded because a request wanted them
  uint64_t reference_loads = 0;  // I-frames decoded only to predict a wanted P-frame
  uint64_t evicted = 0;
  uint64_t frames_read = 0, bytes_read = 0;  // coded frames read (both kinds) and their bytes
  uint64_t resident = 0, bytes = 0;          // images held now and their decoded bytes
};

// What a frame at (x, y) gets: the `nearest` resident images closest to it.
struct LruFrame {
  std::vector<int> images;  // owner nodes (SoiReader::Owner), nearest first
  std::vector<std::shared_ptr<const Pixels8>> pixels;  // their decoded images
  bool missing = false;                                // not every wanted image was resident
  // Mean distance to `images` over the mean distance to the `nearest` closest leaves (>= 1;
  // infinity with nothing resident).
  double ratio = 1;
};

class LruBaseline {
 public:
  // Errors: a capacity below nearest + 1 images (a P-frame and its reference beside the others).
  static core::Result<std::unique_ptr<LruBaseline>> Create(const SoiReader& reader,
                                                           const LruOptions& options);
  ~LruBaseline();
  // Owner nodes of the `nearest` leaves closest to (x, y) (ties by node index), nearest first.
  std::vector<int> Wanted(double x, double y) const;
  // Makes (x, y) the newest request; the loader serves the newest request only.
  void Request(double x, double y);
  // Loads what the newest request lacks, now; the first read or decode error is returned.
  core::Status Load();
  // Loads the next image the newest request lacks (with its reference first when needed):
  // false when nothing was missing. For drivers that account for each load's cost.
  core::Result<bool> LoadNext();
  void Start();  // loads on a thread of its own as requests come
  void Stop();
  core::Status ThreadStatus() const;
  // The frame at (x, y) from what is resident now; the images it uses count as used.
  LruFrame Use(double x, double y);
  LruStats Stats() const;
  std::vector<int> Resident() const;  // owner nodes of the images held now
  // Bytes against the resident images and the capacity, the LRU list against the resident set.
  core::Status CheckInvariants() const;

 private:
  LruBaseline(const SoiReader& reader, const LruOptions& options);
  // The next wanted image that is not resident (-1: none), under mu_.
  int NextMissing() const;
  // Reads and decodes `owner` (and its reference first when needed) without mu_ held.
  core::Status LoadOne(int owner);
  core::Result<std::shared_ptr<const Pixels8>> Decode(int owner,
                                                      std::shared_ptr<const Pixels8> reference);
  void Insert(int owner, std::shared_ptr<const Pixels8> img);  // under mu_
  void Touch(int owner);                                       // under mu_

  struct Entry {
    std::shared_ptr<const Pixels8> image;
    std::list<int>::iterator lru;
  };
  const SoiReader& reader_;
  LruOptions options_;
  uint64_t image_bytes_ = 0;
  std::vector<int> leaves_;  // leaf nodes
  std::vector<int> owner_;   // per leaf: the node that codes its image
  mutable std::mutex mu_;
  std::unordered_map<int, Entry> resident_;
  std::list<int> lru_;  // most recently used first
  std::vector<int> want_;
  LruStats stats_;
  std::mutex load_mu_;  // one loader at a time
  std::condition_variable cv_;
  std::thread thread_;
  bool stop_ = false;
  core::Status thread_status_ = core::Ok();
};

}  // namespace pw::soi
