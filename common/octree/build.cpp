// oct-gen: bounds, then one distribution pass into spill chunks with the coarse levels sampled
// on the fly, then each chunk's subtree built in memory, several chunks at a time.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <optional>
#include <unordered_map>

#include "core/version.h"
#include "octree/build_internal.h"
#include "octree/builder.h"
#include "octree/input.h"

namespace pw::octree {

namespace fs = std::filesystem;
using core::Fail;
using namespace detail;

namespace {

constexpr int kMaxTopDepth = 6;
constexpr size_t kMinFlush = 4 << 10;  // smallest spill buffer of a cell, bytes

// A spill chunk: the points of one cell that the coarse levels did not keep. Records are
// [uint32 priority][model record]; in a file or in memory.
struct Spill {
  NodeKey key;
  uint64_t count = 0;
  std::vector<uint8_t> buf;  // memory mode: everything; file mode: unflushed tail
  std::string path;          // file mode
};

// Appends the buffered records of a file-mode spill to its file; the buffer keeps its capacity
// (the flush size, within the budget) for the next records.
core::Status FlushSpill(Spill& s) {
  if (s.buf.empty()) return core::Ok();
  int fd = ::open(s.path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return Fail(s.path, ": cannot create a spill file: ", std::strerror(errno));
  size_t done = 0;
  while (done < s.buf.size()) {
    ssize_t w = ::write(fd, s.buf.data() + done, s.buf.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      std::string e = std::strerror(errno);
      ::close(fd);
      return Fail(s.path, ": write failed: ", e);
    }
    done += size_t(w);
  }
  ::close(fd);
  s.buf.clear();
  return core::Ok();
}

// Reads a spill chunk block by block (65536 records of S bytes; in memory: all at once):
// fn(records, count).
core::Status ForSpillBlocks(const Spill& s, size_t S,
                            const std::function<core::Status(const uint8_t*, size_t)>& fn) {
  if (s.path.empty()) return fn(s.buf.data(), s.count);  // in memory
  int fd = ::open(s.path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return Fail(s.path, ": cannot open a spill file: ", std::strerror(errno));
  std::vector<uint8_t> block(S * 65536);
  uint64_t left = s.count;
  while (left > 0) {
    size_t want = static_cast<size_t>(std::min<uint64_t>(left, 65536)) * S, got = 0;
    while (got < want) {
      ssize_t r = ::read(fd, block.data() + got, want - got);
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) {
        ::close(fd);
        return Fail(s.path, ": spill file ended early");
      }
      got += size_t(r);
    }
    core::Status st = fn(block.data(), want / S);
    if (!st.ok()) {
      ::close(fd);
      return st;
    }
    left -= want / S;
  }
  ::close(fd);
  return core::Ok();
}

// Sends records of one cell down through its coarse levels: each coarse node keeps the
// `capacity` records of smallest priority among those reaching it (a uniform sample of its
// cell minus what its ancestors kept); the others land in the chunk of their cell at
// base.level + depth.
class Distributor {
 public:
  Distributor(const Grid& g, const NodeKey& base, int depth, uint32_t capacity, size_t rec_bytes,
              bool in_memory, std::string spill_dir, size_t flush_bytes, std::string* spill_prefix)
      : g_(g),
        base_(base),
        depth_(depth),
        cap_(capacity),
        R_(rec_bytes),
        S_(rec_bytes + 4),
        in_memory_(in_memory),
        dir_(std::move(spill_dir)),
        flush_(flush_bytes),
        prefix_(spill_prefix ? *spill_prefix : std::string("c")) {
    cell_path_.assign(size_t{1} << (3 * depth_), -1);
    cur_.assign(S_, 0);
    tmp_.assign(S_, 0);
  }

  core::Status Put(uint32_t u, const uint8_t* rec) {
    std::memcpy(cur_.data(), &u, 4);
    CopyRecord(cur_.data() + 4, rec, R_);
    return Descend(cur_.data());
  }
  // The same for a spill-layout record [uint32 priority][model record].
  core::Status PutSpilled(const uint8_t* srec) { return Descend(srec); }

  // Flushes the chunks, writes the coarse nodes, and returns the chunks.
  core::Result<std::vector<Spill>> Finish(NodeSink& sink, uint64_t seed) {
    for (auto& s : spills_) {
      PW_TRY(Flush(s));
      if (!in_memory_) Release(s.buf);
    }
    for (auto& up : uppers_) {
      std::vector<uint32_t> idx(up.heap.size());
      for (size_t k = 0; k < idx.size(); ++k) idx[k] = up.heap[k].second;
      std::sort(idx.begin(), idx.end());
      Shuffle(idx.data(), idx.size(), KeySeed(seed, up.key));
      PW_TRY(sink.Emit(up.key, up.recs.data(), S_, 4, idx.data(), idx.size()));
      Release(up.recs);
      Release(up.heap);
    }
    return std::move(spills_);
  }

 private:
  struct Upper {
    NodeKey key;
    std::vector<uint8_t> recs;                        // slots of S_ bytes
    std::vector<std::pair<uint32_t, uint32_t>> heap;  // (priority, slot), max-heap
  };
  struct Path {
    std::array<int32_t, kMaxTopDepth + 2> upper{};
    int32_t spill = -1;
  };

  int32_t PathOf(const IVec3& q) {
    NodeKey cell = g_.KeyOf(q, base_.level + depth_);
    uint64_t rx = cell.x - (uint64_t(base_.x) << depth_),
             ry = cell.y - (uint64_t(base_.y) << depth_),
             rz = cell.z - (uint64_t(base_.z) << depth_);
    size_t dense = size_t(rx | (ry << depth_) | (rz << (2 * depth_)));
    int32_t& slot = cell_path_[dense];
    if (slot >= 0) return slot;
    Path p;
    for (int l = 0; l < depth_; ++l) {
      NodeKey k = g_.KeyOf(q, base_.level + l);
      auto it = upper_index_.find(k);
      if (it == upper_index_.end()) {
        it = upper_index_.emplace(k, static_cast<int32_t>(uppers_.size())).first;
        uppers_.push_back(Upper{k, {}, {}});
      }
      p.upper[l] = it->second;
    }
    p.spill = static_cast<int32_t>(spills_.size());
    Spill s;
    s.key = cell;
    if (!in_memory_) s.path = dir_ + "/" + prefix_ + "-" + ToString(cell) + ".spill";
    spills_.push_back(std::move(s));
    paths_.push_back(p);
    slot = static_cast<int32_t>(paths_.size() - 1);
    return slot;
  }

  // `rec` is the [u][record] travelling down: the caller's, or cur_ once it evicted one.
  core::Status Descend(const uint8_t* rec) {
    uint32_t u;
    std::memcpy(&u, rec, 4);
    int from_level = 0;
    for (;;) {
      IVec3 q = RecordLayout::Q(rec + 4);
      if (!g_.InRoot(q) || !g_.Contains(base_, q))
        return Fail("octree: a point fell outside its chunk ", ToString(base_),
                    " (internal error)");
      const Path& p = paths_[PathOf(q)];
      bool moved = false;
      for (int l = from_level; l < depth_; ++l) {
        Upper& up = uppers_[p.upper[l]];
        if (up.heap.size() < cap_) {
          uint32_t slot = static_cast<uint32_t>(up.heap.size());
          size_t at = up.recs.size();
          up.recs.resize(at + S_);
          CopyRecord(up.recs.data() + at, rec, S_);
          up.heap.emplace_back(u, slot);
          std::push_heap(up.heap.begin(), up.heap.end());
          return core::Ok();
        }
        if (u < up.heap.front().first) {
          // Swap: the new record takes the slot of the largest priority, which travels on.
          std::pop_heap(up.heap.begin(), up.heap.end());
          uint32_t slot = up.heap.back().second;
          uint8_t* dst = up.recs.data() + size_t(slot) * S_;
          CopyRecord(tmp_.data(), dst, S_);
          CopyRecord(dst, rec, S_);
          up.heap.back() = {u, slot};
          std::push_heap(up.heap.begin(), up.heap.end());
          std::swap(cur_, tmp_);
          rec = cur_.data();
          std::memcpy(&u, rec, 4);
          from_level = l + 1;
          moved = true;
          break;
        }
      }
      if (moved) continue;  // the evicted record may lie in another cell: recompute its path
      Spill& s = spills_[p.spill];
      size_t at = s.buf.size();
      if (!in_memory_ && s.buf.capacity() < flush_ + S_) s.buf.reserve(flush_ + S_);
      s.buf.resize(at + S_);
      CopyRecord(s.buf.data() + at, rec, S_);
      ++s.count;
      if (!in_memory_ && s.buf.size() >= flush_) PW_TRY(Flush(s));
      return core::Ok();
    }
  }

  core::Status Flush(Spill& s) {
    if (in_memory_) return core::Ok();
    return FlushSpill(s);
  }

  const Grid& g_;
  NodeKey base_;
  int depth_;
  uint32_t cap_;
  size_t R_, S_;
  bool in_memory_;
  std::string dir_;
  size_t flush_;
  std::string prefix_;
  std::vector<int32_t> cell_path_;
  std::vector<Path> paths_;
  std::vector<Upper> uppers_;
  std::unordered_map<NodeKey, int32_t, NodeKeyHash> upper_index_;
  std::vector<Spill> spills_;
  std::vector<uint8_t> cur_, tmp_;
};

struct GenContext {
  const Grid& g;
  const RecordLayout& layout;
  uint32_t capacity;
  uint64_t seed;
  uint64_t chunk_limit;  // points a worker may hold in memory
  uint64_t memory;
  int threads;
  std::string spill_dir;
  NodeSink& sink;
  std::atomic<uint64_t>& built;
  std::atomic<uint64_t>& respilled;
  uint64_t total;
  const core::ProgressFn& progress;
  std::mutex& progress_mu;
};

// min_depth: coarse levels wanted anyway (so that several workers get chunks).
int TopDepth(uint64_t n, uint64_t chunk_limit, uint32_t cap, size_t S, uint64_t memory,
             int max_depth, int min_depth = 0) {
  int d = std::min(min_depth, max_depth);
  while (d < max_depth && d<kMaxTopDepth&& double(n) / std::pow(4.0, d)> double(chunk_limit) / 2)
    ++d;
  // Keep the coarse nodes' samples within a quarter of the budget, and the cells' spill
  // buffers (at least kMinFlush bytes each) within another.
  while (d > 1 && (std::pow(8.0, d) - 1) / 7 * cap * (S + 8) > double(memory) / 4) --d;
  while (d > 1 && std::pow(8.0, d) * kMinFlush > double(memory) / 4) --d;
  return d;
}

// A worker's buffers, kept from chunk to chunk (the largest chunks come first).
struct WorkerScratch {
  ScratchBuffer spill;
  BuildScratch build;
};

// The chunk's records: in memory already, or read from its spill file into `into`.
core::Result<const uint8_t*> LoadSpill(const Spill& s, size_t S, ScratchBuffer& into) {
  if (s.path.empty()) return s.buf.data();
  const size_t want = size_t(s.count) * S;
  uint8_t* dst = into.Get(want);
  int fd = ::open(s.path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return Fail(s.path, ": cannot open a spill file: ", std::strerror(errno));
  size_t got = 0;
  for (;;) {
    // One byte more than expected, so a longer file is noticed.
    uint8_t extra;
    ssize_t r = got < want ? ::read(fd, dst + got, want - got) : ::read(fd, &extra, 1);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) {
      std::string e = std::strerror(errno);
      ::close(fd);
      return Fail(s.path, ": read failed: ", e);
    }
    if (r == 0) break;
    got += size_t(r);
    if (got > want) break;
  }
  ::close(fd);
  if (got != want)
    return Fail(s.path, ": spill file holds ", got > want ? "more than " : "", std::to_string(got),
                " bytes, expected ", std::to_string(want));
  return static_cast<const uint8_t*>(dst);
}

// A chunk at the depth cap (a cell one quantisation step wide) is one node that keeps all its
// points, however many. When they exceed a worker's share of the budget, the node is written
// in pieces: from memory in the order BuildSubtree gives (a Fisher-Yates shuffle of indices);
// from a spill file in a random order made out of core: every record draws one of B buckets
// uniformly at random, the buckets go to files, and each is shuffled in memory and appended in
// turn (random labels, then a uniform shuffle within each label: a uniform permutation).
core::Status BuildDeepLeaf(Spill& s, GenContext& cx, WorkerScratch& ws) {
  const size_t S = cx.layout.bytes + 4, R = cx.layout.bytes;
  constexpr size_t kPiece = 65536;
  const uint64_t seed = KeySeed(cx.seed, s.key);
  if (s.path.empty()) {
    if (s.count > std::numeric_limits<uint32_t>::max())
      return Fail("octree: node ", ToString(s.key),
                  ": more than 2^32 points in one in-memory chunk");
    auto* idx = reinterpret_cast<uint32_t*>(ws.build.idx.Get(size_t(s.count) * sizeof(uint32_t)));
    for (size_t k = 0; k < s.count; ++k) idx[k] = static_cast<uint32_t>(k);
    Shuffle(idx, size_t(s.count), seed);
    const uint8_t* src = s.buf.data() + 4;
    PW_TRY(
        cx.sink.EmitStream(s.key, s.count, kPiece, [&](uint8_t* out, uint64_t first, size_t count) {
          for (size_t k = 0; k < count; ++k)
            CopyRecord(out + k * R, src + size_t(idx[first + k]) * S, R);
          return core::Ok();
        }));
    Release(s.buf);
    return core::Ok();
  }
  const uint64_t per_bucket = std::max<uint64_t>(1, cx.chunk_limit / 2);
  const size_t buckets = static_cast<size_t>((s.count + per_bucket - 1) / per_bucket);
  const size_t flush =
      std::clamp<size_t>(size_t(cx.memory / 4 / cx.threads) / buckets, kMinFlush, 1 << 20);
  std::vector<Spill> parts(buckets);
  for (size_t j = 0; j < buckets; ++j) {
    parts[j].key = s.key;
    parts[j].path = s.path + "." + std::to_string(j);
  }
  uint64_t state = SplitMix(seed ^ 0xB0C4E7ull);
  core::Status scattered = ForSpillBlocks(s, S, [&](const uint8_t* recs, size_t n) -> core::Status {
    for (size_t k = 0; k < n; ++k) {
      state = SplitMix(state);
      Spill& p = parts[static_cast<size_t>(((state >> 32) * uint64_t(buckets)) >> 32)];
      if (p.buf.capacity() < flush + S) p.buf.reserve(flush + S);
      size_t at = p.buf.size();
      p.buf.resize(at + S);
      CopyRecord(p.buf.data() + at, recs + k * S, S);
      ++p.count;
      if (p.buf.size() >= flush) PW_TRY(FlushSpill(p));
    }
    return core::Ok();
  });
  if (!scattered.ok()) return scattered;
  for (auto& p : parts) {
    PW_TRY(FlushSpill(p));
    Release(p.buf);
  }
  std::filesystem::remove(s.path);
  // Bucket `cur` (records [cur_start, cur_start + cur_n) of the node) is loaded and shuffled.
  size_t cur = 0;
  bool loaded = false;
  uint64_t cur_start = 0, cur_n = 0;
  const uint8_t* recs = nullptr;
  uint32_t* idx = nullptr;
  auto load = [&](size_t j) -> core::Status {
    Spill& p = parts[j];
    cur_n = p.count;
    if (p.count == 0) return core::Ok();
    if (p.count > std::numeric_limits<uint32_t>::max())
      return Fail("octree: node ", ToString(s.key), ": more than 2^32 points in one bucket");
    PW_TRY_ASSIGN(recs, LoadSpill(p, S, ws.spill));
    std::filesystem::remove(p.path);
    idx = reinterpret_cast<uint32_t*>(ws.build.idx.Get(size_t(p.count) * sizeof(uint32_t)));
    for (size_t k = 0; k < p.count; ++k) idx[k] = static_cast<uint32_t>(k);
    Shuffle(idx, size_t(p.count), SplitMix(seed ^ (uint64_t(j) + 1)));
    return core::Ok();
  };
  return cx.sink.EmitStream(
      s.key, s.count, kPiece, [&](uint8_t* out, uint64_t first, size_t count) -> core::Status {
        for (size_t k = 0; k < count;) {
          while (!loaded || first + k >= cur_start + cur_n) {
            if (loaded) {
              cur_start += cur_n;
              ++cur;
            }
            if (cur >= parts.size())
              return Fail("octree: node ", ToString(s.key),
                          ": buckets hold too few points (internal error)");
            PW_TRY(load(cur));
            loaded = true;
          }
          size_t take =
              static_cast<size_t>(std::min<uint64_t>(count - k, cur_start + cur_n - (first + k)));
          for (size_t t = 0; t < take; ++t)
            CopyRecord(out + (k + t) * R, recs + 4 + size_t(idx[first + k + t - cur_start]) * S, R);
          k += take;
        }
        return core::Ok();
      });
}

core::Status ProcessSpill(Spill& s, GenContext& cx, WorkerScratch& ws) {
  size_t S = cx.layout.bytes + 4;
  if (s.count == 0) return core::Ok();  // every point reaching the cell stayed in a coarse node
  if (s.key.level >= cx.g.log2 && s.count > cx.chunk_limit) {
    PW_TRY(BuildDeepLeaf(s, cx, ws));
    uint64_t done = cx.built += s.count;
    if (cx.progress) {
      std::lock_guard<std::mutex> lock(cx.progress_mu);
      cx.progress({"building", done, cx.total, "points"});
    }
    return core::Ok();
  }
  if (s.count <= cx.chunk_limit || s.key.level >= cx.g.log2) {
    PW_TRY_ASSIGN(const uint8_t* recs, LoadSpill(s, S, ws.spill));
    if (!s.path.empty()) std::filesystem::remove(s.path);
    PW_TRY(BuildSubtree(s.key, recs, S, 4, s.count, cx.capacity, cx.seed, cx.g, cx.sink, ws.build));
    Release(s.buf);
    uint64_t done = cx.built += s.count;
    if (cx.progress) {
      std::lock_guard<std::mutex> lock(cx.progress_mu);
      cx.progress({"building", done, cx.total, "points"});
    }
    return core::Ok();
  }
  // Too large for memory: split this cell once more through its own coarse levels (files),
  // within the worker's share of the budget (its buffers are not needed meanwhile).
  ++cx.respilled;
  ws = WorkerScratch{};
  const uint64_t share = cx.memory / uint64_t(cx.threads);
  int depth = std::max(
      1, TopDepth(s.count, cx.chunk_limit, cx.capacity, S, share, cx.g.log2 - s.key.level));
  std::string prefix = "r" + ToString(s.key);
  size_t cells = size_t{1} << (3 * depth);
  size_t flush = std::clamp<size_t>(size_t(share / 4) / cells, kMinFlush, 1 << 20);
  std::vector<Spill> subs;
  {
    // Gone before the sub-chunks are built: the recursion holds no distributor's buffers.
    Distributor d(cx.g, s.key, depth, cx.capacity, cx.layout.bytes, false, cx.spill_dir, flush,
                  &prefix);
    core::Status distributed =
        ForSpillBlocks(s, S, [&](const uint8_t* recs, size_t n) -> core::Status {
          for (size_t k = 0; k < n; ++k) PW_TRY(d.PutSpilled(recs + k * S));
          return core::Ok();
        });
    if (!distributed.ok()) return distributed;
    if (!s.path.empty()) std::filesystem::remove(s.path);
    Release(s.buf);
    uint64_t before = cx.sink.points();
    PW_TRY_ASSIGN(subs, d.Finish(cx.sink, cx.seed));
    cx.built += cx.sink.points() - before;
  }
  for (auto& sub : subs) PW_TRY(ProcessSpill(sub, cx, ws));
  return core::Ok();
}

}  // namespace

core::Result<BuildSummary> BuildModel(const std::vector<InputSpec>& inputs,
                                      const std::string& out_dir, const BuildOptions& opt) {
  auto t0 = std::chrono::steady_clock::now();
  if (inputs.empty()) return Fail("oct-gen: no input");
  if (opt.capacity == 0) return Fail("oct-gen: --capacity must be at least 1");
  if (!(opt.resolution > 0) || !std::isfinite(opt.resolution))
    return Fail("oct-gen: --resolution must be a positive number");
  std::error_code ec;
  if (fs::exists(out_dir, ec) && !opt.overwrite)
    return Fail(out_dir, ": already exists (pass --force to replace it)");
  // An existing model is replaced by a new generation committed inside it (readers see the old
  // model or the new one, never neither); anything else in the way is moved aside at the end.
  std::optional<ModelLock> lock;
  if (IsModelDir(out_dir)) {
    PW_TRY_ASSIGN(ModelLock l, ModelLock::Acquire(out_dir));
    lock.emplace(std::move(l));
  }
  const uint64_t memory = opt.memory ? opt.memory : DefaultMemoryBudget();
  const int threads = ThreadCount(opt.threads);
  if (inputs.size() > 65535) return Fail("oct-gen: at most 65535 inputs");

  // 1. Bounds, counts, attributes (from headers where they are complete and trusted).
  std::vector<InputStats> stats;
  core::Box3d bounds;
  uint64_t total = 0;
  uint32_t attrs = io::kScanIndex;
  Metadata m;
  for (const auto& in : inputs) {
    PW_TRY_ASSIGN(InputStats st, ScanInput(in, opt.trust_header_bounds, opt.progress, total, 0));
    bounds.extend(st.bounds);
    total += st.count;
    attrs |= st.attributes & kStoredAttributes;
    stats.push_back(st);
  }
  const RecordLayout layout = RecordLayout::For(attrs);

  // 2. The grid: origin at whole metres below the bounds, a cube of 2^L steps that holds
  //    every point strictly inside its max faces (so that the root can grow later).
  Grid g;
  g.resolution = opt.resolution;
  if (opt.grid) {
    g.origin = opt.grid->origin;
    g.cube_min = opt.grid->cube_min;
    g.log2 = opt.grid->cube_log2;
    if (g.log2 < 0 || g.log2 > kMaxCubeLog2) return Fail("oct-gen: grid cube_log2 out of range");
  } else if (!bounds.empty()) {
    double unit = std::max(1.0, opt.resolution);
    g.origin = {std::floor(bounds.min.x / unit) * unit, std::floor(bounds.min.y / unit) * unit,
                std::floor(bounds.min.z / unit) * unit};
    IVec3 lo = g.Quantize(bounds.min), hi = g.Quantize(bounds.max);
    int64_t extent = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
    g.log2 = 0;
    while (g.log2 < 40 && (int64_t{1} << g.log2) <= extent) ++g.log2;
    g.cube_min = lo;
  }
  if (g.log2 > kMaxCubeLog2)
    return Fail("oct-gen: the input spans more than 2^32 steps of ", std::to_string(opt.resolution),
                " m; use a coarser --resolution");
  for (int a = 0; a < 3; ++a)
    if (g.cube_min[a] < INT32_MIN || g.cube_min[a] + (int64_t{1} << g.log2) > INT32_MAX)
      return Fail("oct-gen: the input spans more than the 32-bit range of ",
                  std::to_string(opt.resolution),
                  " m steps around its origin; use a coarser --resolution");

  // 3. Output directory (renamed into place at the end), locked while this build runs; the
  //    temporary directories of killed builds of the same model go first.
  BuildSummary sum;
  PW_TRY_ASSIGN(sum.removed_temp_dirs, RemoveStaleTempDirs(out_dir));
  std::string tmp_dir = TempDirOf(out_dir, ::getpid());
  fs::remove_all(tmp_dir, ec);
  fs::create_directories(tmp_dir, ec);
  if (ec) return Fail(tmp_dir, ": cannot create: ", ec.message());
  PW_TRY_ASSIGN(ModelLock tmp_lock, LockTempDir(tmp_dir));
  std::string spill_dir = opt.temp_dir.empty()
                              ? tmp_dir + "/spill"
                              : opt.temp_dir + "/pw-spill-" + std::to_string(::getpid());
  fs::create_directories(spill_dir, ec);
  if (ec) return Fail(spill_dir, ": cannot create: ", ec.message());
  struct Cleanup {
    std::string a, b;
    bool keep = false;
    ~Cleanup() {
      std::error_code e;
      fs::remove_all(b, e);
      if (!keep) fs::remove_all(a, e);
    }
  } cleanup{tmp_dir, spill_dir};

  PW_TRY_ASSIGN(PackWriter pack, PackWriter::Open(tmp_dir, 0, 0));
  NodeSink sink(g, layout, pack);
  const size_t S = layout.bytes + 4;
  const uint64_t per_point = 3 * layout.bytes + 12;  // spill record, shuffled copy, scratch, index
  // Each worker's share of the budget must hold a chunk of a node's capacity, and (to split a
  // chunk again) a root and its eight children within a quarter; with less per worker, fewer
  // workers share it.
  const double need = std::max(double(opt.capacity + 1) * double(per_point) / 0.55,
                               36.0 * opt.capacity * double(S + 8));
  if (double(memory) < need)
    return Fail("oct-gen: --memory ", std::to_string(memory >> 10),
                " KiB is too small for --capacity ", std::to_string(opt.capacity),
                ": it needs at least ", std::to_string(uint64_t(need) / 1024 + 1), " KiB");
  const int workers = std::max(1, std::min<int>(threads, int(double(memory) / need)));
  const uint64_t chunk_limit =
      std::max<uint64_t>(opt.capacity + 1, uint64_t(double(memory) * 0.55 / workers / per_point));
  const bool in_memory = double(total) * (S + 8) <= double(memory) * 0.3;
  // An input that fits one chunk still gets one coarse level when it is large enough to keep
  // several workers busy (whatever their number, so that it does not change the model).
  const int min_depth = total >= 64ull * opt.capacity ? 1 : 0;
  int depth = TopDepth(total, chunk_limit, opt.capacity, S, memory, g.log2, min_depth);
  size_t max_cells = size_t{1} << (3 * depth);
  size_t flush = std::clamp<size_t>(size_t(memory / 4) / max_cells, kMinFlush, 4 << 20);
  Distributor dist(g, NodeKey{}, depth, opt.capacity, layout.bytes, in_memory, spill_dir, flush,
                   nullptr);

  // Three chunks in flight, each a PointChunk (positions in double, attributes) and its
  // prepared records: about 1/16 of the budget at most.
  const size_t read_points = std::clamp<size_t>(
      size_t(memory / 16 / (3 * (sizeof(core::Vec3d) + 32 + S))), 4096, size_t{1} << 18);

  // 4. Distribution pass.
  //    The reading thread quantises and encodes each chunk into [priority][record]s (and
  //    checks it); this thread only sends the records down the coarse levels.
  IntensityHistogram intensities;
  IVec3 tight_lo{}, tight_hi{};
  bool tight_any = false;
  uint64_t index = 0;
  uint16_t scan_base = 0;
  for (size_t f = 0; f < inputs.size(); ++f) {
    const InputSpec& in = inputs[f];
    uint64_t seen = 0;
    const uint64_t index_base = index;
    auto prepare = [&, f, index_base](const io::PointChunk& c, uint64_t first,
                                      PreparedChunk& out) -> core::Status {
      out.records.resize(c.size() * S);
      out.any = false;
      for (size_t i = 0; i < c.size(); ++i) {
        IVec3 q = g.Quantize(c.position[i]);
        if (!g.InRoot(q)) {
          char b[160];
          std::snprintf(b, sizeof b, "(%.6f, %.6f, %.6f)", c.position[i].x, c.position[i].y,
                        c.position[i].z);
          return Fail(in.name, ": point ", std::to_string(first + i), ": position ", b,
                      stats[f].from_header ? " lies outside the bounds its header declares"
                                           : " lies outside the model's cube");
        }
        uint8_t* r = out.records.data() + i * S;
        const uint64_t at = index_base + first + i;
        uint32_t u = static_cast<uint32_t>(SplitMix(opt.seed ^ (at * 0x9E3779B97F4A7C15ull)) >> 32);
        std::memcpy(r, &u, 4);
        layout.Encode(c, i, q, scan_base, r + 4);
        for (int a = 0; a < 3; ++a) {
          out.lo[a] = out.any ? std::min(out.lo[a], q[a]) : q[a];
          out.hi[a] = out.any ? std::max(out.hi[a], q[a]) : q[a];
        }
        out.any = true;
      }
      return core::Ok();
    };
    auto consume = [&](const io::PointChunk& c, uint64_t, const PreparedChunk& p) -> core::Status {
      for (size_t i = 0; i < c.size(); ++i) PW_TRY(dist.PutSpilled(p.records.data() + i * S));
      if (layout.attributes & io::kIntensity)  // the stored value: 0 for inputs without it
        for (size_t i = 0; i < c.size(); ++i)
          intensities.Add(c.has(io::kIntensity) ? c.intensity[i] : 0.f);
      if (p.any)
        for (int a = 0; a < 3; ++a) {
          tight_lo[a] = tight_any ? std::min(tight_lo[a], p.lo[a]) : p.lo[a];
          tight_hi[a] = tight_any ? std::max(tight_hi[a], p.hi[a]) : p.hi[a];
        }
      tight_any = tight_any || p.any;
      index += c.size();
      seen += c.size();
      if (opt.progress) opt.progress({"distributing", index, total, "points"});
      return core::Ok();
    };
    core::Status streamed = StreamInput(in, prepare, consume, read_points);
    if (!streamed.ok()) return streamed.error();
    PW_TRY(RecordInputScans(in, stats[f], seen, m, "oct-gen"));
    scan_base = static_cast<uint16_t>(m.scans.size());
  }
  PW_TRY_ASSIGN(std::vector<Spill> spills, dist.Finish(sink, opt.seed));
  std::sort(spills.begin(), spills.end(),
            [](const Spill& a, const Spill& b) { return a.count > b.count; });

  // 5. Chunks in parallel.
  std::atomic<uint64_t> built{sink.points()}, respilled{0};
  std::mutex progress_mu;
  GenContext cx{g,         layout, opt.capacity, opt.seed,  chunk_limit, memory,       workers,
                spill_dir, sink,   built,        respilled, total,       opt.progress, progress_mu};
  std::vector<WorkerScratch> scratch(static_cast<size_t>(workers));
  core::Status parallel = (ParallelForWorkers(spills.size(), workers, [&](size_t i, int w) {
    return ProcessSpill(spills[i], cx, scratch[size_t(w)]);
  }));
  scratch.clear();  // the workers' buffers are not needed any more
  if (!parallel.ok()) return parallel.error();
  PW_TRY(pack.Sync());
  CommitFaultPoint("pack-fsync");

  // 6. Hierarchy and metadata, then the whole directory into place (or, over an existing
  //    model, the pack into it and a new generation committed there).
  std::vector<Node> nodes = sink.Take();
  if (nodes.empty()) {  // an empty model still has a root
    nodes.push_back(Node{});
  }
  PW_TRY(FinalizeHierarchy(nodes, g));
  // World() is monotonic in q, so the world bounds of the integer bounds are the tight bounds.
  if (tight_any) m.bounds = core::Box3d(g.World(tight_lo), g.World(tight_hi));
  m.origin = g.origin;
  m.resolution = g.resolution;
  m.cube_min = g.cube_min;
  m.cube_log2 = g.log2;
  m.cube = g.Cube();
  m.attributes = layout.attributes;
  m.record_bytes = layout.bytes;
  m.total_points = index;
  m.node_capacity = opt.capacity;
  m.generator = std::string("pw-prep ") + core::Version();
  m.generation = 1;
  m.packs = {PackFile{0, pack.size()}};
  m.seed = opt.seed;
  m.memory_budget = memory;
  SetIntensityStats(m, intensities);
  fs::remove_all(spill_dir, ec);
  if (lock) {
    PW_TRY_ASSIGN(std::string text, ReadWholeFile(out_dir + "/" + kMetadataFile));
    PW_TRY_ASSIGN(Metadata old, ParseMetadata(text, out_dir + "/" + kMetadataFile));
    {
      auto cleaned = CleanLeftovers(out_dir, old);
      if (!cleaned.ok()) return cleaned.error();
    }
    uint32_t pack_index = 0;
    for (const auto& p : old.packs) pack_index = std::max(pack_index, p.index + 1);
    const std::string from = tmp_dir + "/" + PackName(0);
    const std::string to = out_dir + "/" + PackName(pack_index);
    if (::rename(from.c_str(), to.c_str()) != 0)
      return Fail(to, ": cannot move the new pack file into the model: ", std::strerror(errno));
    PW_TRY(FsyncDir(out_dir));
    for (auto& n : nodes) n.file = pack_index;
    m.packs = {PackFile{pack_index, pack.size()}};
    m.generation = old.generation + 1;
    PW_TRY(CommitGeneration(out_dir, m, nodes));
    if (old.hierarchy_file != m.hierarchy_file) fs::remove(out_dir + "/" + old.hierarchy_file, ec);
    for (const auto& p : old.packs)
      if (p.index != pack_index) fs::remove(out_dir + "/" + PackName(p.index), ec);
  } else {
    PW_TRY(CommitGeneration(tmp_dir, m, nodes));
    if (fs::exists(out_dir, ec)) {  // not a model: nobody reads it as one
      std::string old = out_dir + ".old-" + std::to_string(::getpid());
      fs::rename(out_dir, old, ec);
      if (ec) return Fail(out_dir, ": cannot move the old directory aside: ", ec.message());
      fs::rename(tmp_dir, out_dir, ec);
      if (ec) return Fail(out_dir, ": cannot rename the new model into place: ", ec.message());
      fs::remove_all(old, ec);
    } else {
      fs::rename(tmp_dir, out_dir, ec);
      if (ec) return Fail(out_dir, ": cannot rename the new model into place: ", ec.message());
    }
    cleanup.keep = true;
    std::string parent = fs::absolute(out_dir).parent_path().string();
    PW_TRY(FsyncDir(parent));
  }

  sum.input_points = index;
  sum.total_points = index;
  sum.nodes = nodes.size();
  for (const auto& n : nodes) {
    if (n.is_leaf()) ++sum.leaves;
    sum.depth = std::max<int>(sum.depth, n.key.level);
  }
  sum.nodes_written = nodes.size();
  sum.bytes_written = pack.size();
  sum.spill_chunks = spills.size();
  sum.respilled = respilled.load();
  sum.generation = m.generation;
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

core::Result<BuildSummary> RebalanceModel(const std::string& dir, const BuildOptions& options) {
  if (!IsModelDir(dir)) return Fail(dir, ": not a model directory (no ", kMetadataFile, ")");
  BuildOptions o = options;
  {
    PW_TRY_ASSIGN(Model model, Model::Open(dir));
    const Metadata& md = model.metadata();
    o.capacity = md.node_capacity;
    o.resolution = md.resolution;
    o.seed = md.seed;
    o.grid = GridSpec{md.origin, md.cube_min, md.cube_log2};
  }
  o.overwrite = true;
  return BuildModel({FileInput(dir)}, dir, o);
}

}  // namespace pw::octree
