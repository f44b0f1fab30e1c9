#include "octree/model.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <map>
#include <unordered_map>

#include "octree/format.h"
#include "octree/store.h"

namespace pw::octree {

using core::Fail;

size_t NodePoints::bytes() const {
  return sizeof(NodePoints) + local.capacity() * sizeof(core::Vec3f) +
         intensity.capacity() * sizeof(float) + color.capacity() * sizeof(io::Rgb16) +
         normal.capacity() * sizeof(core::Vec3f);
}

void NodePoints::Append(const NodePoints& tail) {
  local.insert(local.end(), tail.local.begin(), tail.local.end());
  intensity.insert(intensity.end(), tail.intensity.begin(), tail.intensity.end());
  color.insert(color.end(), tail.color.begin(), tail.color.end());
  normal.insert(normal.end(), tail.normal.begin(), tail.normal.end());
}

struct Model::Impl {
  std::string dir;
  Metadata meta;
  std::vector<Node> nodes;
  RecordLayout layout;
  Grid grid;
  std::map<uint32_t, int> fds;  // pack index -> fd
  std::unordered_map<NodeKey, int32_t, NodeKeyHash> index;
  mutable std::atomic<uint64_t> bytes_read{0};
  ~Impl() {
    for (auto& [i, fd] : fds) ::close(fd);
  }
  std::string PackPath(uint32_t i) const { return dir + "/" + PackName(i); }
};

Model::Model(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Model::Model(Model&&) noexcept = default;
Model& Model::operator=(Model&&) noexcept = default;
Model::~Model() = default;

core::Result<Model> Model::Open(const std::string& dir) {
  const std::string meta_path = dir + "/" + kMetadataFile;
  for (int attempt = 0;; ++attempt) {
    PW_TRY_ASSIGN(std::string text, ReadWholeFile(meta_path));
    auto r = OpenCommitted(dir, text);
    if (r.ok() || attempt >= 8) return r;
    auto again = ReadWholeFile(meta_path);
    if (!again.ok() || *again == text) return r;  // no commit in between: a real problem
  }
}

core::Result<Model> Model::OpenCommitted(const std::string& dir, const std::string& text) {
  auto impl = std::make_unique<Impl>();
  impl->dir = dir;
  std::string meta_path = dir + "/" + kMetadataFile;
  PW_TRY_ASSIGN(impl->meta, ParseMetadata(text, meta_path));
  Metadata& m = impl->meta;
  std::string hpath = dir + "/" + m.hierarchy_file;
  PW_TRY_ASSIGN(std::string hbytes, ReadWholeFile(hpath));
  if (hbytes.size() != m.hierarchy_bytes)
    return Fail(hpath, ": holds ", std::to_string(hbytes.size()), " bytes but ", kMetadataFile,
                " says ", std::to_string(m.hierarchy_bytes));
  auto hdata = reinterpret_cast<const uint8_t*>(hbytes.data());
  uint64_t gen = 0;
  int hversion = 0;
  PW_TRY_ASSIGN(impl->nodes,
                ParseHierarchy(hdata, hbytes.size(), hpath, &gen, &hversion, &m.block_records));
  if (hversion != m.version)
    return Fail(hpath, ": version ", std::to_string(hversion), " but ", kMetadataFile,
                " is version ", std::to_string(m.version));
  if (gen != m.generation)
    return Fail(hpath, ": generation ", std::to_string(gen), " but ", kMetadataFile, " is at ",
                std::to_string(m.generation));
  if (impl->nodes.size() != m.node_count)
    return Fail(hpath, ": ", std::to_string(impl->nodes.size()), " nodes but ", kMetadataFile,
                " says ", std::to_string(m.node_count));
  impl->grid = Grid::Of(m);
  impl->layout = RecordLayout::For(m.attributes);
  auto problems = LinkHierarchy(impl->nodes, impl->grid);
  if (!problems.empty()) return Fail(hpath, ": ", problems.front());
  // Version 1 stored no measured spacing: estimate it from the node's size and point count.
  if (m.version < 2)
    for (Node& n : impl->nodes) n.spacing = EstimatedNodeSpacing(impl->grid, n.key, n.point_count);
  uint64_t total = 0;
  std::map<uint32_t, uint64_t> committed;
  for (const auto& p : m.packs) committed[p.index] = p.bytes;
  for (size_t i = 0; i < impl->nodes.size(); ++i) {
    const Node& n = impl->nodes[i];
    total += n.point_count;
    if (n.bytes != n.point_count * impl->layout.bytes)
      return Fail(hpath, ": node ", ToString(n.key), " claims ", std::to_string(n.point_count),
                  " points but ", std::to_string(n.bytes), " bytes (records are ",
                  std::to_string(impl->layout.bytes), " bytes)");
    if (n.bytes == 0) continue;
    auto it = committed.find(n.file);
    if (it == committed.end())
      return Fail(hpath, ": node ", ToString(n.key), " refers to pack ", std::to_string(n.file),
                  " which the model does not list");
    if (n.offset > it->second || n.bytes > it->second - n.offset)
      return Fail(hpath, ": node ", ToString(n.key), " lies outside the committed bytes of ",
                  PackName(n.file));
  }
  for (size_t i = 0; i < impl->nodes.size(); ++i)
    impl->index.emplace(impl->nodes[i].key, int32_t(i));
  if (total != m.total_points)
    return Fail(hpath, ": nodes hold ", std::to_string(total), " points but ", kMetadataFile,
                " says ", std::to_string(m.total_points));
  for (const auto& p : m.packs) {
    std::string path = impl->PackPath(p.index);
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return Fail(path, ": cannot open: ", std::strerror(errno));
    impl->fds[p.index] = fd;
    struct stat st {};
    if (::fstat(fd, &st) != 0 || static_cast<uint64_t>(st.st_size) < p.bytes)
      return Fail(path, ": holds ", std::to_string(st.st_size), " bytes, fewer than the ",
                  std::to_string(p.bytes), " committed");
  }
  return Model(std::move(impl));
}

const std::string& Model::path() const { return impl_->dir; }
const Metadata& Model::metadata() const { return impl_->meta; }
const std::vector<Node>& Model::nodes() const { return impl_->nodes; }

int64_t Model::Find(const NodeKey& k) const {
  auto it = impl_->index.find(k);
  return it == impl_->index.end() ? -1 : it->second;
}

core::Result<std::vector<uint8_t>> Model::ReadNodeRaw(size_t i) const {
  if (i >= impl_->nodes.size())
    return Fail(impl_->dir, ": node index ", std::to_string(i), " out of range");
  const Node& n = impl_->nodes[i];
  if (n.bytes == 0) return std::vector<uint8_t>{};
  impl_->bytes_read += n.bytes;
  return ReadNodeBytes(impl_->fds.at(n.file), n, impl_->PackPath(n.file));
}

uint64_t Model::VerifiedPrefix(size_t i, uint64_t k) const {
  if (i >= impl_->nodes.size()) return 0;
  const uint64_t n = impl_->nodes[i].point_count;
  const uint32_t b = impl_->meta.block_records;
  if (b == 0) return n;  // versions 1-2: one checksum over the whole node
  k = std::min(k, n);
  return std::min(n, BlockCount(k, b) * b);
}

uint64_t Model::bytes_read() const { return impl_->bytes_read.load(); }

core::Result<NodePoints> Model::ReadNode(size_t i, size_t max_points) const {
  return ReadNodeRange(i, 0, max_points);
}

core::Result<NodePoints> Model::ReadNodeRange(size_t i, uint64_t first, uint64_t count,
                                              uint64_t* read) const {
  if (read) *read = 0;
  if (i >= impl_->nodes.size())
    return Fail(impl_->dir, ": node index ", std::to_string(i), " out of range");
  const Node& n = impl_->nodes[i];
  const RecordLayout& L = impl_->layout;
  first = std::min(first, n.point_count);
  count = std::min(count, n.point_count - first);
  std::vector<uint8_t> raw;
  uint64_t raw_first = 0;  // the record raw starts with
  PW_TRY(ReadRecords(i, first, count, raw, raw_first, read));
  NodePoints out;
  out.origin = n.box.min;
  const Grid& g = impl_->grid;
  core::Vec3d base = g.origin - n.box.min;  // exact enough: both are near each other in scale
  out.local.resize(count);
  if (L.attributes & io::kIntensity) out.intensity.resize(count);
  if (L.attributes & io::kColor) out.color.resize(count);
  if (L.attributes & io::kNormal) out.normal.resize(count);
  for (size_t k = 0; k < count; ++k) {
    const uint8_t* r = raw.data() + (first - raw_first + k) * L.bytes;
    IVec3 q = RecordLayout::Q(r);
    out.local[k] = {static_cast<float>(base.x + double(q[0]) * g.resolution),
                    static_cast<float>(base.y + double(q[1]) * g.resolution),
                    static_cast<float>(base.z + double(q[2]) * g.resolution)};
    if (L.attributes & io::kIntensity) std::memcpy(&out.intensity[k], r + L.intensity, 4);
    if (L.attributes & io::kColor) {
      uint16_t rgb[3];
      std::memcpy(rgb, r + L.color, 6);
      out.color[k] = {rgb[0], rgb[1], rgb[2]};
    }
    if (L.attributes & io::kNormal) {
      float v[3];
      std::memcpy(v, r + L.normal, 12);
      out.normal[k] = {v[0], v[1], v[2]};
    }
  }
  return out;
}

core::Status Model::ReadRecords(size_t i, uint64_t first, uint64_t count, std::vector<uint8_t>& raw,
                                uint64_t& raw_first, uint64_t* read) const {
  raw_first = 0;
  if (count == 0) return core::Ok();
  const Node& n = impl_->nodes[i];
  const uint32_t B = impl_->meta.block_records;
  const int fd = impl_->fds.at(n.file);
  if (B == 0) {  // versions 1-2: the whole node, its checksum verified
    PW_TRY_ASSIGN(raw, ReadNodeBytes(fd, n, impl_->PackPath(n.file)));
    impl_->bytes_read += n.bytes;
    if (read) *read = n.bytes;
  } else {  // the blocks that hold the range, each verified
    raw_first = first / B * B;
    const uint64_t end = std::min(n.point_count, BlockCount(first + count, B) * B);
    PW_TRY_ASSIGN(raw, ReadNodeBlocks(fd, n, impl_->PackPath(n.file), B, impl_->layout.bytes,
                                      raw_first, end - raw_first));
    impl_->bytes_read += raw.size();
    if (read) *read = raw.size();
  }
  return core::Ok();
}

core::Result<io::PointChunk> Model::ReadNodeExactRange(size_t i, uint64_t first,
                                                       uint64_t count) const {
  if (i >= impl_->nodes.size())
    return Fail(impl_->dir, ": node index ", std::to_string(i), " out of range");
  const Node& n = impl_->nodes[i];
  first = std::min(first, n.point_count);
  count = std::min(count, n.point_count - first);
  std::vector<uint8_t> raw;
  uint64_t raw_first = 0;
  PW_TRY(ReadRecords(i, first, count, raw, raw_first, nullptr));
  const RecordLayout& L = impl_->layout;
  io::PointChunk c;
  c.attributes = L.attributes;
  c.reserve(size_t(count));
  for (uint64_t k = 0; k < count; ++k)
    L.DecodeAppend(raw.data() + size_t(first - raw_first + k) * L.bytes, impl_->grid, c);
  return c;
}

core::Result<io::PointChunk> Model::ReadNodeExact(size_t i) const {
  PW_TRY_ASSIGN(std::vector<uint8_t> raw, ReadNodeRaw(i));
  const RecordLayout& L = impl_->layout;
  io::PointChunk c;
  c.attributes = L.attributes;
  size_t n = raw.size() / L.bytes;
  c.reserve(n);
  for (size_t k = 0; k < n; ++k) L.DecodeAppend(raw.data() + k * L.bytes, impl_->grid, c);
  return c;
}

}  // namespace pw::octree
