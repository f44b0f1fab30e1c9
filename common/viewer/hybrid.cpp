#include "viewer/hybrid.h"

#include <algorithm>
#include <cmath>

#include "octree/model.h"
#include "planes/layer.h"
#include "visibility/culling.h"

namespace pw::viewer {

core::Result<HybridScene> LoadHybridScene(const octree::Model& model) {
  const std::string dir = model.path() + "/" + planes::kLayerDir;
  const std::string file = dir + "/" + planes::kLayerFile;
  PW_TRY_ASSIGN(planes::Layer layer, planes::ReadLayer(dir));
  PW_TRY(planes::CheckLayerMatchesModel(layer, model, file));
  HybridScene s;
  s.res = layer.header.res;
  s.atlases.resize(layer.atlases.size());
  for (size_t a = 0; a < layer.atlases.size(); ++a) {
    PW_TRY(planes::VerifyAtlasFile(dir, layer, a));
    const std::string path = dir + "/" + layer.AtlasFile(a);
    PW_TRY_ASSIGN(s.atlases[a], image::ReadImage(path));
    if (s.atlases[a].width != int(layer.atlases[a].width) ||
        s.atlases[a].height != int(layer.atlases[a].height))
      return core::Fail(path, ": ", std::to_string(s.atlases[a].width), "x",
                        std::to_string(s.atlases[a].height), " pixels, the layer says ",
                        std::to_string(layer.atlases[a].width), "x",
                        std::to_string(layer.atlases[a].height));
    s.bytes += s.atlases[a].rgba.size();
  }
  s.nodes.resize(layer.nodes.size());
  for (size_t i = 0; i < layer.nodes.size(); ++i) {
    const planes::LayerNode& ln = layer.nodes[i];
    HybridNode& n = s.nodes[i];
    n.cube = ln.cube;
    n.eps = (ln.cube.max.x - ln.cube.min.x) / double(s.res);
    n.bounds = ln.cube;
    if (ln.quads > 0) {
      PW_TRY_ASSIGN(auto quads, layer.Quads(i, file));
      n.atlas = ln.atlas;
      n.quads.reserve(quads.size());
      for (const planes::QuadRecord& q : quads) {
        render::DrawQuad d;
        d.corner = q.corner;
        d.tex_min = q.tex_min;
        d.tex_max = q.tex_max;
        for (const core::Vec3f& c : q.corner)
          n.bounds.extend(ln.cube.min + core::Vec3d{double(c.x), double(c.y), double(c.z)});
        n.quads.push_back(d);
      }
      s.texels += ln.texels;
    }
    if (ln.remaining > 0) {
      PW_TRY_ASSIGN(auto pts, layer.Points(i, file));
      n.local.reserve(pts.size());
      n.rgba8.reserve(pts.size());
      for (const planes::RemainingPoint& r : pts) {
        const core::Vec3d p = planes::DequantizePoint(r, ln.cube) - ln.cube.min;
        n.local.push_back({float(p.x), float(p.y), float(p.z)});
        n.rgba8.push_back(uint32_t(r.color.r) | uint32_t(r.color.g) << 8 |
                          uint32_t(r.color.b) << 16 | 0xFF000000u);
      }
    }
    const core::Vec3d g{n.eps, n.eps, n.eps};
    n.bounds = {n.bounds.min - g, n.bounds.max + g};
    s.quads += n.quads.size();
    s.points += n.local.size();
    s.bytes += n.quads.size() * sizeof(render::DrawQuad) + n.local.size() * 16;
  }
  return s;
}

double HybridError(const HybridScene& scene, size_t n, const core::View& view, double focal_px) {
  const HybridNode& h = scene.nodes[n];
  const double d = std::max(visibility::DistanceToBox(view.position, h.cube), view.near_plane);
  return h.eps * focal_px / d;
}

// Half a pixel's diagonal: the farthest a pixel centre lies from an edge through its pixel.
constexpr double kHalfDiagonal = 0.70710678118654752;

double CrackHidingGrow(const HybridScene& scene, size_t n, const core::View& view,
                       double focal_px) {
  const HybridNode& h = scene.nodes[n];
  double far = 0;
  for (int c = 0; c < 8; ++c) {
    const core::Vec3d corner{c & 1 ? h.cube.max.x : h.cube.min.x,
                             c & 2 ? h.cube.max.y : h.cube.min.y,
                             c & 4 ? h.cube.max.z : h.cube.min.z};
    far = std::max(far, core::Norm(corner - view.position));
  }
  return std::max(h.eps, focal_px > 0 ? kHalfDiagonal * far / focal_px : 0.0);
}

std::vector<int32_t> HybridCut(const HybridScene& scene, const std::vector<octree::Node>& nodes,
                               const HybridCutParams& p) {
  std::vector<int32_t> out;
  if (nodes.empty() || scene.nodes.size() != nodes.size()) return out;
  const visibility::FrustumCuller culler(p.view, p.cull);
  auto marked = [&](int32_t n) { return !p.marked || (*p.marked)[size_t(n)] != 0; };
  std::vector<int32_t> stack{0};
  while (!stack.empty()) {
    const int32_t n = stack.back();
    stack.pop_back();
    if (!marked(n) || !culler.Visible(scene.nodes[size_t(n)].bounds)) continue;
    bool refine = HybridError(scene, size_t(n), p.view, p.focal_px) > p.screen_error;
    bool any_child = false;
    for (int32_t c : nodes[size_t(n)].children)
      if (c >= 0 && marked(c)) any_child = true;
    if (refine && any_child) {
      for (int32_t c : nodes[size_t(n)].children)
        if (c >= 0) stack.push_back(c);
    } else {
      out.push_back(n);
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace pw::viewer
