#include "octree/format.h"
#include "octree/stats.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <exception>
#include <tuple>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "core/crc32c.h"

static_assert(std::endian::native == std::endian::little,
              "the model format is little-endian; this code copies records directly");

namespace pw::octree {

using core::Fail;
using json = nlohmann::json;

std::string ToString(const NodeKey& k) {
  return std::to_string(k.level) + "-" + std::to_string(k.x) + "-" + std::to_string(k.y) + "-" +
         std::to_string(k.z);
}

std::string PackName(uint32_t index) { return "data-" + std::to_string(index) + ".bin"; }
std::string HierarchyName(uint64_t gen) { return "hierarchy-" + std::to_string(gen) + ".bin"; }

namespace {
struct AttrName {
  uint32_t bit;
  const char* name;
};
constexpr AttrName kAttrNames[] = {{io::kIntensity, "intensity"},
                                   {io::kColor, "color"},
                                   {io::kNormal, "normal"},
                                   {io::kRowCol, "rowcol"},
                                   {io::kScanIndex, "scan"}};
}  // namespace

std::string AttributeNames(uint32_t attributes) {
  std::string s;
  for (const auto& a : kAttrNames)
    if (attributes & a.bit) {
      if (!s.empty()) s.push_back(',');
      s.append(a.name);
    }
  return s.empty() ? "none" : s;
}

// ---------------------------------------------------------------------------------- grid ---

Grid Grid::Of(const Metadata& m) {
  Grid g;
  g.origin = m.origin;
  g.resolution = m.resolution;
  g.cube_min = m.cube_min;
  g.log2 = m.cube_log2;
  return g;
}

IVec3 Grid::Quantize(const core::Vec3d& p) const {
  auto q = [&](double v, double o) {
    double t = std::nearbyint((v - o) / resolution);
    // Clamp far outside anything storable; callers reject values outside int32.
    t = std::clamp(t, -9.0e15, 9.0e15);
    return static_cast<int64_t>(t);
  };
  return {q(p.x, origin.x), q(p.y, origin.y), q(p.z, origin.z)};
}

int64_t Grid::Local(const IVec3& q, int axis) const {
  int64_t v = q[axis] - cube_min[axis];
  int64_t side = int64_t{1} << log2;
  return v >= side ? side - 1 : v;  // the root's max face is inclusive
}

bool Grid::InRoot(const IVec3& q) const {
  int64_t side = int64_t{1} << log2;
  for (int a = 0; a < 3; ++a) {
    int64_t v = q[a] - cube_min[a];
    if (v < 0 || v > side) return false;
  }
  return true;
}

NodeKey Grid::KeyOf(const IVec3& q, int level) const {
  int sh = log2 - level;
  return NodeKey{static_cast<uint8_t>(level), static_cast<uint32_t>(Local(q, 0) >> sh),
                 static_cast<uint32_t>(Local(q, 1) >> sh),
                 static_cast<uint32_t>(Local(q, 2) >> sh)};
}

int Grid::Octant(const NodeKey& parent, const IVec3& q) const {
  int bit = log2 - parent.level - 1;
  return static_cast<int>(((Local(q, 0) >> bit) & 1) | (((Local(q, 1) >> bit) & 1) << 1) |
                          (((Local(q, 2) >> bit) & 1) << 2));
}

bool Grid::Contains(const NodeKey& k, const IVec3& q) const {
  return k.level <= log2 && InRoot(q) && KeyOf(q, k.level) == k;
}

IVec3 Grid::NodeMin(const NodeKey& k) const {
  int64_t s = Side(k.level);
  return {cube_min[0] + int64_t(k.x) * s, cube_min[1] + int64_t(k.y) * s,
          cube_min[2] + int64_t(k.z) * s};
}

core::Box3d Grid::NodeBox(const NodeKey& k) const {
  IVec3 lo = NodeMin(k);
  int64_t s = Side(k.level);
  return {World(lo), World({lo[0] + s, lo[1] + s, lo[2] + s})};
}

NodeKey ChildKey(const NodeKey& k, int o) {
  return NodeKey{static_cast<uint8_t>(k.level + 1), k.x * 2 + (o & 1), k.y * 2 + ((o >> 1) & 1),
                 k.z * 2 + ((o >> 2) & 1)};
}
NodeKey ParentKey(const NodeKey& k) {
  return NodeKey{static_cast<uint8_t>(k.level - 1), k.x >> 1, k.y >> 1, k.z >> 1};
}
int OctantInParent(const NodeKey& k) {
  return static_cast<int>((k.x & 1) | ((k.y & 1) << 1) | ((k.z & 1) << 2));
}
bool KeyLess(const NodeKey& a, const NodeKey& b) {
  if (a.level != b.level) return a.level < b.level;
  if (a.z != b.z) return a.z < b.z;
  if (a.y != b.y) return a.y < b.y;
  return a.x < b.x;
}

// -------------------------------------------------------------------------------- records ---

RecordLayout RecordLayout::For(uint32_t attributes) {
  RecordLayout l;
  l.attributes = attributes & kStoredAttributes;
  uint32_t off = 12;
  if (l.attributes & io::kIntensity) {
    l.intensity = off;
    off += 4;
  }
  if (l.attributes & io::kColor) {
    l.color = off;
    off += 6;
  }
  if (l.attributes & io::kNormal) {
    l.normal = off;
    off += 12;
  }
  if (l.attributes & io::kRowCol) {
    l.rowcol = off;
    off += 8;
  }
  if (l.attributes & io::kScanIndex) {
    l.scan = off;
    off += 2;
  }
  l.bytes = off;
  return l;
}

void RecordLayout::Encode(const io::PointChunk& c, size_t i, const IVec3& q, uint16_t scan_base,
                          uint8_t* out) const {
  int32_t qi[3] = {static_cast<int32_t>(q[0]), static_cast<int32_t>(q[1]),
                   static_cast<int32_t>(q[2])};
  std::memcpy(out, qi, 12);
  if (attributes & io::kIntensity) {
    float v = c.has(io::kIntensity) ? c.intensity[i] : 0.f;
    std::memcpy(out + intensity, &v, 4);
  }
  if (attributes & io::kColor) {
    io::Rgb16 v = c.has(io::kColor) ? c.color[i] : io::Rgb16{};
    uint16_t rgb[3] = {v.r, v.g, v.b};
    std::memcpy(out + color, rgb, 6);
  }
  if (attributes & io::kNormal) {
    core::Vec3f v = c.has(io::kNormal) ? c.normal[i] : core::Vec3f{};
    float n[3] = {v.x, v.y, v.z};
    std::memcpy(out + normal, n, 12);
  }
  if (attributes & io::kRowCol) {
    int32_t rc[2] = {c.has(io::kRowCol) ? c.row[i] : 0, c.has(io::kRowCol) ? c.col[i] : 0};
    std::memcpy(out + rowcol, rc, 8);
  }
  if (attributes & io::kScanIndex) {
    uint16_t s = static_cast<uint16_t>(scan_base + (c.has(io::kScanIndex) ? c.scan[i] : 0));
    std::memcpy(out + scan, &s, 2);
  }
}

IVec3 RecordLayout::Q(const uint8_t* rec) {
  int32_t qi[3];
  std::memcpy(qi, rec, 12);
  return {qi[0], qi[1], qi[2]};
}

void RecordLayout::DecodeAppend(const uint8_t* rec, const Grid& g, io::PointChunk& out) const {
  out.position.push_back(g.World(Q(rec)));
  if (attributes & io::kIntensity) {
    float v;
    std::memcpy(&v, rec + intensity, 4);
    out.intensity.push_back(v);
  }
  if (attributes & io::kColor) {
    uint16_t rgb[3];
    std::memcpy(rgb, rec + color, 6);
    out.color.push_back({rgb[0], rgb[1], rgb[2]});
  }
  if (attributes & io::kNormal) {
    float n[3];
    std::memcpy(n, rec + normal, 12);
    out.normal.push_back({n[0], n[1], n[2]});
  }
  if (attributes & io::kRowCol) {
    int32_t rc[2];
    std::memcpy(rc, rec + rowcol, 8);
    out.row.push_back(rc[0]);
    out.col.push_back(rc[1]);
  }
  if (attributes & io::kScanIndex) {
    uint16_t s;
    std::memcpy(&s, rec + scan, 2);
    out.scan.push_back(s);
  }
}

// ------------------------------------------------------------------------------- metadata ---

namespace {

json Vec(const core::Vec3d& v) { return json::array({v.x, v.y, v.z}); }
json BoxJson(const core::Box3d& b) {
  if (b.empty()) return nullptr;
  return {{"min", Vec(b.min)}, {"max", Vec(b.max)}};
}

struct ParseError {
  std::string what;
};

const json& Field(const json& j, const char* name) {
  if (!j.is_object()) throw ParseError{"expected an object"};
  auto it = j.find(name);
  if (it == j.end()) throw ParseError{std::string("missing field \"") + name + "\""};
  return *it;
}
double Num(const json& j, const char* what) {
  if (!j.is_number()) throw ParseError{std::string(what) + " is not a number"};
  double v = j.get<double>();
  if (!std::isfinite(v)) throw ParseError{std::string(what) + " is not finite"};
  return v;
}
uint64_t U64(const json& j, const char* what) {
  if (!j.is_number_unsigned() && !(j.is_number_integer() && j.get<int64_t>() >= 0))
    throw ParseError{std::string(what) + " is not a non-negative integer"};
  return j.get<uint64_t>();
}
int64_t I64(const json& j, const char* what) {
  if (!j.is_number_integer()) throw ParseError{std::string(what) + " is not an integer"};
  return j.get<int64_t>();
}
std::string Str(const json& j, const char* what) {
  if (!j.is_string()) throw ParseError{std::string(what) + " is not a string"};
  return j.get<std::string>();
}
core::Vec3d VecOf(const json& j, const char* what) {
  if (!j.is_array() || j.size() != 3) throw ParseError{std::string(what) + " is not [x, y, z]"};
  return {Num(j[0], what), Num(j[1], what), Num(j[2], what)};
}
core::Box3d BoxOf(const json& j, const char* what) {
  if (j.is_null()) return {};
  core::Box3d b{VecOf(Field(j, "min"), what), VecOf(Field(j, "max"), what)};
  if (b.empty()) throw ParseError{std::string(what) + " has min > max"};
  return b;
}

}  // namespace

std::string EncodeMetadata(const Metadata& m) {
  json j;
  j["format"] = kFormatName;
  j["version"] = m.version;
  j["generation"] = m.generation;
  j["generator"] = m.generator;
  j["bounds"] = BoxJson(m.bounds);
  j["cube"] = BoxJson(m.cube);
  j["grid"] = {{"origin", Vec(m.origin)},
               {"resolution", m.resolution},
               {"cube_min", json::array({m.cube_min[0], m.cube_min[1], m.cube_min[2]})},
               {"cube_log2", m.cube_log2}};
  json attrs = json::array();
  for (const auto& a : kAttrNames)
    if (m.attributes & a.bit) attrs.push_back(a.name);
  j["attributes"] = attrs;
  j["record_bytes"] = m.record_bytes;
  j["total_points"] = m.total_points;
  j["node_count"] = m.node_count;
  j["node_capacity"] = m.node_capacity;
  j["build"] = {{"seed", m.seed}, {"memory_budget", m.memory_budget}};
  j["hierarchy"] = {
      {"file", m.hierarchy_file}, {"bytes", m.hierarchy_bytes}, {"crc32c", m.hierarchy_crc}};
  json packs = json::array();
  for (const auto& p : m.packs)
    packs.push_back({{"index", p.index}, {"file", PackName(p.index)}, {"bytes", p.bytes}});
  j["packs"] = packs;
  j["garbage_bytes"] = m.garbage_bytes;
  json scans = json::array();
  for (const auto& s : m.scans)
    scans.push_back({{"name", s.name},
                     {"points", s.points},
                     {"pose",
                      {{"q", json::array({s.pose.qw, s.pose.qx, s.pose.qy, s.pose.qz})},
                       {"t", Vec(s.pose.t)}}}});
  j["scans"] = scans;
  if (m.has_intensity_range) {
    j["intensity_range"] = json::array({m.intensity_low, m.intensity_high});
    json hist = json::array();
    for (const auto& [v, c] : m.intensity_histogram) hist.push_back(json::array({v, c}));
    j["intensity_histogram"] = hist;
  }
  return j.dump(2) + "\n";
}

core::Result<Metadata> ParseMetadata(std::string_view text, const std::string& where) {
  try {
    json j = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) return Fail(where, ": not valid JSON");
    if (!j.is_object()) return Fail(where, ": not a JSON object");
    if (Str(Field(j, "format"), "format") != kFormatName)
      return Fail(where, ": format is not \"", kFormatName, "\"");
    Metadata m;
    int64_t version = I64(Field(j, "version"), "version");
    if (version < kOldestFormatVersion || version > kFormatVersion)
      return Fail(where, ": unsupported model version ", std::to_string(version),
                  " (this build reads ", std::to_string(kOldestFormatVersion), " to ",
                  std::to_string(kFormatVersion), ")");
    m.version = static_cast<int>(version);
    m.generation = U64(Field(j, "generation"), "generation");
    if (auto it = j.find("generator"); it != j.end() && it->is_string()) m.generator = *it;
    m.bounds = BoxOf(Field(j, "bounds"), "bounds");
    m.cube = BoxOf(Field(j, "cube"), "cube");
    const json& g = Field(j, "grid");
    m.origin = VecOf(Field(g, "origin"), "grid.origin");
    m.resolution = Num(Field(g, "resolution"), "grid.resolution");
    if (!(m.resolution > 0)) return Fail(where, ": grid.resolution must be positive");
    const json& cm = Field(g, "cube_min");
    if (!cm.is_array() || cm.size() != 3) return Fail(where, ": grid.cube_min is not [x, y, z]");
    for (int a = 0; a < 3; ++a) {
      m.cube_min[a] = I64(cm[a], "grid.cube_min");
      if (m.cube_min[a] < -(int64_t{1} << 40) || m.cube_min[a] > (int64_t{1} << 40))
        return Fail(where, ": grid.cube_min is out of range");
    }
    int64_t l2 = I64(Field(g, "cube_log2"), "grid.cube_log2");
    if (l2 < 0 || l2 > kMaxCubeLog2)
      return Fail(where, ": grid.cube_log2 ", std::to_string(l2), " is outside 0..",
                  std::to_string(kMaxCubeLog2));
    m.cube_log2 = static_cast<int>(l2);
    const json& attrs = Field(j, "attributes");
    if (!attrs.is_array()) return Fail(where, ": attributes is not an array");
    for (const auto& a : attrs) {
      std::string n = Str(a, "attribute");
      bool known = false;
      for (const auto& k : kAttrNames)
        if (n == k.name) {
          m.attributes |= k.bit;
          known = true;
        }
      if (!known) return Fail(where, ": unknown attribute \"", n, "\"");
    }
    uint64_t rb = U64(Field(j, "record_bytes"), "record_bytes");
    if (rb > 1024) return Fail(where, ": record_bytes ", std::to_string(rb), " is out of range");
    m.record_bytes = static_cast<uint32_t>(rb);
    if (m.record_bytes != RecordLayout::For(m.attributes).bytes)
      return Fail(where, ": record_bytes ", std::to_string(m.record_bytes),
                  " does not match the attributes (expected ",
                  std::to_string(RecordLayout::For(m.attributes).bytes), ")");
    m.total_points = U64(Field(j, "total_points"), "total_points");
    m.node_count = U64(Field(j, "node_count"), "node_count");
    uint64_t cap = U64(Field(j, "node_capacity"), "node_capacity");
    if (cap == 0 || cap > (1u << 30)) return Fail(where, ": node_capacity out of range");
    m.node_capacity = static_cast<uint32_t>(cap);
    if (auto it = j.find("build"); it != j.end() && it->is_object()) {
      if (auto s = it->find("seed"); s != it->end()) m.seed = U64(*s, "build.seed");
      if (auto s = it->find("memory_budget"); s != it->end())
        m.memory_budget = U64(*s, "build.memory_budget");
    }
    const json& h = Field(j, "hierarchy");
    m.hierarchy_file = Str(Field(h, "file"), "hierarchy.file");
    if (m.hierarchy_file != HierarchyName(m.generation))
      return Fail(where, ": hierarchy.file \"", m.hierarchy_file, "\" is not \"",
                  HierarchyName(m.generation), "\"");
    m.hierarchy_bytes = U64(Field(h, "bytes"), "hierarchy.bytes");
    uint64_t crc = U64(Field(h, "crc32c"), "hierarchy.crc32c");
    if (crc > 0xFFFFFFFFull) return Fail(where, ": hierarchy.crc32c out of range");
    m.hierarchy_crc = static_cast<uint32_t>(crc);
    if (m.node_count > (uint64_t{1} << 48))
      return Fail(where, ": node_count ", std::to_string(m.node_count), " is out of range");
    // Version 3 appends the block checksums (4 bytes each) to the node records.
    const uint64_t records_end = kHierarchyHeaderBytes + m.node_count * kNodeRecordBytes;
    if (m.version < 3 ? m.hierarchy_bytes != records_end
                      : m.hierarchy_bytes < records_end || (m.hierarchy_bytes - records_end) % 4)
      return Fail(where, ": hierarchy.bytes ", std::to_string(m.hierarchy_bytes),
                  " does not match ", std::to_string(m.node_count), " nodes");
    const json& packs = Field(j, "packs");
    if (!packs.is_array()) return Fail(where, ": packs is not an array");
    for (const auto& p : packs) {
      PackFile pf;
      uint64_t idx = U64(Field(p, "index"), "packs.index");
      if (idx > 1000000) return Fail(where, ": pack index out of range");
      pf.index = static_cast<uint32_t>(idx);
      pf.bytes = U64(Field(p, "bytes"), "packs.bytes");
      for (const auto& o : m.packs)
        if (o.index == pf.index)
          return Fail(where, ": pack ", std::to_string(idx), " listed twice");
      m.packs.push_back(pf);
    }
    m.garbage_bytes = U64(Field(j, "garbage_bytes"), "garbage_bytes");
    const json& scans = Field(j, "scans");
    if (!scans.is_array()) return Fail(where, ": scans is not an array");
    for (const auto& s : scans) {
      io::ScanDesc d;
      d.name = Str(Field(s, "name"), "scans.name");
      d.points = U64(Field(s, "points"), "scans.points");
      const json& pose = Field(s, "pose");
      const json& q = Field(pose, "q");
      if (!q.is_array() || q.size() != 4) return Fail(where, ": scans.pose.q is not [w, x, y, z]");
      d.pose.qw = Num(q[0], "pose.q");
      d.pose.qx = Num(q[1], "pose.q");
      d.pose.qy = Num(q[2], "pose.q");
      d.pose.qz = Num(q[3], "pose.q");
      d.pose.t = VecOf(Field(pose, "t"), "pose.t");
      m.scans.push_back(d);
    }
    if (auto it = j.find("intensity_range"); it != j.end() && m.version >= 2) {
      if (!(m.attributes & io::kIntensity))
        return Fail(where, ": intensity_range without the intensity attribute");
      if (!it->is_array() || it->size() != 2)
        return Fail(where, ": intensity_range is not [low, high]");
      m.intensity_low = Num((*it)[0], "intensity_range");
      m.intensity_high = Num((*it)[1], "intensity_range");
      if (!(m.intensity_low >= 0 && m.intensity_low <= m.intensity_high && m.intensity_high <= 1))
        return Fail(where, ": intensity_range is not 0 <= low <= high <= 1");
      const json& hist = Field(j, "intensity_histogram");
      if (!hist.is_array()) return Fail(where, ": intensity_histogram is not an array");
      if (hist.size() > size_t(IntensityHistogram::kBins))
        return Fail(where, ": intensity_histogram has more than ",
                    std::to_string(IntensityHistogram::kBins), " bins");
      int last = -1;
      for (const auto& e : hist) {
        if (!e.is_array() || e.size() != 2)
          return Fail(where, ": intensity_histogram entry is not [value, count]");
        uint64_t v = U64(e[0], "intensity_histogram value");
        uint64_t c = U64(e[1], "intensity_histogram count");
        if (v > 65535 || IntensityHistogram::BinLow(IntensityHistogram::BinOf(uint32_t(v))) != v ||
            IntensityHistogram::BinOf(uint32_t(v)) <= last || c == 0)
          return Fail(where, ": intensity_histogram value ", std::to_string(v),
                      " is not the lowest value of a new non-empty bin in increasing order");
        last = IntensityHistogram::BinOf(uint32_t(v));
        m.intensity_histogram.emplace_back(uint32_t(v), c);
      }
      m.has_intensity_range = true;
    }
    return m;
  } catch (const ParseError& e) {
    return Fail(where, ": ", e.what);
  } catch (const std::exception& e) {
    return Fail(where, ": ", e.what());
  }
}

// ------------------------------------------------------------------------------ hierarchy ---

namespace {
template <class T>
void Put(uint8_t* p, size_t off, const T& v) {
  std::memcpy(p + off, &v, sizeof(T));
}
template <class T>
T Get(const uint8_t* p, size_t off) {
  T v;
  std::memcpy(&v, p + off, sizeof(T));
  return v;
}
}  // namespace

void BlockChecksums::Add(const void* data, size_t n) {
  auto p = static_cast<const uint8_t*>(data);
  while (n > 0) {
    const size_t take = size_t(std::min<uint64_t>(n, block_bytes_ - in_block_));
    crc_ = core::Crc32c(p, take, crc_);
    in_block_ += take;
    p += take;
    n -= take;
    if (in_block_ == block_bytes_) {
      out_.push_back(crc_);
      crc_ = 0;
      in_block_ = 0;
    }
  }
}

std::vector<uint32_t> BlockChecksums::Take() {
  if (in_block_ > 0) out_.push_back(crc_);
  crc_ = 0;
  in_block_ = 0;
  return std::move(out_);
}

std::vector<uint32_t> BlockChecksums::Of(const uint8_t* recs, uint64_t n, size_t record_bytes,
                                         uint32_t block_records) {
  BlockChecksums b(record_bytes, block_records);
  b.Add(recs, size_t(n * record_bytes));
  return b.Take();
}

std::vector<uint8_t> EncodeHierarchy(const std::vector<Node>& nodes, uint64_t generation,
                                     int version, uint32_t block_records) {
  const bool blocks = version >= 3;
  uint64_t block_count = 0;
  if (blocks)
    for (const Node& n : nodes) block_count += n.block_crc.size();
  std::vector<uint8_t> out(size_t(HierarchyBytes(nodes.size(), block_count)), 0);
  uint8_t* table = out.data() + kHierarchyHeaderBytes + nodes.size() * kNodeRecordBytes;
  for (size_t i = 0; i < nodes.size(); ++i) {
    const Node& n = nodes[i];
    uint8_t* r = out.data() + kHierarchyHeaderBytes + i * kNodeRecordBytes;
    Put<uint8_t>(r, 0, n.key.level);
    Put<uint8_t>(r, 1, n.child_mask);
    Put<uint32_t>(r, 4, n.key.x);
    Put<uint32_t>(r, 8, n.key.y);
    Put<uint32_t>(r, 12, n.key.z);
    Put<uint64_t>(r, 16, n.point_count);
    Put<uint64_t>(r, 24, n.subtree_points);
    Put<uint32_t>(r, 32, n.file);
    Put<uint32_t>(r, 36, n.checksum);
    Put<uint64_t>(r, 40, n.offset);
    Put<uint64_t>(r, 48, n.bytes);
    for (int a = 0; a < 3; ++a) {
      Put<double>(r, 56 + 8 * a, n.tight.min[a]);
      Put<double>(r, 80 + 8 * a, n.tight.max[a]);
    }
    Put<double>(r, 104, n.spacing);
    if (blocks && !n.block_crc.empty()) {
      std::memcpy(table, n.block_crc.data(), 4 * n.block_crc.size());
      table += 4 * n.block_crc.size();
    }
  }
  uint8_t* h = out.data();
  std::memcpy(h, kHierarchyMagic, 8);
  Put<uint32_t>(h, 8, static_cast<uint32_t>(version));
  Put<uint32_t>(h, 12, static_cast<uint32_t>(kHierarchyHeaderBytes));
  Put<uint32_t>(h, 16, static_cast<uint32_t>(kNodeRecordBytes));
  if (blocks) {
    Put<uint32_t>(h, 20, block_records);
    Put<uint64_t>(h, 48, block_count);
  }
  Put<uint64_t>(h, 24, static_cast<uint64_t>(nodes.size()));
  Put<uint64_t>(h, 32, generation);
  Put<uint32_t>(
      h, 40, core::Crc32c(out.data() + kHierarchyHeaderBytes, out.size() - kHierarchyHeaderBytes));
  Put<uint32_t>(h, 44, core::Crc32c(h, 44));
  return out;
}

core::Result<std::vector<Node>> ParseHierarchy(const uint8_t* data, size_t size,
                                               const std::string& where, uint64_t* generation,
                                               int* version_out, uint32_t* block_records_out) {
  if (size < kHierarchyHeaderBytes)
    return Fail(where, ": offset 0: file of ", std::to_string(size),
                " bytes is shorter than the 64-byte header");
  if (std::memcmp(data, kHierarchyMagic, 8) != 0) return Fail(where, ": offset 0: wrong magic");
  uint32_t version = Get<uint32_t>(data, 8);
  if (version < uint32_t(kOldestFormatVersion) || version > uint32_t(kFormatVersion))
    return Fail(where, ": offset 8: unsupported hierarchy version ", std::to_string(version));
  if (version_out) *version_out = int(version);
  if (Get<uint32_t>(data, 44) != core::Crc32c(data, 44))
    return Fail(where, ": offset 44: header checksum mismatch");
  if (Get<uint32_t>(data, 12) != kHierarchyHeaderBytes ||
      Get<uint32_t>(data, 16) != kNodeRecordBytes)
    return Fail(where, ": offset 12: unexpected header or record size");
  uint64_t count = Get<uint64_t>(data, 24);
  const bool blocks = version >= 3;
  uint32_t block_records = 0;
  uint64_t block_count = 0;
  if (blocks) {
    block_records = Get<uint32_t>(data, 20);
    block_count = Get<uint64_t>(data, 48);
    if (block_records == 0 || block_records > kMaxBlockRecords)
      return Fail(where, ": offset 20: block size of ", std::to_string(block_records),
                  " records is outside 1..", std::to_string(kMaxBlockRecords));
  }
  if (block_records_out) *block_records_out = block_records;
  if (count > (size - kHierarchyHeaderBytes) / kNodeRecordBytes ||
      block_count > (size - kHierarchyHeaderBytes - count * kNodeRecordBytes) / 4 ||
      HierarchyBytes(count, block_count) != size)
    return Fail(where, ": header claims ", std::to_string(count), " nodes",
                blocks ? " and " + std::to_string(block_count) + " block checksums" : "", " (",
                std::to_string(HierarchyBytes(count, block_count)), " bytes) but the file holds ",
                std::to_string(size), " bytes");
  uint32_t crc = core::Crc32c(data + kHierarchyHeaderBytes, size - kHierarchyHeaderBytes);
  if (Get<uint32_t>(data, 40) != crc) return Fail(where, ": node records checksum mismatch");
  if (generation) *generation = Get<uint64_t>(data, 32);
  std::vector<Node> nodes(count);
  for (size_t i = 0; i < count; ++i) {
    const uint8_t* r = data + kHierarchyHeaderBytes + i * kNodeRecordBytes;
    Node& n = nodes[i];
    n.key.level = Get<uint8_t>(r, 0);
    n.child_mask = Get<uint8_t>(r, 1);
    n.key.x = Get<uint32_t>(r, 4);
    n.key.y = Get<uint32_t>(r, 8);
    n.key.z = Get<uint32_t>(r, 12);
    n.point_count = Get<uint64_t>(r, 16);
    n.subtree_points = Get<uint64_t>(r, 24);
    n.file = Get<uint32_t>(r, 32);
    n.checksum = Get<uint32_t>(r, 36);
    n.offset = Get<uint64_t>(r, 40);
    n.bytes = Get<uint64_t>(r, 48);
    for (int a = 0; a < 3; ++a) {
      n.tight.min[a] = Get<double>(r, 56 + 8 * a);
      n.tight.max[a] = Get<double>(r, 80 + 8 * a);
    }
    n.spacing = Get<double>(r, 104);
  }
  if (blocks) {
    // The table holds each node's blocks in file order: their number follows from the counts.
    uint64_t at = 0;
    const uint8_t* table = data + kHierarchyHeaderBytes + count * kNodeRecordBytes;
    for (Node& n : nodes) {
      const uint64_t b = BlockCount(n.point_count, block_records);
      if (b > block_count - at)
        return Fail(where, ": node ", ToString(n.key), ": its ", std::to_string(n.point_count),
                    " points need block checksums past the table's ", std::to_string(block_count));
      n.block_crc.resize(size_t(b));
      if (b) std::memcpy(n.block_crc.data(), table + 4 * at, size_t(4 * b));
      at += b;
    }
    if (at != block_count)
      return Fail(where, ": the nodes have ", std::to_string(at), " blocks but the table holds ",
                  std::to_string(block_count), " block checksums");
  }
  return nodes;
}

void SetIntensityStats(Metadata& m, const IntensityHistogram& h) {
  m.intensity_histogram.clear();
  m.has_intensity_range = (m.attributes & io::kIntensity) != 0;
  m.intensity_low = m.intensity_high = 0;
  if (!m.has_intensity_range) return;
  m.intensity_histogram = h.Sparse();
  std::tie(m.intensity_low, m.intensity_high) = h.Range();
}

void AddIntensityStats(const Metadata& m, IntensityHistogram& h) {
  for (const auto& [v, c] : m.intensity_histogram) h.AddValue(v, c);
}

void AddRecordIntensities(const RecordLayout& l, const uint8_t* recs, size_t n,
                          IntensityHistogram& h) {
  if (!(l.attributes & io::kIntensity)) return;
  for (size_t k = 0; k < n; ++k) {
    float v;
    std::memcpy(&v, recs + k * l.bytes + l.intensity, 4);
    h.Add(v);
  }
}

double NodeSpacing(const Grid& g, const NodeKey& k, const uint8_t* records, uint64_t n,
                   size_t record_bytes) {
  return MeasureSpacing(records, size_t(n), record_bytes, g.resolution,
                        double(g.Side(k.level)) * g.resolution);
}

double EstimatedNodeSpacing(const Grid& g, const NodeKey& k, uint64_t n) {
  return EstimateSpacing(double(g.Side(k.level)) * g.resolution, n);
}

std::vector<std::string> LinkHierarchy(std::vector<Node>& nodes, const Grid& g) {
  std::vector<std::string> problems;
  auto add = [&](std::string s) {
    if (problems.size() < 1000) problems.push_back(std::move(s));
  };
  std::unordered_map<NodeKey, int32_t, NodeKeyHash> index;
  index.reserve(nodes.size() * 2);
  for (size_t i = 0; i < nodes.size(); ++i) {
    Node& n = nodes[i];
    n.parent = -1;
    n.children.fill(-1);
    const NodeKey& k = n.key;
    if (k.level > g.log2) {
      add("node " + ToString(k) + ": level " + std::to_string(k.level) +
          " is deeper than the grid (" + std::to_string(g.log2) + ")");
      continue;
    }
    uint64_t cells = uint64_t{1} << k.level;
    if (k.x >= cells || k.y >= cells || k.z >= cells) {
      add("node " + ToString(k) + ": key outside the root");
      continue;
    }
    n.box = g.NodeBox(k);
    if (!index.emplace(k, static_cast<int32_t>(i)).second)
      add("node " + ToString(k) + ": duplicate key");
  }
  if (nodes.empty())
    add("the hierarchy has no nodes (no root)");
  else if (!(nodes[0].key == NodeKey{}))
    add("the first node is not the root 0-0-0-0");
  for (size_t i = 0; i < nodes.size(); ++i) {
    Node& n = nodes[i];
    if (n.key.level == 0 || index.count(n.key) == 0 || index[n.key] != int32_t(i)) continue;
    auto it = index.find(ParentKey(n.key));
    if (it == index.end()) {
      add("node " + ToString(n.key) + ": its parent " + ToString(ParentKey(n.key)) + " is missing");
      continue;
    }
    n.parent = it->second;
    nodes[it->second].children[OctantInParent(n.key)] = static_cast<int32_t>(i);
  }
  for (size_t i = 0; i < nodes.size(); ++i) {
    Node& n = nodes[i];
    uint8_t mask = 0;
    uint64_t sum = n.point_count;
    for (int o = 0; o < 8; ++o)
      if (n.children[o] >= 0) {
        mask |= uint8_t(1u << o);
        sum += nodes[n.children[o]].subtree_points;
      }
    if (mask != n.child_mask)
      add("node " + ToString(n.key) + ": child mask " + std::to_string(n.child_mask) +
          " disagrees with the children present (" + std::to_string(mask) + ")");
    if (sum != n.subtree_points)
      add("node " + ToString(n.key) + ": subtree count " + std::to_string(n.subtree_points) +
          " is not its points plus its children's subtrees (" + std::to_string(sum) + ")");
  }
  return problems;
}

core::Status FinalizeHierarchy(std::vector<Node>& nodes, const Grid& g) {
  std::sort(nodes.begin(), nodes.end(),
            [](const Node& a, const Node& b) { return KeyLess(a.key, b.key); });
  std::unordered_map<NodeKey, int32_t, NodeKeyHash> index;
  index.reserve(nodes.size() * 2);
  for (size_t i = 0; i < nodes.size(); ++i) {
    nodes[i].parent = -1;
    nodes[i].children.fill(-1);
    nodes[i].child_mask = 0;
    nodes[i].subtree_points = nodes[i].point_count;
    nodes[i].box = g.NodeBox(nodes[i].key);
    if (!index.emplace(nodes[i].key, static_cast<int32_t>(i)).second)
      return Fail("octree: node ", ToString(nodes[i].key), " emitted twice");
  }
  if (nodes.empty() || !(nodes[0].key == NodeKey{}))
    return Fail("octree: the model has no root node");
  for (size_t i = 1; i < nodes.size(); ++i) {
    auto it = index.find(ParentKey(nodes[i].key));
    if (it == index.end()) return Fail("octree: node ", ToString(nodes[i].key), " has no parent");
    nodes[i].parent = it->second;
    int o = OctantInParent(nodes[i].key);
    nodes[it->second].children[o] = static_cast<int32_t>(i);
    nodes[it->second].child_mask |= uint8_t(1u << o);
  }
  for (size_t i = nodes.size(); i-- > 1;)
    nodes[nodes[i].parent].subtree_points += nodes[i].subtree_points;
  return core::Ok();
}

}  // namespace pw::octree
