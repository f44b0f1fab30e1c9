#include "octree/build_internal.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <filesystem>
#include <limits>
#include <memory>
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

core::Status NodeSink::Emit(const NodeKey& key, const uint8_t* base, size_t stride, size_t rec_offset,
                            const uint32_t* idx, size_t n) {
  const size_t R = layout_.bytes;
  std::vector<uint8_t> buf(n * R);
  IVec3 lo{std::numeric_limits<int64_t>::max(), std::numeric_limits<int64_t>::max(),
           std::numeric_limits<int64_t>::max()};
  IVec3 hi{std::numeric_limits<int64_t>::min(), std::numeric_limits<int64_t>::min(),
           std::numeric_limits<int64_t>::min()};
  for (size_t k = 0; k < n; ++k) {
    const uint8_t* r = base + size_t(idx[k]) * stride + rec_offset;
    std::memcpy(buf.data() + k * R, r, R);
    IVec3 q = RecordLayout::Q(r);
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], q[a]);
      hi[a] = std::max(hi[a], q[a]);
    }
  }
  Node node;
  node.key = key;
  node.point_count = n;
  node.bytes = buf.size();
  node.file = pack_.index();
  node.checksum = core::Crc32c(buf.data(), buf.size());
  if (n > 0) {
    node.tight = core::Box3d(grid_.World(lo), grid_.World(hi));
    PW_TRY_ASSIGN(node.offset, pack_.Append(buf.data(), buf.size()));
  }
  double side = double(grid_.Side(key.level)) * grid_.resolution;
  node.spacing = side / std::sqrt(double(std::max<size_t>(n, 1)));
  bytes_ += buf.size();
  points_ += n;
  std::lock_guard<std::mutex> lock(mu_);
  nodes_.push_back(node);
  return core::Ok();
}

core::Status NodeSink::EmitDense(const NodeKey& key, const uint8_t* recs, size_t n) {
  const size_t R = layout_.bytes;
  IVec3 lo{std::numeric_limits<int64_t>::max(), std::numeric_limits<int64_t>::max(),
           std::numeric_limits<int64_t>::max()};
  IVec3 hi{std::numeric_limits<int64_t>::min(), std::numeric_limits<int64_t>::min(),
           std::numeric_limits<int64_t>::min()};
  for (size_t k = 0; k < n; ++k) {
    IVec3 q = RecordLayout::Q(recs + k * R);
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], q[a]);
      hi[a] = std::max(hi[a], q[a]);
    }
  }
  Node node;
  node.key = key;
  node.point_count = n;
  node.bytes = n * R;
  node.file = pack_.index();
  node.checksum = core::Crc32c(recs, n * R);
  if (n > 0) {
    node.tight = core::Box3d(grid_.World(lo), grid_.World(hi));
    PW_TRY_ASSIGN(node.offset, pack_.Append(recs, n * R));
  }
  double side = double(grid_.Side(key.level)) * grid_.resolution;
  node.spacing = side / std::sqrt(double(std::max<size_t>(n, 1)));
  bytes_ += n * R;
  points_ += n;
  std::lock_guard<std::mutex> lock(mu_);
  nodes_.push_back(node);
  return core::Ok();
}

std::vector<Node> NodeSink::Take() {
  std::lock_guard<std::mutex> lock(mu_);
  return std::move(nodes_);
}

namespace {
// Records [0, n) of `a` (dense, R bytes each) are in random order. The node keeps the first
// `capacity`; the rest are split by octant (stable, so each child's run stays random) through
// the scratch buffer `b`, and each run becomes a child subtree.
core::Status BuildDense(const NodeKey& key, uint8_t* a, uint8_t* b, size_t n, size_t R, uint32_t capacity,
                        const Grid& g, NodeSink& sink) {
  if (n <= capacity || key.level >= g.log2) return sink.EmitDense(key, a, n);
  PW_TRY(sink.EmitDense(key, a, capacity));
  uint8_t* rest = a + size_t(capacity) * R;
  uint8_t* out = b + size_t(capacity) * R;
  size_t m = n - capacity;
  size_t count[8] = {};
  const int bit = g.log2 - key.level - 1;
  auto octant = [&](const uint8_t* r) {
    IVec3 q = RecordLayout::Q(r);
    return int(((g.Local(q, 0) >> bit) & 1) | (((g.Local(q, 1) >> bit) & 1) << 1) |
               (((g.Local(q, 2) >> bit) & 1) << 2));
  };
  for (size_t k = 0; k < m; ++k) ++count[octant(rest + k * R)];
  size_t start[9] = {};
  for (int o = 0; o < 8; ++o) start[o + 1] = start[o] + count[o];
  size_t fill[8];
  std::copy(start, start + 8, fill);
  for (size_t k = 0; k < m; ++k) {
    const uint8_t* r = rest + k * R;
    std::memcpy(out + (fill[octant(r)]++) * R, r, R);
  }
  std::memcpy(rest, out, m * R);
  for (int o = 0; o < 8; ++o) {
    if (count[o] == 0) continue;
    PW_TRY(BuildDense(ChildKey(key, o), rest + start[o] * R, out + start[o] * R, count[o], R, capacity, g, sink));
  }
  return core::Ok();
}
}  // namespace

core::Status BuildSubtree(const NodeKey& key, const uint8_t* base, size_t stride, size_t rec_offset,
                          size_t n, uint32_t capacity, uint64_t seed, const Grid& g, NodeSink& sink) {
  if (n == 0) return core::Ok();
  if (n > std::numeric_limits<uint32_t>::max())
    return Fail("octree: node ", ToString(key), ": more than 2^32 points in one in-memory chunk");
  std::vector<uint32_t> idx(n);
  for (size_t k = 0; k < n; ++k) idx[k] = static_cast<uint32_t>(k);
  Shuffle(idx.data(), n, KeySeed(seed, key));
  const size_t R = sink.record_bytes();
  // One random-access pass into shuffled dense order; everything after it reads sequentially.
  std::unique_ptr<uint8_t[]> a(new uint8_t[n * R]), b(new uint8_t[n * R]);
  for (size_t k = 0; k < n; ++k) std::memcpy(a.get() + k * R, base + size_t(idx[k]) * stride + rec_offset, R);
  idx = {};
  return BuildDense(key, a.get(), b.get(), n, R, capacity, g, sink);
}

core::Status ParallelFor(size_t n, int threads, const std::function<core::Status(size_t)>& fn) {
  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  std::mutex mu;
  std::optional<core::Error> first;
  auto work = [&] {
    for (;;) {
      if (failed.load()) return;
      size_t i = next.fetch_add(1);
      if (i >= n) return;
      core::Status s = fn(i);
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
  for (int k = 1; k < t; ++k) pool.emplace_back(work);
  work();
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
      return Fail(in.name, ": point ", std::to_string(first + i), ": position ", b, " is not finite");
    }
  return core::Ok();
}
}  // namespace

core::Result<InputStats> ScanInput(const InputSpec& in, bool trust_header, const core::ProgressFn& progress,
                                   uint64_t done_before, uint64_t total) {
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
  PW_TRY_ASSIGN(auto reader, in.open());
  // One reader thread fills at most two chunks ahead of the consumer.
  std::mutex mu;
  std::condition_variable cv;
  std::deque<io::PointChunk> full;
  std::vector<io::PointChunk> empty(3);
  bool done = false, stop = false;
  std::optional<core::Error> read_error;
  std::thread producer([&] {
    for (;;) {
      io::PointChunk c;
      {
        std::unique_lock<std::mutex> lock(mu);
        cv.wait(lock, [&] { return stop || !empty.empty(); });
        if (stop) break;
        c = std::move(empty.back());
        empty.pop_back();
      }
      auto got = reader->Read(c, kReadChunk);
      std::lock_guard<std::mutex> lock(mu);
      if (!got.ok()) {
        read_error = got.error();
        done = true;
      } else if (*got == 0) {
        done = true;
      } else {
        full.push_back(std::move(c));
      }
      cv.notify_all();
      if (done) break;
    }
  });
  uint64_t index = 0;
  core::Status result = core::Ok();
  for (;;) {
    io::PointChunk c;
    {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait(lock, [&] { return done || !full.empty(); });
      if (full.empty()) break;
      c = std::move(full.front());
      full.pop_front();
    }
    result = CheckFinite(in, c, index);
    if (result.ok()) result = fn(c, index);
    index += c.size();
    {
      std::lock_guard<std::mutex> lock(mu);
      empty.push_back(std::move(c));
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

core::Status RecordInputScans(const InputSpec& in, const InputStats& st, uint64_t seen,
                              Metadata& m, const std::string& where) {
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
