#include "planes/hybrid.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>

#include "acquisition/rng.h"
#include "core/crc32c.h"
#include "image/image.h"
#include "octree/model.h"
#include "octree/store.h"
#include "planes/atlas.h"
#include "planes/cluster.h"
#include "planes/layer.h"

namespace pw::planes {

namespace fs = std::filesystem;
using core::Fail;

namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

Rgb8 ToRgb8(const core::Vec3d& c) {
  auto ch = [](double v) { return uint8_t(std::clamp(std::lround(v), 0l, 255l)); };
  return {ch(c.x), ch(c.y), ch(c.z)};
}

// Makes a renamed file durable: WritePng renames its temporary file into place without fsync.
core::Status FsyncFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return Fail(path, ": cannot open for fsync");
  const int r = ::fsync(fd);
  ::close(fd);
  if (r != 0) return Fail(path, ": fsync failed");
  return core::Ok();
}

struct PendingTexture {
  size_t node = 0, quad = 0;
  image::Image image;
};

class Builder {
 public:
  Builder(const octree::Model& m, const HybridOptions& o, std::string dir, uint64_t generation)
      : m_(m), o_(o), dir_(std::move(dir)), grid_(octree::Grid::Of(m.metadata())) {
    layer_.header.res = o.res;
    layer_.header.planes = uint32_t(o.ransac.planes);
    layer_.header.phi = o.ransac.phi;
    layer_.header.failure_prob = o.ransac.failure_prob;
    layer_.header.model_generation = m.metadata().generation;
    layer_.header.generation = generation;
    layer_.header.seed = o.ransac.seed;
    layer_.nodes.resize(m.nodes().size());
    quads_.resize(m.nodes().size());
    points_.resize(m.nodes().size());
    s_.layer_dir = dir_;
    s_.generation = generation;
    s_.nodes = m.nodes().size();
  }

  core::Result<HybridSummary> Run() {
    const auto t0 = Clock::now();
    if (!m_.nodes().empty()) {
      auto r = Visit(0);
      if (!r.ok()) return r.error();
    }
    s_.levels = levels_;
    auto tw = Clock::now();
    for (size_t i = 0; i < layer_.nodes.size(); ++i) {
      LayerNode& n = layer_.nodes[i];
      n.quad_offset = layer_.data.size();
      BitWriter w;
      for (const auto& q : quads_[i]) EncodeQuad(q, w);
      layer_.data.insert(layer_.data.end(), w.bytes().begin(), w.bytes().end());
      n.point_offset = layer_.data.size();
      const auto bytes = EncodePoints(points_[i]);
      layer_.data.insert(layer_.data.end(), bytes.begin(), bytes.end());
    }
    layer_.header.candidates = uint32_t(s_.candidates);
    // The atlases' renames are durable before the commit names them.
    PW_TRY(octree::FsyncDir(dir_));
    PW_TRY(WriteLayerFile(dir_, layer_));
    s_.layer_bytes = fs::file_size(dir_ + "/" + kLayerFile);
    RemoveStale();
    s_.write_seconds += Since(tw);
    s_.atlases = layer_.atlases.size();
    s_.seconds = Since(t0);
    return s_;
  }

 private:
  // Post-order: returns the node's clustered points (world coordinates) for its parent.
  core::Result<PointSet> Visit(size_t i) {
    const octree::Node& node = m_.nodes()[i];
    auto tc = Clock::now();
    PointSet in;
    if (node.point_count > 0) {
      PW_TRY_ASSIGN(io::PointChunk c, m_.ReadNodeExact(i));
      in.position = std::move(c.position);
      in.q.resize(in.position.size());
      for (size_t k = 0; k < in.position.size(); ++k) in.q[k] = grid_.Quantize(in.position[k]);
      in.color.resize(in.position.size());
      in.weight.assign(in.position.size(), 1);
      for (size_t k = 0; k < in.position.size(); ++k) {
        if (c.has(io::kColor))
          in.color[k] =
              core::Vec3d{double(c.color[k].r), double(c.color[k].g), double(c.color[k].b)} / 257.0;
        else if (c.has(io::kIntensity))
          in.color[k] =
              core::Vec3d{1, 1, 1} * (255.0 * std::clamp(double(c.intensity[k]), 0.0, 1.0));
        else
          in.color[k] = {255, 255, 255};
      }
      s_.input_points += in.size();
    }
    s_.cluster_seconds += Since(tc);
    for (int32_t ch : node.children) {
      if (ch < 0) continue;
      PW_TRY_ASSIGN(PointSet cs, Visit(size_t(ch)));
      tc = Clock::now();
      in.Append(cs);
      s_.cluster_seconds += Since(tc);
    }
    tc = Clock::now();
    const core::Box3d cube = node.box;
    const double side = cube.max.x - cube.min.x;
    const double eps = side / double(o_.res);
    std::vector<std::array<uint32_t, 3>> cells(in.size());
    for (size_t k = 0; k < in.size(); ++k) cells[k] = GridCell(grid_, node.key, in.q[k], o_.res);
    PointSet simp = ClusterCells(in, cells, o_.res);
    in = PointSet{};
    PointSet local = simp;
    for (auto& p : local.position) p -= cube.min;
    s_.cluster_seconds += Since(tc);

    const auto tp = Clock::now();
    RansacOptions ro = o_.ransac;
    ro.seed = prep::sim::HashKeys(o_.ransac.seed, node.key.level, node.key.x,
                                  (uint64_t(node.key.y) << 32) | node.key.z);
    const Detection det = DetectPlanes(local.position, eps, side, ro);
    s_.candidates = det.candidates;
    s_.plane_seconds += Since(tp);

    const auto tt = Clock::now();
    LayerNode& ln = layer_.nodes[i];
    ln.key = node.key;
    ln.cube = cube;
    ln.simplified = uint32_t(simp.size());
    ln.quads = uint32_t(det.planes.size());
    ln.remaining = uint32_t(det.remaining.size());
    const size_t group = Group(i);
    for (const Plane& pl : det.planes) {
      QuadRecord qr;
      const auto c = pl.quad.corner();
      for (size_t k = 0; k < 4; ++k) qr.corner[k] = {float(c[k].x), float(c[k].y), float(c[k].z)};
      image::Image tex = SplatTexture(pl.quad, local, pl.inliers);
      FillTextureGaps(tex);
      pending_[group].push_back({i, quads_[i].size(), std::move(tex)});
      quads_[i].push_back(qr);
      ln.texels += pl.quad.texels();
    }
    for (uint32_t r : det.remaining)
      points_[i].push_back(QuantizePoint(simp.position[r], cube, ToRgb8(simp.color[r])));
    if (levels_.size() <= node.key.level) levels_.resize(size_t(node.key.level) + 1);
    LevelStats& ls = levels_[node.key.level];
    ls.level = node.key.level;
    ls.nodes++;
    ls.simplified += simp.size();
    ls.planes += det.planes.size();
    ls.quads += det.planes.size();
    ls.texels += ln.texels;
    ls.remaining += det.remaining.size();
    s_.texture_seconds += Since(tt);

    // Every node whose atlas this node keys (its grandchildren; the root also keys itself and
    // its children) is done now.
    auto it = pending_.find(i);
    if (it != pending_.end()) {
      auto st = PackGroup(i, it->second);
      pending_.erase(it);
      if (!st.ok()) return st.error();
    }
    if (o_.progress) o_.progress({"planes", ++done_, m_.nodes().size(), "nodes"});
    return simp;
  }

  // The node whose atlas holds node i's quads: its grandparent, the root for levels 0-2.
  size_t Group(size_t i) const {
    size_t g = i;
    for (int up = 0; up < 2; ++up)
      if (m_.nodes()[g].parent >= 0) g = size_t(m_.nodes()[g].parent);
    return g;
  }

  core::Status PackGroup(size_t g, std::vector<PendingTexture>& tex) {
    const auto tt = Clock::now();
    std::vector<Size2> rects;
    for (const auto& t : tex) rects.push_back({uint32_t(t.image.width), uint32_t(t.image.height)});
    const uint32_t width = AtlasWidth(rects, 1);
    const Packing p = ShelfPack(rects, width, 1);
    const std::string name = dir_ + "/" + layer_.AtlasFile(layer_.atlases.size());
    if (p.width > 65535 || p.height > 65535)
      return Fail(name, ": atlas of node ", octree::ToString(m_.nodes()[g].key), " would be ",
                  std::to_string(p.width), "x", std::to_string(p.height),
                  " texels (at most 65535 per side)");
    image::Image atlas(int(p.width), int(p.height));
    const uint32_t index = uint32_t(layer_.atlases.size());
    for (size_t k = 0; k < tex.size(); ++k) {
      Blit(tex[k].image, p.at[k], atlas);
      QuadRecord& q = quads_[tex[k].node][tex[k].quad];
      q.tex_min = {uint16_t(p.at[k].x), uint16_t(p.at[k].y)};
      q.tex_max = {uint16_t(p.at[k].x + rects[k].w), uint16_t(p.at[k].y + rects[k].h)};
      layer_.nodes[tex[k].node].atlas = index;
    }
    tex.clear();
    s_.texture_seconds += Since(tt);
    const auto tw = Clock::now();
    PW_TRY(image::WritePng(name, atlas));
    PW_TRY(FsyncFile(name));
    PW_TRY_ASSIGN(std::string bytes, octree::ReadWholeFile(name));
    layer_.atlases.push_back({m_.nodes()[g].key, p.width, p.height, bytes.size(),
                              core::Crc32c(bytes.data(), bytes.size())});
    s_.atlas_bytes += bytes.size();
    s_.write_seconds += Since(tw);
    return core::Ok();
  }

  // Atlases of other generations and temporary files (no committed layer refers to them).
  void RemoveStale() {
    const std::string keep = "atlas-" + std::to_string(layer_.header.generation) + "-";
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir_, ec)) {
      const std::string n = e.path().filename().string();
      const bool atlas = n.rfind("atlas-", 0) == 0 && n.rfind(keep, 0) != 0;
      const bool tmp = n.size() > 4 && n.compare(n.size() - 4, 4, ".tmp") == 0;
      if (atlas || tmp) fs::remove(e.path(), ec);
    }
  }

  const octree::Model& m_;
  const HybridOptions& o_;
  std::string dir_;
  octree::Grid grid_;
  Layer layer_;
  std::vector<std::vector<QuadRecord>> quads_;
  std::vector<std::vector<RemainingPoint>> points_;
  std::map<size_t, std::vector<PendingTexture>> pending_;
  std::vector<LevelStats> levels_;
  HybridSummary s_;
  uint64_t done_ = 0;
};

}  // namespace

std::array<uint32_t, 3> GridCell(const octree::Grid& g, const octree::NodeKey& k,
                                 const octree::IVec3& q, uint32_t res) {
  const octree::IVec3 mn = g.NodeMin(k);
  const int64_t side = g.Side(k.level);
  std::array<uint32_t, 3> c{};
  for (size_t a = 0; a < 3; ++a) {
    const int64_t rel = q[a] - mn[a];
    // rel * res < 2^42 for cubes of at most 2^32 units; floor division for negative rel.
    const int64_t t = rel >= 0 ? rel * int64_t(res) / side : -1;
    c[a] = uint32_t(std::clamp<int64_t>(t, 0, int64_t(res) - 1));
  }
  return c;
}

core::Result<HybridSummary> BuildHybrid(const std::string& model_dir, const HybridOptions& o) {
  if (o.res < 1 || o.res > 1024)
    return Fail("planes: --res ", std::to_string(o.res), " outside 1..1024");
  if (!(o.ransac.phi > 0) || !std::isfinite(o.ransac.phi))
    return Fail("planes: --phi must be a positive number");
  if (!(o.ransac.failure_prob > 0 && o.ransac.failure_prob < 1))
    return Fail("planes: --failure-prob must be in (0, 1)");
  if (o.ransac.planes < 1) return Fail("planes: --planes must be at least 1");
  PW_TRY_ASSIGN(octree::Model m, octree::Model::Open(model_dir));
  const std::string dir = model_dir + "/" + kLayerDir;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Fail(dir, ": cannot create: ", ec.message());
  uint64_t generation = 1;
  if (fs::exists(dir + "/" + kLayerFile)) {
    auto old = ReadLayer(dir);
    if (old.ok()) generation = old->header.generation + 1;
  }
  Builder b(m, o, dir, generation);
  return b.Run();
}

}  // namespace pw::planes
