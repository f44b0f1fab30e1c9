#include "octree/build_internal.h"

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <limits>
#include <memory>
#include <new>
#include <optional>
#include <thread>

#include "core/crc32c.h"

namespace pw::octree {

uint64_t DefaultMemoryBudget() {
  long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  uint64_t phys = (pages > 0 && page > 0) ? uint64_t(pages) * uint64_t(page) : (4ull << 30);
  return std::min<uint64_t>(phys / 4, 1ull << 30);
}

namespace detail {

using core::Fail;

ScratchBuffer& ScratchBuffer::operator=(ScratchBuffer&& o) noexcept {
  if (this != &o) {
    std::free(p_);
    p_ = o.p_;
    cap_ = o.cap_;
    o.p_ = nullptr;
    o.cap_ = 0;
  }
  return *this;
}

ScratchBuffer::~ScratchBuffer() { std::free(p_); }

uint8_t* ScratchBuffer::Get(size_t n) {
  if (n <= cap_) return p_;
  std::free(p_);
  p_ = nullptr;
  cap_ = 0;
  constexpr size_t kHuge = size_t{2} << 20;
  if (n >= 2 * kHuge) {
    size_t bytes = (n + kHuge - 1) / kHuge * kHuge;
    p_ = static_cast<uint8_t*>(std::aligned_alloc(kHuge, bytes));
    if (p_) {
      ::madvise(p_, bytes, MADV_HUGEPAGE);  // advice only: without it, ordinary pages
      cap_ = bytes;
    }
  }
  if (!p_) {
    p_ = static_cast<uint8_t*>(std::malloc(std::max<size_t>(n, 1)));
    if (!p_) throw std::bad_alloc();
    cap_ = n;
  }
  return p_;
}

uint64_t KeySeed(uint64_t seed, const NodeKey& k) {
  return SplitMix(seed ^ SplitMix(NodeKeyHash{}(k) + k.level));
}

void Shuffle(uint32_t* idx, size_t n, uint64_t seed) {
  uint64_t s = seed;
  for (size_t i = n; i > 1; --i) {
    s = SplitMix(s);
    // Lemire's multiply-shift on 32 random bits (n < 2^32): bias below 2^-32 * n.
    size_t j = static_cast<size_t>(((s >> 32) * uint64_t(i)) >> 32);
    std::swap(idx[i - 1], idx[j]);
  }
}

namespace {

// Integer bounds of the positions of dense records (R bytes each).
struct QBounds {
  IVec3 lo{std::numeric_limits<int64_t>::max(), std::numeric_limits<int64_t>::max(),
           std::numeric_limits<int64_t>::max()};
  IVec3 hi{std::numeric_limits<int64_t>::min(), std::numeric_limits<int64_t>::min(),
           std::numeric_limits<int64_t>::min()};
  void Add(const uint8_t* recs, size_t n, size_t R) {
    for (size_t k = 0; k < n; ++k) {
      const IVec3 q = RecordLayout::Q(recs + k * R);
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], q[a]);
        hi[a] = std::max(hi[a], q[a]);
      }
    }
  }
};

}  // namespace

core::Status NodeSink::Emit(const NodeKey& key, const uint8_t* base, size_t stride,
                            size_t rec_offset, const uint32_t* idx, size_t n) {
  const size_t R = layout_.bytes;
  std::vector<uint8_t> buf(n * R);
  for (size_t k = 0; k < n; ++k)
    std::memcpy(buf.data() + k * R, base + size_t(idx[k]) * stride + rec_offset, R);
  return EmitDense(key, buf.data(), n);
}

core::Status NodeSink::EmitDense(const NodeKey& key, const uint8_t* recs, size_t n) {
  const size_t R = layout_.bytes;
  QBounds b;
  b.Add(recs, n, R);
  Node node;
  node.key = key;
  node.point_count = n;
  node.bytes = n * R;
  node.file = pack_.index();
  node.checksum = core::Crc32c(recs, n * R);
  node.block_crc = BlockChecksums::Of(recs, n, R);
  if (n > 0) {
    PW_TRY_ASSIGN(node.offset, pack_.Append(recs, n * R));
  }
  Finish(node, b.lo, b.hi, recs);
  return core::Ok();
}

core::Status NodeSink::EmitStream(const NodeKey& key, uint64_t n, size_t piece,
                                  const FillFn& fill) {
  const size_t R = layout_.bytes;
  piece = std::max<size_t>(piece, 1);
  std::vector<uint8_t> buf(static_cast<size_t>(std::min<uint64_t>(n, piece)) * R);
  QBounds b;
  Node node;
  node.key = key;
  node.point_count = n;
  node.bytes = n * R;
  node.file = pack_.index();
  node.offset = n > 0 ? pack_.Reserve(n * R) : 0;
  uint32_t crc = 0;
  BlockChecksums blocks(R);
  // The first records measure the spacing (MeasureSpacing), whatever the piece size.
  std::vector<uint8_t> sample(static_cast<size_t>(std::min<uint64_t>(n, kSpacingSample)) * R);
  for (uint64_t first = 0; first < n;) {
    size_t count = static_cast<size_t>(std::min<uint64_t>(n - first, piece));
    PW_TRY(fill(buf.data(), first, count));
    if (first * R < sample.size())
      std::memcpy(sample.data() + first * R, buf.data(),
                  std::min<size_t>(count * R, sample.size() - size_t(first) * R));
    b.Add(buf.data(), count, R);
    crc = core::Crc32c(buf.data(), count * R, crc);
    blocks.Add(buf.data(), count * R);
    PW_TRY(pack_.WriteAt(node.offset + first * R, buf.data(), count * R));
    first += count;
  }
  node.checksum = crc;
  node.block_crc = blocks.Take();
  Finish(node, b.lo, b.hi, sample.data());
  return core::Ok();
}

void NodeSink::Finish(Node& node, const IVec3& lo, const IVec3& hi, const uint8_t* first) {
  const uint64_t n = node.point_count;
  if (n > 0) node.tight = core::Box3d(grid_.World(lo), grid_.World(hi));
  node.spacing = NodeSpacing(grid_, node.key, first, n, layout_.bytes);
  bytes_ += node.bytes;
  points_ += n;
  std::lock_guard<std::mutex> lock(mu_);
  nodes_.push_back(node);
}

std::vector<Node> NodeSink::Take() {
  std::lock_guard<std::mutex> lock(mu_);
  return std::move(nodes_);
}

namespace {
// Records [0, n) of `a` (dense, R bytes each) are in random order. The node keeps the first
// `capacity`; the rest are split by octant (stable, so each child's run stays random) into the
// scratch buffer `b`, and each run becomes a child subtree (with the used part of `a` as its
// scratch).
core::Status BuildDense(const NodeKey& key, uint8_t* a, uint8_t* b, size_t n, size_t R,
                        uint32_t capacity, const Grid& g, NodeSink& sink) {
  if (n <= capacity || key.level >= g.log2) return sink.EmitDense(key, a, n);
  PW_TRY(sink.EmitDense(key, a, capacity));
  uint8_t* rest = a + size_t(capacity) * R;
  uint8_t* out = b + size_t(capacity) * R;
  size_t m = n - capacity;
  size_t count[8] = {};
  const int bit = g.log2 - key.level - 1;
  const int64_t last = (int64_t{1} << g.log2) - 1;
  const int64_t c0 = g.cube_min[0], c1 = g.cube_min[1], c2 = g.cube_min[2];
  // Grid::Local, inline: the root's max face folds into the last cell.
  auto octant = [&](const uint8_t* r) {
    int32_t q[3];
    std::memcpy(q, r, 12);
    int64_t x = std::min<int64_t>(q[0] - c0, last), y = std::min<int64_t>(q[1] - c1, last),
            z = std::min<int64_t>(q[2] - c2, last);
    return int(((x >> bit) & 1) | (((y >> bit) & 1) << 1) | (((z >> bit) & 1) << 2));
  };
  for (size_t k = 0; k < m; ++k) ++count[octant(rest + k * R)];
  size_t start[9] = {};
  for (int o = 0; o < 8; ++o) start[o + 1] = start[o] + count[o];
  size_t fill[8];
  std::copy(start, start + 8, fill);
  for (size_t k = 0; k < m; ++k) {
    const uint8_t* r = rest + k * R;
    CopyRecord(out + (fill[octant(r)]++) * R, r, R);
  }
  for (int o = 0; o < 8; ++o) {
    if (count[o] == 0) continue;
    PW_TRY(BuildDense(ChildKey(key, o), out + start[o] * R, rest + start[o] * R, count[o], R,
                      capacity, g, sink));
  }
  return core::Ok();
}
}  // namespace

core::Status BuildSubtree(const NodeKey& key, const uint8_t* base, size_t stride, size_t rec_offset,
                          size_t n, uint32_t capacity, uint64_t seed, const Grid& g,
                          NodeSink& sink) {
  BuildScratch scratch;
  return BuildSubtree(key, base, stride, rec_offset, n, capacity, seed, g, sink, scratch);
}

core::Status BuildSubtree(const NodeKey& key, const uint8_t* base, size_t stride, size_t rec_offset,
                          size_t n, uint32_t capacity, uint64_t seed, const Grid& g, NodeSink& sink,
                          BuildScratch& scratch) {
  if (n == 0) return core::Ok();
  if (n > std::numeric_limits<uint32_t>::max())
    return Fail("octree: node ", ToString(key), ": more than 2^32 points in one in-memory chunk");
  auto* idx = reinterpret_cast<uint32_t*>(scratch.idx.Get(n * sizeof(uint32_t)));
  for (size_t k = 0; k < n; ++k) idx[k] = static_cast<uint32_t>(k);
  Shuffle(idx, n, KeySeed(seed, key));
  const size_t R = sink.record_bytes();
  // One random-access pass into shuffled dense order (prefetched a few records ahead);
  // everything after it reads sequentially.
  uint8_t* a = scratch.a.Get(n * R);
  // The split buffer only when the root of the chunk splits.
  uint8_t* b = (n > capacity && key.level < g.log2) ? scratch.b.Get(n * R) : nullptr;
  const uint8_t* src = base + rec_offset;
  constexpr size_t kAhead = 16;
  for (size_t k = 0; k < n; ++k) {
    if (k + kAhead < n) __builtin_prefetch(src + size_t(idx[k + kAhead]) * stride);
    CopyRecord(a + k * R, src + size_t(idx[k]) * stride, R);
  }
  return BuildDense(key, a, b, n, R, capacity, g, sink);
}

core::Status ParallelFor(size_t n, int threads, const std::function<core::Status(size_t)>& fn) {
  return ParallelForWorkers(n, threads, [&](size_t i, int) { return fn(i); });
}

core::Status ParallelForWorkers(size_t n, int threads,
                                const std::function<core::Status(size_t, int)>& fn) {
  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  std::mutex mu;
  std::optional<core::Error> first;
  auto work = [&](int worker) {
    for (;;) {
      if (failed.load()) return;
      size_t i = next.fetch_add(1);
      if (i >= n) return;
      core::Status s = fn(i, worker);
      if (!s.ok()) {
        std::lock_guard<std::mutex> lock(mu);
        if (!first) first = s.error();
        failed = true;
        return;
      }
    }
  };
  int t = std::max(1, std::min<int>(threads, static_cast<int>(std::min<size_t>(n, 1024))));
  std::vector<std::thread> pool;
  for (int k = 1; k < t; ++k) pool.emplace_back(work, k);
  work(0);
  for (auto& th : pool) th.join();
  if (first) return *first;
  return core::Ok();
}

namespace {
constexpr size_t kReadChunk = 1 << 18;

core::Status CheckFinite(const InputSpec& in, const io::PointChunk& c, uint64_t first) {
  for (size_t i = 0; i < c.size(); ++i)
    if (!core::IsFinite(c.position[i])) {
      char b[160];
      std::snprintf(b, sizeof b, "(%g, %g, %g)", c.position[i].x, c.position[i].y, c.position[i].z);
      return Fail(in.name, ": point ", std::to_string(first + i), ": position ", b,
                  " is not finite");
    }
  return core::Ok();
}
}  // namespace

core::Result<InputStats> ScanInput(const InputSpec& in, bool trust_header,
                                   const core::ProgressFn& progress, uint64_t done_before,
                                   uint64_t total) {
  PW_TRY_ASSIGN(auto reader, in.open());
  const io::ScanInfo& info = reader->info();
  InputStats st;
  st.attributes = info.attributes;
  st.scans = info.scans;
  if (trust_header && info.count_known && !info.declared_bounds.empty() &&
      core::IsFinite(info.declared_bounds.min) && core::IsFinite(info.declared_bounds.max)) {
    st.bounds = info.declared_bounds;
    st.count = info.declared_points;
    st.from_header = true;
    return st;
  }
  io::PointChunk c;
  for (;;) {
    PW_TRY_ASSIGN(size_t got, reader->Read(c, kReadChunk));
    if (got == 0) break;
    PW_TRY(CheckFinite(in, c, st.count));
    for (const auto& p : c.position) st.bounds.extend(p);
    st.count += got;
    if (progress) progress({"scanning", done_before + st.count, total, "points"});
  }
  return st;
}

core::Status StreamInput(const InputSpec& in,
                         const std::function<core::Status(const io::PointChunk&, uint64_t)>& fn) {
  return StreamInput(
      in, nullptr,
      [&](const io::PointChunk& c, uint64_t first, const PreparedChunk&) { return fn(c, first); });
}

core::Status StreamInput(const InputSpec& in, const PrepareFn& prepare, const ConsumeFn& fn,
                         size_t chunk_points) {
  if (chunk_points == 0) chunk_points = kReadChunk;
  PW_TRY_ASSIGN(auto reader, in.open());
  // One reader thread reads, checks and prepares at most two chunks ahead of the consumer.
  struct Batch {
    io::PointChunk chunk;
    PreparedChunk prepared;
    uint64_t first = 0;
  };
  std::mutex mu;
  std::condition_variable cv;
  std::deque<Batch> full;
  std::vector<Batch> empty(3);
  bool done = false, stop = false;
  std::optional<core::Error> read_error;
  std::thread producer([&] {
    uint64_t index = 0;
    for (;;) {
      Batch b;
      {
        std::unique_lock<std::mutex> lock(mu);
        cv.wait(lock, [&] { return stop || !empty.empty(); });
        if (stop) break;
        b = std::move(empty.back());
        empty.pop_back();
      }
      auto got = reader->Read(b.chunk, chunk_points);
      core::Status checked = core::Ok();
      if (got.ok() && *got > 0) {
        b.first = index;
        checked = CheckFinite(in, b.chunk, index);
        if (checked.ok() && prepare) checked = prepare(b.chunk, index, b.prepared);
        index += b.chunk.size();
      }
      std::lock_guard<std::mutex> lock(mu);
      if (!got.ok()) {
        read_error = got.error();
        done = true;
      } else if (!checked.ok()) {
        read_error =
            checked.error();  // after the chunks before it, as if the consumer had found it
        done = true;
      } else if (*got == 0) {
        done = true;
      } else {
        full.push_back(std::move(b));
      }
      cv.notify_all();
      if (done) break;
    }
  });
  core::Status result = core::Ok();
  for (;;) {
    Batch b;
    {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait(lock, [&] { return done || !full.empty(); });
      if (full.empty()) break;
      b = std::move(full.front());
      full.pop_front();
    }
    result = fn(b.chunk, b.first, b.prepared);
    {
      std::lock_guard<std::mutex> lock(mu);
      empty.push_back(std::move(b));
      if (!result.ok()) stop = true;
    }
    cv.notify_all();
    if (!result.ok()) break;
  }
  {
    std::lock_guard<std::mutex> lock(mu);
    stop = true;
  }
  cv.notify_all();
  producer.join();
  if (!result.ok()) return result;
  if (read_error) return *read_error;
  return core::Ok();
}

core::Status RecordInputScans(const InputSpec& in, const InputStats& st, uint64_t seen, Metadata& m,
                              const std::string& where) {
  if (seen != st.count)
    return core::Fail(in.name, ": read ", std::to_string(seen), " points but ",
                      st.from_header ? "its header declares " : "the first pass counted ",
                      std::to_string(st.count));
  if (st.scans.empty()) {
    io::ScanDesc d;
    d.name = BaseName(in.name);
    d.points = seen;
    m.scans.push_back(d);
  } else {
    for (const auto& d : st.scans) m.scans.push_back(d);
  }
  if (m.scans.size() > 65536) return core::Fail(where, ": more than 65536 scans");
  return core::Ok();
}

std::string BaseName(const std::string& path) {
  std::string s = std::filesystem::path(path).filename().string();
  if (s.empty()) s = std::filesystem::path(path).parent_path().filename().string();
  return s.empty() ? path : s;
}

int ThreadCount(int requested) {
  if (requested > 0) return requested;
  unsigned h = std::thread::hardware_concurrency();
  return h ? static_cast<int>(h) : 2;
}

}  // namespace detail
}  // namespace pw::octree
