// oct-add: grow the root towards new points, route the new points through the existing
// hierarchy (in memory), rebuild only the nodes they reach, append their data to a pack file
// and commit a new generation with one rename (docs/formats/model.md, "Updates").
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <unordered_map>
#include <unordered_set>

#include "core/crc32c.h"
#include "octree/build_internal.h"
#include "octree/builder.h"

namespace pw::octree {

namespace fs = std::filesystem;
using core::Fail;
using namespace detail;

namespace {

struct Target {
  int kind = 0;  // 0: rebuild leaf `node`; 1: add to node `node` (it has room); 2: new child
  int32_t node = -1;
  int octant = 0;
  std::vector<uint32_t> points;  // indices into the batch
};

// Fills the coarse nodes a growing root created (empty until now) with a fair sample of their
// subtrees: each takes min(capacity, subtree) points, drawn from its children in proportion to
// their subtree counts (largest remainder), each child giving a uniform subset of its own points
// (a uniform sample of its subtree) and, when it gave its own points, refilling itself the same
// way from its children. A refill smaller than capacity / kRefillDivisor is skipped: that node is
// left with fewer points than before (docs/formats/model.md, "Updates").
constexpr uint64_t kRefillDivisor = 16;

class CoarseFiller {
 public:
  using ReadFn = std::function<core::Result<std::vector<uint8_t>>(const Node&)>;
  // Records [first, first + count) of a node, verified.
  using RangeFn =
      std::function<core::Result<std::vector<uint8_t>>(const Node&, uint64_t, uint64_t)>;
  // Nodes at levels below `grown_levels` are the grown ones: they are always refilled. A leaf
  // of more than `big_bytes` is never read whole when read_range is given (see Pull).
  CoarseFiller(std::vector<Node>& nodes, size_t record_bytes, uint32_t capacity, int grown_levels,
               uint64_t seed, ReadFn read, RangeFn read_range = nullptr,
               uint64_t big_bytes = UINT64_MAX)
      : nodes_(nodes),
        R_(record_bytes),
        cap_(capacity),
        grown_levels_(grown_levels),
        rng_(seed),
        read_(std::move(read)),
        read_range_(std::move(read_range)),
        big_bytes_(big_bytes) {
    sub_.resize(nodes.size());
    for (size_t i = 0; i < nodes.size(); ++i) sub_[i] = nodes[i].subtree_points;
  }

  // Node i (empty) takes min(capacity, its subtree) points from its children.
  core::Status Fill(int32_t i) {
    PW_TRY_ASSIGN(std::vector<uint8_t> * own, Records(i));
    const uint64_t n = own->size() / R_;
    const uint64_t want = std::min<uint64_t>(cap_ > n ? cap_ - n : 0, sub_[size_t(i)] - n);
    std::vector<uint8_t> got;
    PW_TRY(PullChildren(i, want, got));
    own->insert(own->end(), got.begin(), got.end());
    return core::Ok();
  }

  // Nodes whose records changed, with their new records.
  std::unordered_map<int32_t, std::vector<uint8_t>>& touched() { return cur_; }
  // Large leaves that gave records: how many of their first stored records they keep.
  const std::unordered_map<int32_t, uint64_t>& truncated() const { return kept_; }

 private:
  core::Result<std::vector<uint8_t>*> Records(int32_t i) {
    auto it = cur_.find(i);
    if (it != cur_.end()) return &it->second;
    std::vector<uint8_t> r;
    if (nodes_[size_t(i)].bytes > 0) {
      PW_TRY_ASSIGN(r, read_(nodes_[size_t(i)]));
    }
    return &cur_.emplace(i, std::move(r)).first->second;
  }

  uint64_t Next(uint64_t bound) {  // uniform in [0, bound)
    rng_ = SplitMix(rng_);
    return rng_ % bound;  // bias below bound / 2^64
  }

  // Appends k records, a uniform sample of the subtree of node i, to out and removes them there.
  core::Status Pull(int32_t i, uint64_t k, std::vector<uint8_t>& out) {
    k = std::min(k, sub_[size_t(i)]);
    if (k == 0) return core::Ok();
    const Node& nd = nodes_[size_t(i)];
    if (read_range_ && nd.is_leaf() && nd.bytes > big_bytes_ && !cur_.count(i)) {
      // A leaf too large for memory (at the depth cap) gives its last records: its stored order
      // is random, so they are a uniform sample, and what it keeps is a prefix of its records.
      auto it = kept_.try_emplace(i, nd.point_count).first;
      const uint64_t take = std::min(k, it->second);
      PW_TRY_ASSIGN(std::vector<uint8_t> tail, read_range_(nd, it->second - take, take));
      out.insert(out.end(), tail.begin(), tail.end());
      it->second -= take;
      sub_[size_t(i)] -= take;
      return core::Ok();
    }
    PW_TRY_ASSIGN(std::vector<uint8_t> * own, Records(i));
    uint64_t n = own->size() / R_;
    const uint64_t take = std::min(k, n);
    for (uint64_t t = 0; t < take; ++t) {  // partial Fisher-Yates: the chosen ones to the end
      uint64_t j = Next(n - t);
      uint64_t last = n - 1 - t;
      if (j != last)
        std::swap_ranges(own->begin() + ptrdiff_t(j * R_), own->begin() + ptrdiff_t((j + 1) * R_),
                         own->begin() + ptrdiff_t(last * R_));
    }
    out.insert(out.end(), own->end() - ptrdiff_t(take * R_), own->end());
    own->resize((n - take) * R_);
    const uint64_t below = sub_[size_t(i)] - n;
    const uint64_t rest = k - take;
    uint64_t refill = std::min(take, below - rest);
    if (refill < std::max<uint64_t>(1, cap_ / kRefillDivisor) &&
        nodes_[size_t(i)].key.level >= grown_levels_)
      refill = 0;
    if (rest + refill > 0) {
      std::vector<uint8_t> got;
      PW_TRY(PullChildren(i, rest + refill, got));
      // A random split of the drawn records between the caller and node i.
      const uint64_t m = got.size() / R_;
      for (uint64_t t = 0; t < rest && t < m; ++t) {
        uint64_t j = t + Next(m - t);
        if (j != t)
          std::swap_ranges(got.begin() + ptrdiff_t(t * R_), got.begin() + ptrdiff_t((t + 1) * R_),
                           got.begin() + ptrdiff_t(j * R_));
      }
      const uint64_t give = std::min(rest, m);
      out.insert(out.end(), got.begin(), got.begin() + ptrdiff_t(give * R_));
      PW_TRY_ASSIGN(own, Records(i));
      own->insert(own->end(), got.begin() + ptrdiff_t(give * R_), got.end());
    }
    sub_[size_t(i)] -= k;
    return core::Ok();
  }

  // Draws k records from the children's subtrees of node i, split in proportion to them.
  core::Status PullChildren(int32_t i, uint64_t k, std::vector<uint8_t>& out) {
    if (k == 0) return core::Ok();
    const Node& nd = nodes_[size_t(i)];
    uint64_t total = 0;
    for (int o = 0; o < 8; ++o)
      if (nd.children[o] >= 0) total += sub_[size_t(nd.children[o])];
    k = std::min(k, total);
    if (k == 0) return core::Ok();
    std::array<uint64_t, 8> share{};
    std::array<std::pair<double, int>, 8> frac{};
    uint64_t given = 0;
    for (int o = 0; o < 8; ++o) {
      frac[size_t(o)] = {-1.0, o};
      if (nd.children[o] < 0) continue;
      const uint64_t s = sub_[size_t(nd.children[o])];
      const double exact = double(k) * (double(s) / double(total));
      share[size_t(o)] = std::min<uint64_t>(s, uint64_t(std::floor(exact)));
      frac[size_t(o)] = {exact - std::floor(exact), o};
      given += share[size_t(o)];
    }
    for (int o = 0; given > k && o < 8; ++o)  // rounding of the doubles, if any
      while (given > k && share[size_t(o)] > 0) --share[size_t(o)], --given;
    std::sort(frac.begin(), frac.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    for (size_t r = 0; given < k && r < 8; ++r) {
      const int o = frac[r].second;
      if (nd.children[o] >= 0 && share[size_t(o)] < sub_[size_t(nd.children[o])])
        ++share[size_t(o)], ++given;
    }
    std::array<int32_t, 8> kids = nd.children;  // Pull may not invalidate it, but be safe
    for (int o = 0; o < 8; ++o)
      if (kids[size_t(o)] >= 0 && share[size_t(o)] > 0)
        PW_TRY(Pull(kids[size_t(o)], share[size_t(o)], out));
    return core::Ok();
  }

  std::vector<Node>& nodes_;
  size_t R_;
  uint32_t cap_;
  int grown_levels_;
  uint64_t rng_;
  ReadFn read_;
  RangeFn read_range_;
  uint64_t big_bytes_;
  std::vector<uint64_t> sub_;
  std::unordered_map<int32_t, std::vector<uint8_t>> cur_;
  std::unordered_map<int32_t, uint64_t> kept_;
};

// A leaf at the depth cap (its cell one step wide) keeps every point, however many: its old
// records are streamed from the pack file in pieces (checksum verified on the way) and merged
// with the new ones at random positions. A uniformly random interleaving of two uniformly
// shuffled sequences is a uniformly shuffled union, so every prefix stays a uniform sample,
// and memory stays at a few pieces whatever the leaf's size.
core::Status MergeDepthCapLeaf(const Node& nd, int fd, const std::string& where,
                               const uint8_t* batch, size_t R, const std::vector<uint32_t>& fresh,
                               uint64_t seed, NodeSink& sink) {
  constexpr size_t kPiece = 65536;
  std::vector<uint32_t> order(fresh);
  Shuffle(order.data(), order.size(), KeySeed(seed, nd.key));
  const uint64_t n_old = nd.point_count, n_new = order.size();
  std::vector<uint8_t> old_buf;
  uint64_t old_read = 0, old_used = 0, new_used = 0;  // records
  size_t old_at = 0;                                  // records of old_buf consumed
  uint32_t crc = 0;
  uint64_t rng = SplitMix(seed ^ 0x5eedcafeull);
  auto next_old = [&](uint8_t* out) -> core::Status {
    if (old_at * R >= old_buf.size()) {
      const size_t take = size_t(std::min<uint64_t>(kPiece, n_old - old_read));
      old_buf.resize(take * R);
      size_t done = 0;
      while (done < old_buf.size()) {
        ssize_t got = ::pread(fd, old_buf.data() + done, old_buf.size() - done,
                              off_t(nd.offset + old_read * R + done));
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0)
          return Fail(where, ": node ", ToString(nd.key), ": cannot read its data at offset ",
                      std::to_string(nd.offset + old_read * R + done),
                      got < 0 ? std::string(": ") + std::strerror(errno) : ": file truncated");
        done += size_t(got);
      }
      crc = core::Crc32c(old_buf.data(), old_buf.size(), crc);
      old_read += take;
      old_at = 0;
      if (old_read == n_old && crc != nd.checksum)
        return Fail(where, ": node ", ToString(nd.key), ": checksum mismatch");
    }
    std::memcpy(out, old_buf.data() + old_at * R, R);
    ++old_at;
    ++old_used;
    return core::Ok();
  };
  return sink.EmitStream(
      nd.key, n_old + n_new, kPiece, [&](uint8_t* out, uint64_t, size_t count) -> core::Status {
        for (size_t k = 0; k < count; ++k) {
          const uint64_t rem_old = n_old - old_used, rem_new = n_new - new_used;
          rng = SplitMix(rng);
          if (rem_new == 0 || (rem_old > 0 && rng % (rem_old + rem_new) < rem_old)) {
            PW_TRY(next_old(out + k * R));
          } else {
            std::memcpy(out + k * R, batch + size_t(order[new_used]) * R, R);
            ++new_used;
          }
        }
        return core::Ok();
      });
}

}  // namespace

core::Result<BuildSummary> AddToModel(const std::string& dir, const std::vector<InputSpec>& inputs,
                                      const BuildOptions& opt) {
  auto t0 = std::chrono::steady_clock::now();
  PW_TRY_ASSIGN(ModelLock lock, ModelLock::Acquire(dir));
  Metadata m;
  std::vector<Node> nodes;
  {
    PW_TRY_ASSIGN(Model model, Model::Open(dir));
    m = model.metadata();
    nodes = model.nodes();
  }
  {
    auto cleaned = CleanLeftovers(dir, m);
    if (!cleaned.ok()) return cleaned.error();
  }
  BuildSummary sum;
  PW_TRY_ASSIGN(sum.removed_temp_dirs, RemoveStaleTempDirs(dir));
  const uint64_t memory = opt.memory ? opt.memory : DefaultMemoryBudget();
  const int threads = ThreadCount(opt.threads);
  Grid g = Grid::Of(m);
  const RecordLayout layout = RecordLayout::For(m.attributes);
  const size_t R = layout.bytes;
  const uint32_t cap = m.node_capacity;

  // 1. New points' bounds.
  std::vector<InputStats> stats;
  core::Box3d nb;
  uint64_t total = 0;
  for (const auto& in : inputs) {
    PW_TRY_ASSIGN(InputStats st, ScanInput(in, opt.trust_header_bounds, opt.progress, total, 0));
    nb.extend(st.bounds);
    total += st.count;
    sum.dropped_attributes |= st.attributes & kStoredAttributes & ~m.attributes;
    stats.push_back(st);
  }
  if (m.scans.size() + inputs.size() > 65536) return Fail(dir, ": more than 65536 scans");

  // Coarse nodes the growth creates: no new point stops in them while routing (they would hold
  // only the newest points); they are filled from their subtrees after the add (CoarseFiller).
  std::unordered_set<NodeKey, NodeKeyHash> grown;
  // 2. Grow: while the new points do not lie strictly inside the root, double it towards them.
  if (!nb.empty()) {
    IVec3 lo = g.Quantize(nb.min), hi = g.Quantize(nb.max);
    IVec3 old_hi =
        m.bounds.empty() ? IVec3{INT64_MIN, INT64_MIN, INT64_MIN} : g.Quantize(m.bounds.max);
    for (;;) {
      int64_t side = int64_t{1} << g.log2;
      bool inside = true;
      for (int a = 0; a < 3; ++a)
        if (lo[a] < g.cube_min[a] || hi[a] >= g.cube_min[a] + side) inside = false;
      if (inside) break;
      if (g.log2 >= kMaxCubeLog2)
        return Fail(dir, ": the new points lie too far away: the root would exceed 2^32 steps");
      int octant = 0;
      IVec3 cmin = g.cube_min;
      for (int a = 0; a < 3; ++a) {
        if (lo[a] < g.cube_min[a]) {
          octant |= 1 << a;  // grow downwards: the old root becomes the upper half
          cmin[a] -= side;
        } else if (old_hi[a] >= g.cube_min[a] + side) {
          // Old points on the (inclusive) max face would fall outside the old root's octant.
          return Fail(dir,
                      ": the model has points on its root's max face; growing it upwards would "
                      "misplace them (rebuild it with oct-gen)");
        }
      }
      for (int a = 0; a < 3; ++a)
        if (cmin[a] < -(int64_t{1} << 40))
          return Fail(dir, ": growing the root would leave the range of the model's grid");
      std::unordered_set<NodeKey, NodeKeyHash> shifted;
      for (NodeKey k : grown) {
        k.x += uint32_t(octant & 1) << k.level;
        k.y += uint32_t((octant >> 1) & 1) << k.level;
        k.z += uint32_t((octant >> 2) & 1) << k.level;
        k.level = static_cast<uint8_t>(k.level + 1);
        shifted.insert(k);
      }
      grown = std::move(shifted);
      for (auto& n : nodes) {
        uint32_t shift = n.key.level;
        n.key.x += uint32_t(octant & 1) << shift;
        n.key.y += uint32_t((octant >> 1) & 1) << shift;
        n.key.z += uint32_t((octant >> 2) & 1) << shift;
        n.key.level = static_cast<uint8_t>(n.key.level + 1);
      }
      Node root;
      nodes.push_back(root);
      grown.insert(root.key);
      g.cube_min = cmin;
      g.log2 += 1;
      ++sum.growth_steps;
    }
  }
  PW_TRY(FinalizeHierarchy(nodes, g));

  // 3. Pack to append to, and readers for the old data.
  uint32_t last = 0;
  uint64_t last_bytes = 0;
  bool have = false;
  for (const auto& p : m.packs)
    if (!have || p.index > last) {
      last = p.index;
      last_bytes = p.bytes;
      have = true;
    }
  uint32_t target_pack = have && last_bytes < kPackLimitBytes ? last : (have ? last + 1 : 0);
  PW_TRY_ASSIGN(PackWriter pack,
                PackWriter::Open(dir, target_pack, target_pack == last && have ? last_bytes : 0));
  std::map<uint32_t, int> fds;
  struct FdCloser {
    std::map<uint32_t, int>& f;
    ~FdCloser() {
      for (auto& [i, fd] : f) ::close(fd);
    }
  } closer{fds};
  for (const auto& p : m.packs) {
    std::string path = dir + "/" + PackName(p.index);
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return Fail(path, ": cannot open: ", std::strerror(errno));
    fds[p.index] = fd;
  }
  auto fd_of = [&](uint32_t file) { return file == pack.index() ? pack.fd() : fds.at(file); };
  uint64_t garbage = m.garbage_bytes;

  // The intensity histogram of the model so far. A version 1 model has none and no measured
  // spacings, a version 2 one no block checksums: every node is read once to compute them (the
  // upgrade to the current version).
  IntensityHistogram intensities;
  const bool rechecksum = m.version < 3 || m.block_records != kBlockRecords;
  if (m.version < 2 || rechecksum) {
    for (size_t k = 0; k < nodes.size(); ++k) {
      Node& nd = nodes[k];
      if (nd.bytes == 0) {
        if (m.version < 2) nd.spacing = 0;
        nd.block_crc.clear();
        continue;
      }
      PW_TRY_ASSIGN(auto recs, ReadNodeBytes(fd_of(nd.file), nd, dir + "/" + PackName(nd.file)));
      if (m.version < 2) {
        nd.spacing = NodeSpacing(g, nd.key, recs.data(), nd.point_count, R);
        AddRecordIntensities(layout, recs.data(), size_t(nd.point_count), intensities);
      }
      if (rechecksum) nd.block_crc = BlockChecksums::Of(recs.data(), nd.point_count, R);
      if (opt.progress) opt.progress({"upgrading", k + 1, nodes.size(), "nodes"});
    }
  }
  if (m.version >= 2) AddIntensityStats(m, intensities);

  // 4. Batches of new points, each routed and applied.
  const uint64_t batch_limit =
      std::max<uint64_t>(cap + 1, uint64_t(double(memory) * 0.4 / (2 * R + 24)));
  std::vector<uint8_t> batch;
  uint64_t added = 0;
  core::Box3d tight = m.bounds;
  struct KeyCmp {
    bool operator()(const NodeKey& a, const NodeKey& b) const { return KeyLess(a, b); }
  };
  std::map<NodeKey, bool, KeyCmp> written;

  auto apply_batch = [&]() -> core::Status {
    size_t n = batch.size() / R;
    if (n == 0) return core::Ok();
    std::vector<uint32_t> order(n);
    for (size_t k = 0; k < n; ++k) order[k] = uint32_t(k);
    Shuffle(order.data(), n, SplitMix(opt.seed ^ m.generation ^ added));
    std::unordered_map<uint64_t, Target> targets;
    std::vector<uint32_t> taken(nodes.size(), 0);
    for (uint32_t k : order) {
      IVec3 q = RecordLayout::Q(batch.data() + size_t(k) * R);
      int32_t i = 0;
      for (;;) {
        Node& nd = nodes[i];
        if (nd.child_mask == 0) {
          Target& t = targets[uint64_t(i) * 16];
          t.kind = 0;
          t.node = i;
          t.points.push_back(k);
          break;
        }
        if (nd.point_count + taken[i] < cap && !grown.count(nd.key)) {
          ++taken[i];
          Target& t = targets[uint64_t(i) * 16 + 1];
          t.kind = 1;
          t.node = i;
          t.points.push_back(k);
          break;
        }
        int o = g.Octant(nd.key, q);
        if (nd.children[o] < 0) {
          Target& t = targets[uint64_t(i) * 16 + 8 + uint64_t(o)];
          t.kind = 2;
          t.node = i;
          t.octant = o;
          t.points.push_back(k);
          break;
        }
        i = nd.children[o];
      }
    }
    std::vector<Target*> list;
    for (auto& [id, t] : targets) list.push_back(&t);
    std::sort(list.begin(), list.end(), [](const Target* a, const Target* b) {
      return a->node != b->node   ? a->node < b->node
             : a->kind != b->kind ? a->kind < b->kind
                                  : a->octant < b->octant;
    });
    NodeSink sink(g, layout, pack);
    core::Status parallel = (ParallelFor(list.size(), threads, [&](size_t ti) -> core::Status {
      const Target& t = *list[ti];
      const Node& nd = nodes[t.node];
      if (t.kind == 0 && nd.key.level >= g.log2 && nd.bytes > 0)
        return MergeDepthCapLeaf(nd, fd_of(nd.file), dir + "/" + PackName(nd.file), batch.data(), R,
                                 t.points, SplitMix(opt.seed ^ (m.generation + 1) ^ added), sink);
      std::vector<uint8_t> recs;
      if (t.kind != 2 && nd.bytes > 0) {
        PW_TRY_ASSIGN(recs, ReadNodeBytes(fd_of(nd.file), nd, dir + "/" + PackName(nd.file)));
      }
      size_t old = recs.size() / R;
      recs.resize((old + t.points.size()) * R);
      for (size_t k = 0; k < t.points.size(); ++k)
        std::memcpy(recs.data() + (old + k) * R, batch.data() + size_t(t.points[k]) * R, R);
      size_t cnt = old + t.points.size();
      uint64_t seed = SplitMix(opt.seed ^ (m.generation + 1) ^ added);
      if (t.kind == 0) return BuildSubtree(nd.key, recs.data(), R, 0, cnt, cap, seed, g, sink);
      if (t.kind == 2)
        return BuildSubtree(ChildKey(nd.key, t.octant), recs.data(), R, 0, cnt, cap, seed, g, sink);
      std::vector<uint32_t> idx(cnt);
      for (size_t k = 0; k < cnt; ++k) idx[k] = uint32_t(k);
      Shuffle(idx.data(), cnt, KeySeed(seed, nd.key));
      return sink.Emit(nd.key, recs.data(), R, 0, idx.data(), cnt);
    }));
    if (!parallel.ok()) return parallel.error();
    std::vector<Node> fresh = sink.Take();
    std::unordered_map<NodeKey, int32_t, NodeKeyHash> index;
    for (size_t k = 0; k < nodes.size(); ++k) index.emplace(nodes[k].key, int32_t(k));
    for (Node& f : fresh) {
      written[f.key] = true;
      sum.bytes_written += f.bytes;
      auto it = index.find(f.key);
      if (it != index.end()) {
        garbage += nodes[it->second].bytes;
        nodes[it->second] = f;
      } else {
        nodes.push_back(f);
      }
    }
    added += n;
    batch.clear();
    PW_TRY(FinalizeHierarchy(nodes, g));
    if (opt.progress) opt.progress({"adding", added, total, "points"});
    return core::Ok();
  };

  // The reader's three chunks in flight (positions in double and attributes) within 1/16 of
  // the budget, as oct-gen's.
  const size_t read_points = std::clamp<size_t>(
      size_t(memory / 16 / (3 * (sizeof(core::Vec3d) + 32))), 4096, size_t{1} << 18);
  uint16_t scan_base = static_cast<uint16_t>(m.scans.size());
  for (size_t f = 0; f < inputs.size(); ++f) {
    const InputSpec& in = inputs[f];
    uint64_t seen = 0;
    core::Status streamed = (StreamInput(
        in, nullptr,
        [&](const io::PointChunk& c, uint64_t first, const PreparedChunk&) -> core::Status {
          for (size_t i = 0; i < c.size(); ++i) {
            IVec3 q = g.Quantize(c.position[i]);
            int64_t side = int64_t{1} << g.log2;
            bool ok = true;
            for (int a = 0; a < 3; ++a)
              if (q[a] < g.cube_min[a] || q[a] >= g.cube_min[a] + side || q[a] < INT32_MIN ||
                  q[a] > INT32_MAX)
                ok = false;
            if (!ok) {
              char b[160];
              std::snprintf(b, sizeof b, "(%.6f, %.6f, %.6f)", c.position[i].x, c.position[i].y,
                            c.position[i].z);
              return Fail(in.name, ": point ", std::to_string(first + i), ": position ", b,
                          " lies outside the bounds ",
                          stats[f].from_header ? "its header declares" : "first counted");
            }
            size_t at = batch.size();
            batch.resize(at + R);
            layout.Encode(c, i, q, scan_base, batch.data() + at);
            if (layout.attributes & io::kIntensity)
              intensities.Add(c.has(io::kIntensity) ? c.intensity[i] : 0.f);
            tight.extend(g.World(q));
            if (batch.size() / R >= batch_limit) PW_TRY(apply_batch());
          }
          seen += c.size();
          return core::Ok();
        },
        read_points));
    if (!streamed.ok()) return streamed.error();
    PW_TRY(RecordInputScans(in, stats[f], seen, m, dir));
    scan_base = static_cast<uint16_t>(m.scans.size());
  }
  PW_TRY(apply_batch());

  // 4b. The grown coarse nodes, deepest first, from their subtrees.
  if (!grown.empty()) {
    std::vector<NodeKey> order(grown.begin(), grown.end());
    std::sort(order.begin(), order.end(), [](const NodeKey& a, const NodeKey& b) {
      return a.level != b.level ? a.level > b.level : KeyLess(a, b);
    });
    // Records [first, first + count) of a node, read in whole verified blocks.
    auto read_range = [&](const Node& nd, uint64_t first,
                          uint64_t count) -> core::Result<std::vector<uint8_t>> {
      const uint32_t B = kBlockRecords;
      const uint64_t from = first / B * B;
      const uint64_t to = std::min(nd.point_count, BlockCount(first + count, B) * B);
      PW_TRY_ASSIGN(
          std::vector<uint8_t> blocks,
          ReadNodeBlocks(fd_of(nd.file), nd, dir + "/" + PackName(nd.file), B, R, from, to - from));
      const auto begin = blocks.begin() + ptrdiff_t((first - from) * R);
      return std::vector<uint8_t>(begin, begin + ptrdiff_t(count * R));
    };
    CoarseFiller filler(
        nodes, R, cap, sum.growth_steps, SplitMix(opt.seed ^ (m.generation + 1) ^ 0xc0a75e),
        [&](const Node& nd) {
          return ReadNodeBytes(fd_of(nd.file), nd, dir + "/" + PackName(nd.file));
        },
        rechecksum ? CoarseFiller::RangeFn() : CoarseFiller::RangeFn(read_range), memory / 8);
    std::unordered_map<NodeKey, int32_t, NodeKeyHash> index;
    for (size_t k = 0; k < nodes.size(); ++k) index.emplace(nodes[k].key, int32_t(k));
    for (const NodeKey& k : order) PW_TRY(filler.Fill(index.at(k)));
    NodeSink sink(g, layout, pack);
    std::vector<char> drop(nodes.size(), 0);
    for (auto& [i, recs] : filler.touched()) {
      const Node& nd = nodes[size_t(i)];
      size_t cnt = recs.size() / R;
      if (cnt == nd.point_count && nd.bytes == recs.size() &&
          core::Crc32c(recs.data(), recs.size()) == nd.checksum)
        continue;  // read, but given nothing and taking nothing
      if (cnt == 0 && nd.is_leaf()) {
        drop[size_t(i)] = 1;
        garbage += nd.bytes;
        continue;
      }
      std::vector<uint32_t> idx(cnt);
      for (size_t k = 0; k < cnt; ++k) idx[k] = uint32_t(k);
      Shuffle(idx.data(), cnt, KeySeed(SplitMix(opt.seed ^ (m.generation + 1)), nd.key));
      PW_TRY(sink.Emit(nd.key, recs.data(), R, 0, idx.data(), cnt));
    }
    // A large leaf that gave records is rewritten from the records it keeps, in pieces.
    for (const auto& [i, keep] : filler.truncated()) {
      const Node nd = nodes[size_t(i)];
      if (keep == nd.point_count) continue;
      if (keep == 0) {
        drop[size_t(i)] = 1;
        garbage += nd.bytes;
        continue;
      }
      PW_TRY(sink.EmitStream(nd.key, keep, kBlockRecords * 64,
                             [&](uint8_t* out, uint64_t first, size_t count) -> core::Status {
                               PW_TRY_ASSIGN(std::vector<uint8_t> recs,
                                             read_range(nd, first, count));
                               std::memcpy(out, recs.data(), recs.size());
                               return core::Ok();
                             }));
    }
    for (Node& f : sink.Take()) {
      const int32_t i = index.at(f.key);
      written[f.key] = true;
      sum.bytes_written += f.bytes;
      garbage += nodes[size_t(i)].bytes;
      nodes[size_t(i)] = f;
    }
    std::vector<Node> kept;
    kept.reserve(nodes.size());
    for (size_t k = 0; k < nodes.size(); ++k)
      if (!drop[k]) kept.push_back(nodes[k]);
    nodes = std::move(kept);
    PW_TRY(FinalizeHierarchy(nodes, g));
  }

  // 5. Compaction when most pack bytes are garbage (or when asked).
  uint64_t pack_total = 0;
  std::vector<PackFile> packs = m.packs;
  bool listed = false;
  for (auto& p : packs)
    if (p.index == pack.index()) {
      p.bytes = pack.size();
      listed = true;
    }
  if (!listed) packs.push_back(PackFile{pack.index(), pack.size()});
  for (const auto& p : packs) pack_total += p.bytes;
  std::vector<uint32_t> old_packs;
  if (opt.compact ||
      (pack_total > 0 && double(garbage) > kCompactGarbageFraction * double(pack_total))) {
    uint32_t fresh_index = 0;
    for (const auto& p : packs) fresh_index = std::max(fresh_index, p.index + 1);
    PW_TRY_ASSIGN(PackWriter out, PackWriter::Open(dir, fresh_index, 0));
    std::vector<uint8_t> piece;
    for (auto& nd : nodes) {
      if (nd.bytes == 0) continue;
      // Copied in pieces of at most kCopyPiece bytes (a depth-cap leaf may exceed memory),
      // the checksum verified on the way.
      constexpr uint64_t kCopyPiece = 4ull << 20;
      const std::string where = dir + "/" + PackName(nd.file);
      const int fd = fd_of(nd.file);
      const uint64_t at = out.Reserve(nd.bytes);
      uint32_t crc = 0;
      for (uint64_t done = 0; done < nd.bytes;) {
        piece.resize(size_t(std::min(kCopyPiece, nd.bytes - done)));
        size_t got = 0;
        while (got < piece.size()) {
          ssize_t r =
              ::pread(fd, piece.data() + got, piece.size() - got, off_t(nd.offset + done + got));
          if (r < 0 && errno == EINTR) continue;
          if (r <= 0)
            return Fail(where, ": node ", ToString(nd.key), ": cannot read its data at offset ",
                        std::to_string(nd.offset + done + got),
                        r < 0 ? std::string(": ") + std::strerror(errno) : ": file truncated");
          got += size_t(r);
        }
        crc = core::Crc32c(piece.data(), piece.size(), crc);
        PW_TRY(out.WriteAt(at + done, piece.data(), piece.size()));
        done += piece.size();
      }
      if (crc != nd.checksum)
        return Fail(where, ": node ", ToString(nd.key), ": checksum mismatch");
      nd.offset = at;
      nd.file = fresh_index;
    }
    PW_TRY(out.Sync());
    for (const auto& p : packs) old_packs.push_back(p.index);
    packs = {PackFile{fresh_index, out.size()}};
    garbage = 0;
    sum.compacted = true;
    sum.bytes_written += out.size();
  }
  PW_TRY(pack.Sync());
  CommitFaultPoint("pack-fsync");

  // 6. Commit the new generation.
  std::string old_hierarchy = m.hierarchy_file;
  m.generation += 1;
  m.packs = packs;
  m.garbage_bytes = garbage;
  m.total_points += added;
  m.bounds = tight;
  m.cube_min = g.cube_min;
  m.cube_log2 = g.log2;
  m.cube = g.Cube();
  m.memory_budget = memory;
  SetIntensityStats(m, intensities);
  PW_TRY(CommitGeneration(dir, m, nodes));
  std::error_code ec;
  fs::remove(dir + "/" + old_hierarchy, ec);
  for (uint32_t p : old_packs) fs::remove(dir + "/" + PackName(p), ec);

  sum.input_points = added;
  sum.total_points = m.total_points;
  sum.nodes = nodes.size();
  for (const auto& n : nodes) {
    if (n.is_leaf()) ++sum.leaves;
    sum.depth = std::max<int>(sum.depth, n.key.level);
  }
  sum.nodes_written = written.size();
  sum.generation = m.generation;
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

}  // namespace pw::octree
