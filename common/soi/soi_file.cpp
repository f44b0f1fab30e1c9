#include "soi/soi_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>

#include "core/crc32c.h"
#include "core/file.h"

namespace pw::soi {
namespace {

constexpr char kMagic[8] = {'P', 'W', 'S', 'O', 'I', '\r', '\n', '\x1a'};
constexpr uint32_t kMaxNodes = 1u << 24;
constexpr uint32_t kMaxProxy = 1u << 24;
constexpr uint32_t kMaxFrame = 1u << 28;

std::string S(uint64_t v) { return std::to_string(v); }

class Out {
 public:
  std::vector<uint8_t> b;
  template <class T>
  void Put(T v) {
    uint8_t tmp[sizeof(T)];
    std::memcpy(tmp, &v, sizeof(T));  // the build is little-endian (docs/formats/soi.md)
    b.insert(b.end(), tmp, tmp + sizeof(T));
  }
  void Pad(size_t to) { b.resize(to, 0); }
};

class In {
 public:
  In(const uint8_t* p, size_t n) : p_(p), n_(n) {}
  template <class T>
  T Get() {
    T v{};
    if (pos_ + sizeof(T) <= n_) std::memcpy(&v, p_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  void Seek(size_t pos) { pos_ = pos; }

 private:
  const uint8_t* p_;
  size_t n_, pos_ = 0;
};

// Node indices in pre-order from `root` (the order frames are stored and decoded in).
std::vector<int> PreOrder(const std::vector<SoiNode>& nodes, int root) {
  std::vector<int> order, stack{root};
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    order.push_back(i);
    for (int k = 1; k >= 0; --k)
      if (nodes[size_t(i)].tree.child[k] >= 0) stack.push_back(nodes[size_t(i)].tree.child[k]);
  }
  return order;
}

}  // namespace

Tree SoiIndex::AsTree() const {
  Tree t;
  t.root = int(header.root);
  t.levels = header.levels;
  for (const auto& n : nodes) {
    t.nodes.push_back(n.tree);
    if (n.tree.leaf()) t.distinct.push_back(n.tree.view);
  }
  return t;
}

core::Status WriteSoi(const std::string& path, SoiIndex index,
                      const std::vector<std::vector<uint8_t>>& frames) {
  auto& nodes = index.nodes;
  if (frames.size() != nodes.size()) return core::Fail(path, ": one frame per node expected");
  const uint64_t node_offset = kSoiHeaderBytes;
  const uint64_t proxy_offset = node_offset + nodes.size() * kSoiNodeBytes + 4;
  const uint64_t proxy_bytes = index.proxy_vertices.size() * 24 + index.proxy_faces.size() * 12 + 4;
  const uint64_t data_offset = proxy_offset + proxy_bytes;
  // Frames in pre-order.
  const std::vector<int> order = PreOrder(nodes, int(index.header.root));
  uint64_t at = data_offset;
  for (int i : order) {
    auto& n = nodes[size_t(i)];
    const auto& f = frames[size_t(i)];
    n.offset = f.empty() ? 0 : at;
    n.size = uint32_t(f.size());
    n.crc = f.empty() ? 0 : core::Crc32c(f.data(), f.size());
    at += f.size();
  }
  const uint64_t file_bytes = at;
  const SoiHeader& h = index.header;
  Out o;
  o.b.insert(o.b.end(), kMagic, kMagic + 8);
  o.Put<uint32_t>(kSoiVersion);
  o.Put<uint32_t>(uint32_t(kSoiHeaderBytes));
  o.Put<uint32_t>((h.coding.lossless ? 1u : 0u) | (h.coding.subsample ? 2u : 0u));
  o.Put<uint32_t>(uint32_t(h.coding.quality));
  o.Put<uint32_t>(uint32_t(h.coding.residual_scale));
  o.Put<uint32_t>(uint32_t(h.levels));
  o.Put<uint32_t>(h.camera.model == OmniModel::kEquirectangular ? 0u : 1u);
  o.Put<uint32_t>(uint32_t(h.camera.width));
  o.Put<uint32_t>(uint32_t(h.camera.height));
  o.Put<uint32_t>(h.priority == Priority::kLength ? 0u : 1u);
  o.Put<double>(h.camera.max_zenith);
  o.Put<uint32_t>(h.input_views);
  o.Put<uint32_t>(uint32_t(nodes.size()));
  o.Put<uint32_t>(h.root);
  o.Put<uint32_t>(uint32_t(index.proxy_vertices.size()));
  o.Put<uint32_t>(uint32_t(index.proxy_faces.size()));
  o.Put<uint32_t>(h.flat_quality);
  o.Put<uint64_t>(node_offset);
  o.Put<uint64_t>(proxy_offset);
  o.Put<uint64_t>(data_offset);
  o.Put<uint64_t>(file_bytes);
  o.Put<uint64_t>(h.flat_bytes);
  o.Put<double>(h.flat_psnr);
  o.Put<double>(h.soi_psnr);
  o.Pad(kSoiHeaderBytes - 4);
  o.Put<uint32_t>(core::Crc32c(o.b.data(), kSoiHeaderBytes - 4));
  for (const auto& n : nodes) {
    o.Put<int32_t>(n.tree.parent);
    o.Put<int32_t>(n.tree.child[0]);
    o.Put<int32_t>(n.tree.child[1]);
    o.Put<int32_t>(n.tree.view);
    o.Put<int32_t>(n.tree.reference);
    o.Put<uint8_t>(uint8_t(n.tree.kind));
    o.Put<uint8_t>(0);
    o.Put<uint8_t>(0);
    o.Put<uint8_t>(0);
    o.Put<double>(n.pose.position.x);
    o.Put<double>(n.pose.position.y);
    o.Put<double>(n.pose.position.z);
    o.Put<double>(n.pose.heading);
    o.Put<uint64_t>(n.offset);
    o.Put<uint32_t>(n.size);
    o.Put<uint32_t>(n.crc);
  }
  o.Put<uint32_t>(core::Crc32c(o.b.data() + node_offset, nodes.size() * kSoiNodeBytes));
  for (const auto& v : index.proxy_vertices) {
    o.Put<double>(v.x);
    o.Put<double>(v.y);
    o.Put<double>(v.z);
  }
  for (const auto& f : index.proxy_faces)
    for (uint32_t k : f) o.Put<uint32_t>(k);
  o.Put<uint32_t>(core::Crc32c(o.b.data() + proxy_offset, proxy_bytes - 4));
  std::vector<std::string_view> parts;
  parts.reserve(order.size() + 1);
  parts.emplace_back(reinterpret_cast<const char*>(o.b.data()), o.b.size());
  for (int i : order)
    parts.emplace_back(reinterpret_cast<const char*>(frames[size_t(i)].data()),
                       frames[size_t(i)].size());
  return core::WriteFileAtomic(path, parts);
}

SoiReader::~SoiReader() {
  if (fd_ >= 0) ::close(fd_);
}

core::Status SoiReader::ReadAt(uint64_t offset, size_t size, uint8_t* out) const {
  if (offset > index_.file_bytes || size > index_.file_bytes - offset)
    return core::Fail("read past the end of the file");
  if (in_memory_) {
    if (offset + size > memory_.size()) return core::Fail("truncated");
    std::memcpy(out, memory_.data() + offset, size);
    return core::Ok();
  }
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::pread(fd_, out + done, size - done, off_t(offset + done));
    if (n <= 0) return core::Fail("truncated or unreadable at byte ", S(offset + done));
    done += size_t(n);
  }
  return core::Ok();
}

core::Result<std::unique_ptr<SoiReader>> SoiReader::Open(const std::string& path) {
  std::unique_ptr<SoiReader> r(new SoiReader());
  r->name_ = path;
  r->fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (r->fd_ < 0) return core::Fail(path, ": cannot open");
  const off_t end = ::lseek(r->fd_, 0, SEEK_END);
  if (end < 0) return core::Fail(path, ": cannot seek");
  r->index_.file_bytes = uint64_t(end);
  return Parse(std::move(r));
}

core::Result<std::unique_ptr<SoiReader>> SoiReader::FromMemory(std::string bytes,
                                                               const std::string& name) {
  std::unique_ptr<SoiReader> r(new SoiReader());
  r->name_ = name;
  r->memory_ = std::move(bytes);
  r->in_memory_ = true;
  r->index_.file_bytes = r->memory_.size();
  return Parse(std::move(r));
}

core::Result<std::unique_ptr<SoiReader>> SoiReader::Parse(std::unique_ptr<SoiReader> r) {
  const std::string& name = r->name_;
  const uint64_t actual = r->index_.file_bytes;
  if (actual < kSoiHeaderBytes)
    return core::Fail(name, ": header: truncated (", S(actual), " bytes, a header is ",
                      S(kSoiHeaderBytes), ")");
  std::vector<uint8_t> hb(kSoiHeaderBytes);
  if (auto s = r->ReadAt(0, kSoiHeaderBytes, hb.data()); !s)
    return core::Fail(name, ": header: ", s.error().message);
  if (std::memcmp(hb.data(), kMagic, 8) != 0)
    return core::Fail(name, ": not a SOI file (bad magic)");
  In in(hb.data(), hb.size());
  in.Seek(8);
  SoiHeader& h = r->index_.header;
  h.version = in.Get<uint32_t>();
  if (h.version != kSoiVersion)
    return core::Fail(name, ": header: version ", S(h.version), " (this build reads ",
                      S(kSoiVersion), ")");
  uint32_t crc = 0;
  std::memcpy(&crc, hb.data() + kSoiHeaderBytes - 4, 4);
  if (crc != core::Crc32c(hb.data(), kSoiHeaderBytes - 4))
    return core::Fail(name, ": header: checksum mismatch");
  if (in.Get<uint32_t>() != kSoiHeaderBytes) return core::Fail(name, ": header: bad header size");
  const uint32_t flags = in.Get<uint32_t>();
  if (flags > 3) return core::Fail(name, ": header: unknown flags");
  h.coding.lossless = flags & 1;
  h.coding.subsample = flags & 2;
  h.coding.quality = int(in.Get<uint32_t>());
  h.coding.residual_scale = int(in.Get<uint32_t>());
  h.levels = int(in.Get<uint32_t>());
  const uint32_t model = in.Get<uint32_t>();
  h.camera.width = int(in.Get<uint32_t>());
  h.camera.height = int(in.Get<uint32_t>());
  const uint32_t priority = in.Get<uint32_t>();
  h.camera.max_zenith = in.Get<double>();
  h.input_views = in.Get<uint32_t>();
  const uint32_t node_count = in.Get<uint32_t>();
  h.root = in.Get<uint32_t>();
  const uint32_t nv = in.Get<uint32_t>(), nf = in.Get<uint32_t>();
  h.flat_quality = in.Get<uint32_t>();
  const uint64_t node_offset = in.Get<uint64_t>(), proxy_offset = in.Get<uint64_t>();
  const uint64_t data_offset = in.Get<uint64_t>(), file_bytes = in.Get<uint64_t>();
  h.flat_bytes = in.Get<uint64_t>();
  h.flat_psnr = in.Get<double>();
  h.soi_psnr = in.Get<double>();
  if (model > 1 || priority > 1)
    return core::Fail(name, ": header: unknown camera model or priority");
  h.camera.model = model == 0 ? OmniModel::kEquirectangular : OmniModel::kCatadioptric;
  h.priority = priority == 0 ? Priority::kLength : Priority::kEnergy;
  if (auto s = Validate(h.camera); !s) return core::Fail(name, ": header: ", s.error().message);
  if (h.coding.quality < 1 || h.coding.quality > 100 || h.levels < 1 || h.levels > 64 ||
      (h.coding.residual_scale != 1 && h.coding.residual_scale != 2))
    return core::Fail(name, ": header: quality, levels or residual scale out of range");
  if (node_count == 0 || node_count > kMaxNodes || node_count % 2 == 0 || h.root >= node_count)
    return core::Fail(name, ": header: bad node count ", S(node_count), " or root");
  if (nv > kMaxProxy || nf > kMaxProxy) return core::Fail(name, ": header: proxy too large");
  const uint64_t proxy_bytes = uint64_t(nv) * 24 + uint64_t(nf) * 12 + 4;
  if (node_offset != kSoiHeaderBytes ||
      proxy_offset != node_offset + uint64_t(node_count) * kSoiNodeBytes + 4 ||
      data_offset != proxy_offset + proxy_bytes || file_bytes < data_offset)
    return core::Fail(name, ": header: inconsistent part offsets");
  if (file_bytes != actual)
    return core::Fail(name, ": ", actual < file_bytes ? "truncated" : "trailing bytes", ": ",
                      S(actual), " bytes, the header says ", S(file_bytes));
  r->index_.data_offset = data_offset;

  std::vector<uint8_t> nb(size_t(node_count) * kSoiNodeBytes + 4);
  if (auto s = r->ReadAt(node_offset, nb.size(), nb.data()); !s)
    return core::Fail(name, ": node table: ", s.error().message);
  std::memcpy(&crc, nb.data() + nb.size() - 4, 4);
  if (crc != core::Crc32c(nb.data(), nb.size() - 4))
    return core::Fail(name, ": node table: checksum mismatch");
  In ni(nb.data(), nb.size());
  auto& nodes = r->index_.nodes;
  nodes.resize(node_count);
  const int count = int(node_count);
  for (int i = 0; i < count; ++i) {
    SoiNode& n = nodes[size_t(i)];
    n.tree.parent = ni.Get<int32_t>();
    n.tree.child[0] = ni.Get<int32_t>();
    n.tree.child[1] = ni.Get<int32_t>();
    n.tree.view = ni.Get<int32_t>();
    n.tree.reference = ni.Get<int32_t>();
    const uint8_t kind = ni.Get<uint8_t>();
    ni.Get<uint8_t>();
    ni.Get<uint8_t>();
    ni.Get<uint8_t>();
    n.pose.position.x = ni.Get<double>();
    n.pose.position.y = ni.Get<double>();
    n.pose.position.z = ni.Get<double>();
    n.pose.heading = ni.Get<double>();
    n.offset = ni.Get<uint64_t>();
    n.size = ni.Get<uint32_t>();
    n.crc = ni.Get<uint32_t>();
    const std::string where = name + ": node " + S(uint64_t(i)) + ": ";
    if (kind > 2) return core::Fail(where, "unknown frame kind ", S(kind));
    n.tree.kind = FrameKind(kind);
    if (n.tree.parent < -1 || n.tree.parent >= count || n.tree.child[0] < -1 ||
        n.tree.child[0] >= count || n.tree.child[1] < -1 || n.tree.child[1] >= count ||
        n.tree.reference < -1 || n.tree.reference >= count || n.tree.view < 0 ||
        uint32_t(n.tree.view) >= std::max<uint32_t>(h.input_views, 1))
      return core::Fail(where, "link or view out of range");
    if (!core::IsFinite(n.pose.position) || !std::isfinite(n.pose.heading))
      return core::Fail(where, "pose is not finite");
    if (n.tree.kind == FrameKind::kReference) {
      if (n.size != 0 || n.offset != 0)
        return core::Fail(where, "a reference node with frame data");
    } else if (n.size == 0 || n.size > kMaxFrame || n.offset < data_offset ||
               n.offset > file_bytes || n.size > file_bytes - n.offset) {
      return core::Fail(where, "frame outside the data part");
    }
  }
  // Structure: a walk from the root reaches every node once.
  std::vector<uint8_t> seen(node_count, 0);
  std::vector<int> stack{int(h.root)};
  size_t visited = 0;
  if (nodes[h.root].tree.parent != -1)
    return core::Fail(name, ": node table: the root has a parent");
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    if (seen[size_t(i)])
      return core::Fail(name, ": node ", S(uint64_t(i)), ": reached twice (a cycle)");
    seen[size_t(i)] = 1;
    ++visited;
    for (int c : nodes[size_t(i)].tree.child) {
      if (c < 0) continue;
      if (nodes[size_t(c)].tree.parent != i)
        return core::Fail(name, ": node ", S(uint64_t(c)), ": parent link does not match");
      stack.push_back(c);
    }
  }
  if (visited != node_count)
    return core::Fail(name, ": node table: nodes not reachable from the root");
  Tree t = r->index_.AsTree();
  Tree roles = t;
  if ((node_count + 1) / 2 != t.distinct.size())
    return core::Fail(name, ": node table: ", S(t.distinct.size()), " leaves for ", S(node_count),
                      " nodes");
  AssignFrames(roles, h.levels);
  for (int i = 0; i < count; ++i) {
    if (roles.nodes[size_t(i)].kind != t.nodes[size_t(i)].kind ||
        roles.nodes[size_t(i)].reference != t.nodes[size_t(i)].reference)
      return core::Fail(name, ": node ", S(uint64_t(i)),
                        ": frame kind or reference does not match the tree");
    nodes[size_t(i)].tree.depth = roles.nodes[size_t(i)].depth;
  }
  if (auto s = CheckTree(roles); !s) return core::Fail(name, ": ", s.error().message);

  std::vector<uint8_t> pb(proxy_bytes);
  if (auto s = r->ReadAt(proxy_offset, pb.size(), pb.data()); !s)
    return core::Fail(name, ": proxy: ", s.error().message);
  std::memcpy(&crc, pb.data() + pb.size() - 4, 4);
  if (crc != core::Crc32c(pb.data(), pb.size() - 4))
    return core::Fail(name, ": proxy: checksum mismatch");
  In pi(pb.data(), pb.size());
  auto& pv = r->index_.proxy_vertices;
  auto& pf = r->index_.proxy_faces;
  pv.resize(nv);
  pf.resize(nf);
  for (auto& v : pv) {
    v.x = pi.Get<double>();
    v.y = pi.Get<double>();
    v.z = pi.Get<double>();
  }
  for (auto& f : pf)
    for (auto& k : f) k = pi.Get<uint32_t>();
  auto proxy = Proxy::Build(pv, pf);
  if (!proxy) return core::Fail(name, ": ", proxy.error().message);
  r->proxy_ = std::move(proxy).value();
  return r;
}

core::Result<std::vector<uint8_t>> SoiReader::ReadFrame(int node) const {
  if (node < 0 || size_t(node) >= index_.nodes.size())
    return core::Fail(name_, ": node ", std::to_string(node), ": no such node");
  const SoiNode& n = index_.nodes[size_t(node)];
  std::vector<uint8_t> out(n.size);
  if (n.size == 0) return out;
  if (auto s = ReadAt(n.offset, n.size, out.data()); !s)
    return core::Fail(name_, ": node ", S(uint64_t(node)), ": ", s.error().message);
  if (core::Crc32c(out.data(), out.size()) != n.crc)
    return core::Fail(name_, ": node ", S(uint64_t(node)), ": frame checksum mismatch");
  frame_bytes_read_ += out.size();
  Throttle(out.size());
  return out;
}

void SoiReader::Throttle(uint64_t bytes) const {
  const uint64_t rate = read_rate_.load();
  if (rate == 0 || bytes == 0) return;
  std::chrono::steady_clock::time_point until;
  {
    std::lock_guard<std::mutex> g(disk_mu_);
    const auto now = std::chrono::steady_clock::now();
    const auto busy = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(double(bytes) / double(rate)));
    disk_free_ = std::max(disk_free_, now) + busy;
    until = disk_free_;
  }
  std::this_thread::sleep_until(until);
}

int SoiReader::Owner(int node) const {
  while (index_.nodes[size_t(node)].tree.kind == FrameKind::kReference)
    node = index_.nodes[size_t(node)].tree.parent;
  return node;
}

core::Result<Pixels8> SoiReader::DecodeFrame(int node, const std::vector<uint8_t>& bytes,
                                             const Pixels8* reference) const {
  const SoiNode& n = index_.nodes[size_t(node)];
  const SoiHeader& h = index_.header;
  const std::string where = name_ + ": node " + S(uint64_t(node));
  if (n.tree.kind == FrameKind::kIntra)
    return DecodeIntra(bytes.data(), bytes.size(), h.camera.width, h.camera.height, h.coding,
                       where);
  if (n.tree.kind != FrameKind::kPredicted || !reference)
    return core::Fail(where, ": no frame of its own or no reference image");
  const Pose& ref_pose = index_.nodes[size_t(n.tree.reference)].pose;
  const Pixels8 pred =
      Warp(h.camera, *reference, ref_pose, n.pose, ProxyPoints(h.camera, n.pose, proxy_));
  return DecodeResidual(bytes.data(), bytes.size(), pred, h.coding, where);
}

core::Status SoiReader::DecodeAll(const std::function<void(int, const Pixels8&)>& fn) const {
  const auto& nodes = index_.nodes;
  std::vector<Pixels8> intra(nodes.size());
  const std::vector<int> order = PreOrder(nodes, int(index_.header.root));
  for (int i : order) {
    const auto& n = nodes[size_t(i)].tree;
    if (n.kind == FrameKind::kReference) continue;
    PW_TRY_ASSIGN(auto bytes, ReadFrame(i));
    const Pixels8* ref =
        n.kind == FrameKind::kPredicted ? &intra[size_t(Owner(n.reference))] : nullptr;
    PW_TRY_ASSIGN(auto img, DecodeFrame(i, bytes, ref));
    if (fn) fn(i, img);
    if (n.kind == FrameKind::kIntra) intra[size_t(i)] = std::move(img);
  }
  return core::Ok();
}

}  // namespace pw::soi
