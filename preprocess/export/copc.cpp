// COPC 1.0 export (docs/formats/copc.md).
#include "export/copc.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/bytes.h"
#include "io/copc.h"
#include "io/point_chunk.h"
#include "octree/format.h"

namespace pw::exporter {

namespace {

using core::LoadLE;
using core::StoreLE;

}  // namespace

core::Result<CopcExportSummary> ExportCopc(const octree::Model& model, const std::string& path,
                                           const CopcExportOptions& options) {
  const octree::Metadata& m = model.metadata();
  const auto& nodes = model.nodes();
  if (nodes.empty() || m.total_points == 0)
    return core::Fail(model.path(), ": the model holds no points; nothing to export");
  const octree::RecordLayout in = octree::RecordLayout::For(m.attributes);
  if (in.bytes != m.record_bytes)
    return core::Fail(model.path(), ": record size ", std::to_string(m.record_bytes),
                      " does not match the attributes' ", std::to_string(in.bytes));
  const bool color = m.attributes & io::kColor;
  const bool intensity = m.attributes & io::kIntensity;
  const bool scan = m.attributes & io::kScanIndex;
  io::CopcParams p;
  p.point_format = color ? 7 : 6;
  p.record_length = color ? 36 : 30;
  const octree::Grid g = octree::Grid::Of(m);
  const double side = double(g.Side(0)) * g.resolution;
  for (int a = 0; a < 3; ++a) {
    p.scale[a] = g.resolution;
    p.offset[a] = g.origin[a];
    p.center[a] = g.origin[a] + double(g.cube_min[a]) * g.resolution + side / 2;
  }
  p.halfsize = side / 2;
  p.spacing = nodes[0].spacing > 0 ? nodes[0].spacing : side / 128.0;
  PW_TRY_ASSIGN(auto w, io::CopcWriter::Create(path, p));

  CopcExportSummary sum;
  sum.point_format = p.point_format;
  std::vector<uint8_t> out;
  uint64_t done = 0;
  for (size_t i = 0; i < nodes.size(); ++i) {
    const octree::Node& n = nodes[i];
    if (n.key.level > 31)
      return core::Fail(model.path(), ": node ", octree::ToString(n.key),
                        " is deeper than COPC's 32-bit voxel keys allow");
    auto raw = model.ReadNodeRaw(i);
    if (!raw.ok()) return raw.error();
    const size_t count = size_t(n.point_count);
    if (raw->size() != count * m.record_bytes)
      return core::Fail(model.path(), ": node ", octree::ToString(n.key), ": ",
                        std::to_string(raw->size()), " bytes for ", std::to_string(count),
                        " points");
    out.assign(count * p.record_length, 0);
    for (size_t k = 0; k < count; ++k) {
      const uint8_t* r = raw->data() + k * m.record_bytes;
      uint8_t* o = out.data() + k * p.record_length;
      std::memcpy(o, r, 12);  // int32 x, y, z: world = origin + q * resolution = offset + q * scale
      if (intensity) {
        const float f = LoadLE<float>(r + in.intensity);
        const double v = std::isfinite(f) ? std::clamp(double(f), 0.0, 1.0) : 0.0;
        StoreLE(o + 12, uint16_t(std::lround(v * 65535.0)));
      }
      o[14] = 0x11;                                              // return 1 of 1
      if (scan) StoreLE(o + 20, LoadLE<uint16_t>(r + in.scan));  // point source id
      if (color) std::memcpy(o + 30, r + in.color, 6);
    }
    const io::CopcKey key{int32_t(n.key.level), int32_t(n.key.x), int32_t(n.key.y),
                          int32_t(n.key.z)};
    PW_TRY(w->AddNode(key, out.data(), count));
    done += count;
    if (options.progress) options.progress({"writing COPC nodes", done, m.total_points, "points"});
  }
  if (done != m.total_points)
    return core::Fail(model.path(), ": the nodes hold ", std::to_string(done),
                      " points but model.json says ", std::to_string(m.total_points));
  PW_TRY_ASSIGN(io::CopcSummary s, w->Finish());
  sum.points = s.points;
  sum.nodes = s.nodes;
  sum.bytes = s.bytes;
  sum.hierarchy_bytes = s.hierarchy_bytes;
  sum.depth = s.depth;
  return sum;
}

}  // namespace pw::exporter
