// Pieces shared by BuildModel and AddToModel (not part of the public API).
#pragma once

#include <atomic>
#include <cstring>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/box.h"
#include "core/progress.h"
#include "core/result.h"
#include "octree/builder.h"
#include "octree/format.h"
#include "octree/stats.h"
#include "octree/store.h"

namespace pw::octree::detail {

inline uint64_t SplitMix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
uint64_t KeySeed(uint64_t seed, const NodeKey& k);
// Fisher-Yates with a splitmix64 stream seeded by `seed`.
void Shuffle(uint32_t* idx, size_t n, uint64_t seed);

// Frees a container's memory. `v = {}` does not: for a vector it is the assignment of an empty
// initializer list, which keeps the capacity, so buffers "freed" that way stay allocated (and
// resident) for the life of their owner.
template <class Container>
void Release(Container& v) {
  Container().swap(v);
}

// Copies one record of n bytes (n >= 8, e.g. a model record of 12 to 44 bytes) with two
// fixed-size, possibly overlapping moves instead of a library call per record.
inline void CopyRecord(uint8_t* dst, const uint8_t* src, size_t n) {
  if (n <= 16) {
    std::memcpy(dst, src, 8);
    std::memcpy(dst + n - 8, src + n - 8, 8);
  } else if (n <= 32) {
    std::memcpy(dst, src, 16);
    std::memcpy(dst + n - 16, src + n - 16, 16);
  } else if (n <= 64) {
    std::memcpy(dst, src, 32);
    std::memcpy(dst + n - 32, src + n - 32, 32);
  } else {
    std::memcpy(dst, src, n);
  }
}

// A byte buffer that keeps its memory between uses (no zero fill, no shrinking), so a worker
// touches its pages once instead of once per chunk; large ones ask for transparent huge pages
// (far fewer page faults).
class ScratchBuffer {
 public:
  ScratchBuffer() = default;
  ScratchBuffer(ScratchBuffer&& o) noexcept : p_(o.p_), cap_(o.cap_) { o.p_ = nullptr, o.cap_ = 0; }
  ScratchBuffer& operator=(ScratchBuffer&& o) noexcept;
  ~ScratchBuffer();
  uint8_t* Get(size_t n);
  size_t capacity() const { return cap_; }

 private:
  uint8_t* p_ = nullptr;
  size_t cap_ = 0;
};

// What BuildSubtree needs besides its input; one per worker, reused from chunk to chunk.
struct BuildScratch {
  ScratchBuffer a, b, idx;
};

// Writes nodes into a pack file (thread-safe) and collects their hierarchy records.
class NodeSink {
 public:
  NodeSink(const Grid& g, const RecordLayout& l, PackWriter& pack)
      : grid_(g), layout_(l), pack_(pack) {}
  // Writes records idx[0..n) (each `stride` bytes apart in `base`, the model record at
  // `rec_offset`) in that order as node `key`.
  core::Status Emit(const NodeKey& key, const uint8_t* base, size_t stride, size_t rec_offset,
                    const uint32_t* idx, size_t n);
  // Writes n dense records (record_bytes() each) as node `key`, in their order.
  core::Status EmitDense(const NodeKey& key, const uint8_t* recs, size_t n);
  // Writes node `key` of n records in pieces, for nodes larger than memory: fill(out, first,
  // count) puts records [first, first + count) of the node, in order, densely into `out`;
  // it is called with increasing `first`, for at most `piece` records at a time.
  using FillFn = std::function<core::Status(uint8_t* out, uint64_t first, size_t count)>;
  core::Status EmitStream(const NodeKey& key, uint64_t n, size_t piece, const FillFn& fill);
  std::vector<Node> Take();
  size_t record_bytes() const { return layout_.bytes; }
  uint64_t bytes() const { return bytes_.load(); }
  uint64_t points() const { return points_.load(); }

 private:
  // Tight bounds and spacing (from its first records, `first`) of a written node, the
  // counters, and the node into the list.
  void Finish(Node& node, const IVec3& lo, const IVec3& hi, const uint8_t* first);

  const Grid& grid_;
  const RecordLayout& layout_;
  PackWriter& pack_;
  std::mutex mu_;
  std::vector<Node> nodes_;
  std::atomic<uint64_t> bytes_{0}, points_{0};
};

// Builds the subtree rooted at `key` from n records: shuffles them, keeps `capacity` in each
// node and splits the rest among the octants; a node whose cell is one quantisation step wide
// keeps everything (the depth cap).
core::Status BuildSubtree(const NodeKey& key, const uint8_t* base, size_t stride, size_t rec_offset,
                          size_t n, uint32_t capacity, uint64_t seed, const Grid& g,
                          NodeSink& sink);
core::Status BuildSubtree(const NodeKey& key, const uint8_t* base, size_t stride, size_t rec_offset,
                          size_t n, uint32_t capacity, uint64_t seed, const Grid& g, NodeSink& sink,
                          BuildScratch& scratch);

// Runs fn(i) for i in [0, n) on `threads` threads; returns the first error.
core::Status ParallelFor(size_t n, int threads, const std::function<core::Status(size_t)>& fn);
// The same, with the index of the worker running it: fn(i, worker), worker in [0, threads).
core::Status ParallelForWorkers(size_t n, int threads,
                                const std::function<core::Status(size_t, int)>& fn);

struct InputStats {
  core::Box3d bounds;
  uint64_t count = 0;
  uint32_t attributes = 0;
  std::vector<io::ScanDesc> scans;  // as the input declares them (E57, models), else empty
  bool from_header = false;
};
// Bounds, count and attributes of an input: from its header when trusted and complete,
// otherwise by reading it (rejecting non-finite positions with the point index).
core::Result<InputStats> ScanInput(const InputSpec& in, bool trust_header,
                                   const core::ProgressFn& progress, uint64_t done_before,
                                   uint64_t total);
// Reads an input chunk by chunk (a background thread reads ahead), rejecting non-finite
// positions. fn(chunk, index of its first point).
core::Status StreamInput(const InputSpec& in,
                         const std::function<core::Status(const io::PointChunk&, uint64_t)>& fn);

// What a prepare step computes from a chunk on the reading thread: encoded records and the
// integer bounds of their positions.
struct PreparedChunk {
  std::vector<uint8_t> records;
  IVec3 lo{}, hi{};
  bool any = false;
};
using PrepareFn = std::function<core::Status(const io::PointChunk&, uint64_t, PreparedChunk&)>;
using ConsumeFn =
    std::function<core::Status(const io::PointChunk&, uint64_t, const PreparedChunk&)>;
// The same pipeline with a second stage: prepare(chunk, first, out) runs on the reading thread
// (so that decoding, checks and encoding overlap with the consumer), fn on the caller's. Errors
// of either stage are returned in input order. chunk_points: points per chunk (0: the default,
// 262144); at most three chunks are in flight.
core::Status StreamInput(const InputSpec& in, const PrepareFn& prepare, const ConsumeFn& fn,
                         size_t chunk_points = 0);

// After streaming an input: checks that `seen` points arrived (as its header declared or the
// first pass counted) and appends its scans to the metadata (those it declares, else the input
// itself). `where` names the model in the too-many-scans error.
core::Status RecordInputScans(const InputSpec& in, const InputStats& st, uint64_t seen, Metadata& m,
                              const std::string& where);

std::string BaseName(const std::string& path);
int ThreadCount(int requested);

}  // namespace pw::octree::detail
