// Potree 2.0 export (docs/formats/potree.md).
#include "export/potree.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <limits>

#include <nlohmann/json.hpp>

#include "core/bytes.h"
#include "core/file.h"
#include "io/point_chunk.h"

namespace pw::exporter {

namespace {

namespace fs = std::filesystem;

// Offsets of the model's stored attributes in one record (docs/formats/model.md).
struct ModelLayout {
  int intensity = -1, color = -1, scan = -1;
};

ModelLayout LayoutOf(uint32_t attributes) {
  ModelLayout l;
  int at = 12;
  if (attributes & io::kIntensity) l.intensity = at, at += 4;
  if (attributes & io::kColor) l.color = at, at += 6;
  if (attributes & io::kNormal) at += 12;
  if (attributes & io::kRowCol) at += 8;
  if (attributes & io::kScanIndex) l.scan = at, at += 2;
  return l;
}

using core::LoadLE;
using core::StoreLE;

// One hierarchy chunk: its nodes (model indices) in breadth-first order, children in Potree's
// index order; the chunk's root first. `proxy` marks nodes written as proxies of later chunks.
struct Chunk {
  std::vector<int32_t> nodes;
  std::vector<bool> proxy;
  uint64_t offset = 0;
  uint64_t bytes() const { return nodes.size() * kPotreeNodeRecordBytes; }
};

nlohmann::ordered_json Vec(const core::Vec3d& v) { return {v.x, v.y, v.z}; }

}  // namespace

core::Result<PotreeSummary> ExportPotree(const octree::Model& model, const std::string& dir,
                                         const PotreeOptions& options) {
  const octree::Metadata& m = model.metadata();
  const auto& nodes = model.nodes();
  if (nodes.empty() || m.total_points == 0)
    return core::Fail(model.path(), ": the model holds no points; nothing to export");
  if (options.hierarchy_step < 1 || options.hierarchy_step > 16)
    return core::Fail("export-potree: hierarchy step must be in [1, 16], got ",
                      std::to_string(options.hierarchy_step));
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return core::Fail(dir, ": cannot create the directory: ", ec.message());

  // Potree attributes: position always, then what the model stores.
  const ModelLayout in = LayoutOf(m.attributes);
  PotreeSummary sum;
  sum.attributes.push_back("position");
  uint32_t out_bytes = 12;
  int out_intensity = -1, out_rgb = -1, out_source = -1;
  if (in.intensity >= 0) out_intensity = int(out_bytes), out_bytes += 2;
  if (in.intensity >= 0) sum.attributes.push_back("intensity");
  if (in.scan >= 0) out_source = int(out_bytes), out_bytes += 2;
  if (in.scan >= 0) sum.attributes.push_back("point source id");
  if (in.color >= 0) out_rgb = int(out_bytes), out_bytes += 6;
  if (in.color >= 0) sum.attributes.push_back("rgb");
  sum.point_bytes = out_bytes;

  // Hierarchy chunks: a chunk rooted at level L holds its subtree down to level L + step; nodes
  // at that last level that have children are proxies, each the root of a chunk of its own.
  std::vector<Chunk> chunks;
  std::deque<int32_t> chunk_roots{0};
  while (!chunk_roots.empty()) {
    const int32_t root = chunk_roots.front();
    chunk_roots.pop_front();
    Chunk c;
    const int bottom = nodes[size_t(root)].key.level + options.hierarchy_step;
    std::deque<int32_t> q{root};
    while (!q.empty()) {
      const int32_t i = q.front();
      q.pop_front();
      const octree::Node& n = nodes[size_t(i)];
      const bool proxy = n.key.level == bottom && !n.is_leaf();
      c.nodes.push_back(i);
      c.proxy.push_back(proxy);
      if (proxy) {
        chunk_roots.push_back(i);
        continue;
      }
      for (int p = 0; p < 8; ++p) {
        const int32_t child = n.children[size_t(PotreeChildIndex(p))];
        if (child >= 0) q.push_back(child);
      }
    }
    chunks.push_back(std::move(c));
  }
  uint64_t at = 0;
  std::vector<int64_t> chunk_of_root(nodes.size(), -1);
  for (size_t k = 0; k < chunks.size(); ++k) {
    chunks[k].offset = at;
    at += chunks[k].bytes();
    chunk_of_root[size_t(chunks[k].nodes[0])] = int64_t(k);
  }
  sum.hierarchy_bytes = at;
  sum.hierarchy_chunks = chunks.size();

  // octree.bin: every node's points, in the order of the chunks (breadth first).
  std::vector<uint64_t> data_offset(nodes.size(), 0);
  core::AtomicFileWriter octree_bin;
  auto st = octree_bin.Open(dir + "/octree.bin");
  if (!st.ok()) return st.error();
  uint64_t intensity_min = 65535, intensity_max = 0, source_min = 65535, source_max = 0;
  uint64_t rgb_min[3] = {65535, 65535, 65535}, rgb_max[3] = {0, 0, 0};
  std::vector<uint8_t> out;
  uint64_t done = 0;
  for (const Chunk& c : chunks) {
    for (size_t k = 0; k < c.nodes.size(); ++k) {
      if (k == 0 && &c != &chunks[0]) continue;  // written as the proxy of the parent chunk
      const size_t i = size_t(c.nodes[k]);
      const octree::Node& n = nodes[i];
      if (n.point_count > std::numeric_limits<uint32_t>::max())
        return core::Fail(model.path(), ": node ", octree::ToString(n.key), " holds ",
                          std::to_string(n.point_count),
                          " points, more than Potree's 32-bit count");
      sum.depth = std::max(sum.depth, int(n.key.level));
      auto raw = model.ReadNodeRaw(i);
      if (!raw.ok()) return raw.error();
      const size_t count = size_t(n.point_count);
      out.assign(count * out_bytes, 0);
      for (size_t p = 0; p < count; ++p) {
        const uint8_t* r = raw->data() + p * m.record_bytes;
        uint8_t* o = out.data() + p * out_bytes;
        std::memcpy(o, r, 12);  // int32 x, y, z: world = offset + q * scale
        if (out_intensity >= 0) {
          const float f = LoadLE<float>(r + in.intensity);
          const double v = std::isfinite(f) ? std::clamp(double(f), 0.0, 1.0) : 0.0;
          const auto u = uint16_t(std::lround(v * 65535.0));
          intensity_min = std::min<uint64_t>(intensity_min, u);
          intensity_max = std::max<uint64_t>(intensity_max, u);
          StoreLE(o + out_intensity, u);
        }
        if (out_source >= 0) {
          const auto s = LoadLE<uint16_t>(r + in.scan);
          source_min = std::min<uint64_t>(source_min, s);
          source_max = std::max<uint64_t>(source_max, s);
          StoreLE(o + out_source, s);
        }
        if (out_rgb >= 0) {
          std::memcpy(o + out_rgb, r + in.color, 6);
          for (int ch = 0; ch < 3; ++ch) {
            const auto v = LoadLE<uint16_t>(r + in.color + 2 * ch);
            rgb_min[ch] = std::min<uint64_t>(rgb_min[ch], v);
            rgb_max[ch] = std::max<uint64_t>(rgb_max[ch], v);
          }
        }
      }
      data_offset[i] = sum.octree_bytes;
      st = octree_bin.Write(out.data(), out.size());
      if (!st.ok()) return st.error();
      sum.octree_bytes += out.size();
      sum.points += count;
      ++sum.nodes;
      done += count;
      if (options.progress)
        options.progress({"writing octree.bin", done, m.total_points, "points"});
    }
  }
  if (sum.points != m.total_points)
    return core::Fail(model.path(), ": the nodes hold ", std::to_string(sum.points),
                      " points but model.json says ", std::to_string(m.total_points));

  // hierarchy.bin: 22 bytes per node: type, child mask, point count, byte offset, byte size.
  std::vector<uint8_t> hier(size_t(sum.hierarchy_bytes), 0);
  for (const Chunk& c : chunks) {
    for (size_t k = 0; k < c.nodes.size(); ++k) {
      const size_t i = size_t(c.nodes[k]);
      const octree::Node& n = nodes[i];
      uint8_t* r = hier.data() + c.offset + k * kPotreeNodeRecordBytes;
      uint8_t mask = 0;
      for (int o = 0; o < 8; ++o)
        if (n.child_mask & (1u << o)) mask |= uint8_t(1u << PotreeChildIndex(o));
      uint8_t type = n.is_leaf() ? 1 : 0;
      uint64_t offset = data_offset[i], bytes = n.point_count * out_bytes;
      if (c.proxy[k]) {
        const Chunk& target = chunks[size_t(chunk_of_root[i])];
        type = 2;
        offset = target.offset;
        bytes = target.bytes();
      }
      r[0] = type;
      r[1] = mask;
      StoreLE(r + 2, uint32_t(n.point_count));
      StoreLE(r + 6, offset);
      StoreLE(r + 14, bytes);
    }
  }
  core::AtomicFileWriter hierarchy_bin;
  st = hierarchy_bin.Open(dir + "/hierarchy.bin");
  if (st.ok()) st = hierarchy_bin.Write(hier.data(), hier.size());
  if (!st.ok()) return st.error();

  // metadata.json
  const double scale = m.resolution;
  nlohmann::ordered_json attrs = nlohmann::ordered_json::array();
  attrs.push_back({{"name", "position"},
                   {"description", ""},
                   {"size", 12},
                   {"numElements", 3},
                   {"elementSize", 4},
                   {"type", "int32"},
                   {"min", Vec(m.bounds.min)},
                   {"max", Vec(m.bounds.max)}});
  auto scalar = [&](const char* name, uint64_t lo, uint64_t hi) {
    attrs.push_back({{"name", name},
                     {"description", ""},
                     {"size", 2},
                     {"numElements", 1},
                     {"elementSize", 2},
                     {"type", "uint16"},
                     {"min", {lo}},
                     {"max", {hi}}});
  };
  if (out_intensity >= 0) scalar("intensity", intensity_min, intensity_max);
  if (out_source >= 0) scalar("point source id", source_min, source_max);
  if (out_rgb >= 0)
    attrs.push_back({{"name", "rgb"},
                     {"description", ""},
                     {"size", 6},
                     {"numElements", 3},
                     {"elementSize", 2},
                     {"type", "uint16"},
                     {"min", {rgb_min[0], rgb_min[1], rgb_min[2]}},
                     {"max", {rgb_max[0], rgb_max[1], rgb_max[2]}}});
  const octree::Node& root = nodes[0];
  const double side = root.box.size().x;
  const double spacing = root.spacing > 0 ? root.spacing : side / 128.0;
  std::string name = options.name;
  if (name.empty()) name = fs::path(model.path()).lexically_normal().filename().string();
  if (name.empty())
    name = fs::path(model.path()).lexically_normal().parent_path().filename().string();
  nlohmann::ordered_json meta = {
      {"version", "2.0"},
      {"name", name},
      {"description", "exported by " + m.generator},
      {"points", sum.points},
      {"projection", ""},
      {"hierarchy",
       {{"firstChunkSize", chunks[0].bytes()},
        {"stepSize", options.hierarchy_step},
        {"depth", sum.depth}}},
      {"offset", Vec(m.origin)},
      {"scale", {scale, scale, scale}},
      {"spacing", spacing},
      {"boundingBox", {{"min", Vec(root.box.min)}, {"max", Vec(root.box.max)}}},
      {"encoding", "DEFAULT"},
      {"attributes", attrs}};
  const std::string text = meta.dump(2) + "\n";
  core::AtomicFileWriter metadata_json;
  st = metadata_json.Open(dir + "/metadata.json");
  if (st.ok()) st = metadata_json.Write(text.data(), text.size());
  if (st.ok()) st = octree_bin.Commit();
  if (st.ok()) st = hierarchy_bin.Commit();
  if (st.ok()) st = metadata_json.Commit();
  if (!st.ok()) return st.error();
  return sum;
}

}  // namespace pw::exporter
