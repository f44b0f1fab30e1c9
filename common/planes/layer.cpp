#include "planes/layer.h"

#include <cmath>
#include <cstring>
#include <filesystem>

#include "core/crc32c.h"
#include "core/file.h"
#include "octree/store.h"

namespace pw::planes {

using core::Fail;

namespace {

void Put(std::vector<uint8_t>& o, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) o.push_back(uint8_t(v >> (8 * i)));
}
void PutF64(std::vector<uint8_t>& o, double d) {
  uint64_t v;
  std::memcpy(&v, &d, 8);
  Put(o, v, 8);
}
uint64_t Get(const uint8_t* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= uint64_t(p[i]) << (8 * i);
  return v;
}
double GetF64(const uint8_t* p) {
  const uint64_t v = Get(p, 8);
  double d;
  std::memcpy(&d, &v, 8);
  return d;
}

void PutKey(std::vector<uint8_t>& o, const octree::NodeKey& k) {
  Put(o, k.level, 4);
  Put(o, k.x, 4);
  Put(o, k.y, 4);
  Put(o, k.z, 4);
}
octree::NodeKey GetKey(const uint8_t* p) {
  octree::NodeKey k;
  k.level = p[0];
  k.x = uint32_t(Get(p + 4, 4));
  k.y = uint32_t(Get(p + 8, 4));
  k.z = uint32_t(Get(p + 12, 4));
  return k;
}
bool KeyValid(const uint8_t* p) { return p[0] <= 32 && p[1] == 0 && p[2] == 0 && p[3] == 0; }
bool AllZero(const uint8_t* p, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (p[i]) return false;
  return true;
}

}  // namespace

std::string Layer::AtlasFile(size_t i) const {
  return "atlas-" + std::to_string(header.generation) + "-" + std::to_string(i) + ".png";
}

std::vector<uint8_t> EncodeLayer(const Layer& l) {
  std::vector<uint8_t> o;
  o.reserve(kLayerHeaderBytes + l.nodes.size() * kLayerNodeBytes +
            l.atlases.size() * kLayerAtlasBytes + l.data.size());
  for (char c : kLayerMagic) o.push_back(uint8_t(c));
  Put(o, kLayerVersion, 4);
  Put(o, kLayerHeaderBytes, 4);
  Put(o, l.header.res, 4);
  Put(o, l.header.planes, 4);
  PutF64(o, l.header.phi);
  PutF64(o, l.header.failure_prob);
  Put(o, l.header.model_generation, 8);
  Put(o, l.header.generation, 8);
  Put(o, l.header.seed, 8);
  Put(o, l.header.candidates, 4);
  Put(o, l.nodes.size(), 4);
  Put(o, l.atlases.size(), 4);
  Put(o, 0, 4);
  Put(o, l.data.size(), 8);
  const size_t crc_at = o.size();
  Put(o, 0, 8);  // body CRC, header CRC
  for (const auto& n : l.nodes) {
    PutKey(o, n.key);
    PutF64(o, n.cube.min.x);
    PutF64(o, n.cube.min.y);
    PutF64(o, n.cube.min.z);
    PutF64(o, n.cube.max.x - n.cube.min.x);
    Put(o, n.simplified, 4);
    Put(o, n.quads, 4);
    Put(o, n.remaining, 4);
    Put(o, n.atlas, 4);
    Put(o, n.texels, 8);
    Put(o, n.quad_offset, 8);
    Put(o, n.point_offset, 8);
    Put(o, 0, 8);
  }
  for (const auto& a : l.atlases) {
    PutKey(o, a.key);
    Put(o, a.width, 4);
    Put(o, a.height, 4);
    Put(o, a.png_bytes, 8);
    Put(o, a.png_crc, 4);
    Put(o, 0, 12);
  }
  o.insert(o.end(), l.data.begin(), l.data.end());
  const uint32_t body = core::Crc32c(o.data() + kLayerHeaderBytes, o.size() - kLayerHeaderBytes);
  for (int i = 0; i < 4; ++i) o[crc_at + size_t(i)] = uint8_t(body >> (8 * i));
  const uint32_t head = core::Crc32c(o.data(), crc_at + 4);
  for (int i = 0; i < 4; ++i) o[crc_at + 4 + size_t(i)] = uint8_t(head >> (8 * i));
  return o;
}

core::Result<Layer> ParseLayer(const uint8_t* p, size_t size, const std::string& where) {
  if (size < kLayerHeaderBytes)
    return Fail(where, ": truncated: ", std::to_string(size), " bytes, the header needs ",
                std::to_string(kLayerHeaderBytes));
  if (std::memcmp(p, kLayerMagic, 8) != 0) return Fail(where, ": not a hybrid layer (bad magic)");
  const uint32_t version = uint32_t(Get(p + 8, 4));
  if (version != kLayerVersion)
    return Fail(where, ": version ", std::to_string(version), " (this build reads version ",
                std::to_string(kLayerVersion), ")");
  if (Get(p + 12, 4) != kLayerHeaderBytes)
    return Fail(where, ": header size ", std::to_string(Get(p + 12, 4)), ", expected ",
                std::to_string(kLayerHeaderBytes));
  if (uint32_t(Get(p + 92, 4)) != core::Crc32c(p, 92))
    return Fail(where, ": header checksum mismatch (corrupt header)");
  Layer l;
  LayerHeader& h = l.header;
  h.res = uint32_t(Get(p + 16, 4));
  h.planes = uint32_t(Get(p + 20, 4));
  h.phi = GetF64(p + 24);
  h.failure_prob = GetF64(p + 32);
  h.model_generation = Get(p + 40, 8);
  h.generation = Get(p + 48, 8);
  h.seed = Get(p + 56, 8);
  h.candidates = uint32_t(Get(p + 64, 4));
  const uint64_t nodes = Get(p + 68, 4), atlases = Get(p + 72, 4), data = Get(p + 80, 8);
  if (Get(p + 76, 4) != 0) return Fail(where, ": reserved header bytes are not zero");
  if (h.res < 1 || h.res > 1024 || !(h.phi > 0) || !std::isfinite(h.phi) ||
      !(h.failure_prob > 0 && h.failure_prob < 1))
    return Fail(where, ": bad parameters in the header (res ", std::to_string(h.res), ")");
  const uint64_t want = kLayerHeaderBytes + nodes * kLayerNodeBytes + atlases * kLayerAtlasBytes;
  if (data > (uint64_t(1) << 62) || want + data != size) {
    if (want + data > size || data > (uint64_t(1) << 62))
      return Fail(where, ": truncated: ", std::to_string(size), " bytes, the header announces ",
                  std::to_string(nodes), " nodes, ", std::to_string(atlases), " atlases and ",
                  std::to_string(data), " data bytes");
    return Fail(where, ": ", std::to_string(size - want - data), " bytes after the announced end");
  }
  if (uint32_t(Get(p + 88, 4)) != core::Crc32c(p + kLayerHeaderBytes, size - kLayerHeaderBytes))
    return Fail(where, ": checksum mismatch (corrupt node table or data)");
  const uint8_t* q = p + kLayerHeaderBytes;
  l.nodes.resize(size_t(nodes));
  for (size_t i = 0; i < nodes; ++i, q += kLayerNodeBytes) {
    LayerNode& n = l.nodes[i];
    const std::string at = where + ": node " + std::to_string(i);
    if (!KeyValid(q) || !AllZero(q + 88, 8)) return Fail(at, ": bad key or reserved bytes");
    n.key = GetKey(q);
    const core::Vec3d mn{GetF64(q + 16), GetF64(q + 24), GetF64(q + 32)};
    const double side = GetF64(q + 40);
    if (!core::IsFinite(mn) || !(side > 0) || !std::isfinite(side))
      return Fail(at, ": bad cube (side ", std::to_string(side), ")");
    n.cube = {mn, mn + core::Vec3d{side, side, side}};
    n.simplified = uint32_t(Get(q + 48, 4));
    n.quads = uint32_t(Get(q + 52, 4));
    n.remaining = uint32_t(Get(q + 56, 4));
    n.atlas = uint32_t(Get(q + 60, 4));
    n.texels = Get(q + 64, 8);
    n.quad_offset = Get(q + 72, 8);
    n.point_offset = Get(q + 80, 8);
    if (n.quad_offset > data || uint64_t(n.quads) * kQuadBytes > data - n.quad_offset)
      return Fail(at, ": ", std::to_string(n.quads), " quads at data offset ",
                  std::to_string(n.quad_offset), " run past the data section");
    if (n.point_offset > data || PointStreamBytes(n.remaining) > data - n.point_offset)
      return Fail(at, ": ", std::to_string(n.remaining), " points at data offset ",
                  std::to_string(n.point_offset), " run past the data section");
    if (n.quads > 0 && n.atlas >= atlases)
      return Fail(at, ": atlas index ", std::to_string(n.atlas), " of ", std::to_string(atlases));
    if (n.quads == 0 && (n.atlas != kNoAtlas || n.texels != 0))
      return Fail(at, ": no quads but an atlas or texels");
    if (n.remaining > n.simplified)
      return Fail(at, ": more remaining points than simplified points");
  }
  l.atlases.resize(size_t(atlases));
  for (size_t i = 0; i < atlases; ++i, q += kLayerAtlasBytes) {
    LayerAtlas& a = l.atlases[i];
    const std::string at = where + ": atlas " + std::to_string(i);
    if (!KeyValid(q) || !AllZero(q + 36, 12)) return Fail(at, ": bad key or reserved bytes");
    a.key = GetKey(q);
    a.width = uint32_t(Get(q + 16, 4));
    a.height = uint32_t(Get(q + 20, 4));
    a.png_bytes = Get(q + 24, 8);
    a.png_crc = uint32_t(Get(q + 32, 4));
    if (a.width < 1 || a.height < 1 || a.width > 65535 || a.height > 65535)
      return Fail(at, ": size ", std::to_string(a.width), "x", std::to_string(a.height),
                  " outside 1..65535");
  }
  l.data.assign(q, q + data);
  return l;
}

core::Result<std::vector<QuadRecord>> Layer::Quads(size_t node, const std::string& where) const {
  const LayerNode& n = nodes.at(node);
  std::vector<QuadRecord> out(n.quads);
  BitReader r(data.data() + n.quad_offset, size_t(n.quads) * kQuadBytes);
  uint64_t texels = 0;
  for (auto& qr : out) {
    if (!DecodeQuad(r, &qr))
      return Fail(where, ": node ", std::to_string(node), ": quads truncated");
    const LayerAtlas& a = atlases[n.atlas];
    for (int c = 0; c < 2; ++c)
      if (qr.tex_min[size_t(c)] >= qr.tex_max[size_t(c)] ||
          qr.tex_max[size_t(c)] > (c == 0 ? a.width : a.height))
        return Fail(where, ": node ", std::to_string(node), ": quad texels outside atlas ",
                    std::to_string(n.atlas));
    for (const auto& v : qr.corner)
      if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
        return Fail(where, ": node ", std::to_string(node), ": non-finite quad corner");
    texels += uint64_t(qr.tex_max[0] - qr.tex_min[0]) * uint64_t(qr.tex_max[1] - qr.tex_min[1]);
  }
  if (texels != n.texels)
    return Fail(where, ": node ", std::to_string(node), ": quads cover ", std::to_string(texels),
                " texels, the record says ", std::to_string(n.texels));
  return out;
}

core::Result<std::vector<RemainingPoint>> Layer::Points(size_t node,
                                                        const std::string& where) const {
  const LayerNode& n = nodes.at(node);
  std::vector<RemainingPoint> out;
  if (!DecodePoints(data.data() + n.point_offset, data.size() - n.point_offset, n.remaining, &out))
    return Fail(where, ": node ", std::to_string(node), ": remaining points truncated");
  return out;
}

core::Status WriteLayerFile(const std::string& dir, const Layer& l) {
  const std::vector<uint8_t> bytes = EncodeLayer(l);
  return core::WriteFileAtomic(
      dir + "/" + kLayerFile,
      std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

core::Result<Layer> ReadLayer(const std::string& dir) {
  const std::string path = dir + "/" + kLayerFile;
  PW_TRY_ASSIGN(std::string s, core::ReadWholeFile(path));
  return ParseLayer(reinterpret_cast<const uint8_t*>(s.data()), s.size(), path);
}

core::Status CheckLayerMatchesModel(const Layer& l, const octree::Model& m,
                                    const std::string& where) {
  if (l.header.model_generation != m.metadata().generation)
    return Fail(where, ": built from model generation ", std::to_string(l.header.model_generation),
                ", the model is at generation ", std::to_string(m.metadata().generation),
                " (rerun pw-prep planes)");
  if (l.nodes.size() != m.nodes().size())
    return Fail(where, ": ", std::to_string(l.nodes.size()), " node records, the model has ",
                std::to_string(m.nodes().size()), " nodes");
  for (size_t i = 0; i < l.nodes.size(); ++i) {
    const octree::Node& n = m.nodes()[i];
    const double side = n.box.max.x - n.box.min.x;
    const double lside = l.nodes[i].cube.max.x - l.nodes[i].cube.min.x;
    if (!(l.nodes[i].key == n.key) || !(l.nodes[i].cube.min == n.box.min) ||
        std::fabs(lside - side) > 1e-9 * side)
      return Fail(where, ": node ", std::to_string(i), " is ", octree::ToString(l.nodes[i].key),
                  ", the model's is ", octree::ToString(n.key));
  }
  return core::Ok();
}

core::Status VerifyAtlasFile(const std::string& dir, const Layer& l, size_t i) {
  const std::string path = dir + "/" + l.AtlasFile(i);
  PW_TRY_ASSIGN(std::string s, octree::ReadWholeFile(path));
  if (s.size() != l.atlases[i].png_bytes)
    return Fail(path, ": ", std::to_string(s.size()), " bytes, the layer says ",
                std::to_string(l.atlases[i].png_bytes));
  if (core::Crc32c(s.data(), s.size()) != l.atlases[i].png_crc)
    return Fail(path, ": checksum mismatch (corrupt atlas)");
  return core::Ok();
}

LayerReport InspectLayer(const octree::Model& m, bool deep) {
  LayerReport rep;
  const std::string dir = m.path() + "/" + kLayerDir;
  const std::string file = dir + "/" + kLayerFile;
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) return rep;
  rep.present = true;
  auto l = ReadLayer(dir);
  if (!l.ok()) {
    rep.problems.push_back(l.error().message);
    return rep;
  }
  rep.layer_bytes = std::filesystem::file_size(file, ec);
  rep.generation = l->header.generation;
  rep.model_generation = l->header.model_generation;
  rep.res = l->header.res;
  rep.atlases = l->atlases.size();
  for (const LayerAtlas& a : l->atlases) rep.atlas_bytes += a.png_bytes;
  rep.stale = l->header.model_generation != m.metadata().generation;
  for (size_t i = 0; i < l->nodes.size(); ++i) {
    const LayerNode& n = l->nodes[i];
    if (rep.levels.size() <= n.key.level) rep.levels.resize(size_t(n.key.level) + 1);
    LayerLevel& lv = rep.levels[n.key.level];
    lv.level = n.key.level;
    lv.nodes++;
    lv.simplified += n.simplified;
    lv.quads += n.quads;
    lv.texels += n.texels;
    lv.remaining += n.remaining;
    if (deep) {
      if (n.quads > 0)
        if (auto q = l->Quads(i, file); !q.ok()) rep.problems.push_back(q.error().message);
      if (n.remaining > 0)
        if (auto p = l->Points(i, file); !p.ok()) rep.problems.push_back(p.error().message);
    }
  }
  if (deep) {
    if (!rep.stale)
      if (auto st = CheckLayerMatchesModel(*l, m, file); !st.ok())
        rep.problems.push_back(st.error().message);
    for (size_t a = 0; a < l->atlases.size(); ++a)
      if (auto st = VerifyAtlasFile(dir, *l, a); !st.ok())
        rep.problems.push_back(st.error().message);
  }
  return rep;
}

}  // namespace pw::planes
