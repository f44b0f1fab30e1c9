// Paper 003's mesh colouring (mesh_color.h, docs/tools/mesh-color.md).
#include "mesh_color/mesh_color.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "registration/colorize.h"

namespace pw::mesh_color {

using core::Vec3d;

namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Projection of p into a view and the depth test against its depth image (+inf: nothing in
// front along that pixel, so visible).
bool Visible(const raster::Camera& cam, const raster::DepthBuffer& d, const Vec3d& p, double tol,
             double& u, double& v, double& z, size_t& pixel) {
  if (!raster::Project(cam, p, u, v, z)) return false;
  if (!(u >= -0.5 && u < cam.width - 0.5 && v >= -0.5 && v < cam.height - 0.5)) return false;
  const int x = std::clamp(int(std::floor(u + 0.5)), 0, cam.width - 1);
  const int y = std::clamp(int(std::floor(v + 0.5)), 0, cam.height - 1);
  pixel = d.index(x, y);
  const double depth = d.z[pixel];
  return !(z > depth + tol * z);
}

// Bilinear colour at (u, v) (pixel centres at integers, as reg::SampleBilinear) from the texels
// whose depth matches z within the tolerance: at a silhouette the background or an occluder
// does not bleed into the sample. With all four texels matching (or none) it is the plain
// bilinear sample. Returns whether texels were left out.
bool SampleDepthAware(const image::Image& img, const raster::DepthBuffer& d, double u, double v,
                      double z, double tol, double rgb[3]) {
  const double uc = std::clamp(u, 0.0, double(img.width - 1));
  const double vc = std::clamp(v, 0.0, double(img.height - 1));
  const int x0 = std::min(int(uc), img.width - 1), y0 = std::min(int(vc), img.height - 1);
  const int x1 = std::min(x0 + 1, img.width - 1), y1 = std::min(y0 + 1, img.height - 1);
  const double fx = uc - x0, fy = vc - y0;
  const int xs[4] = {x0, x1, x0, x1}, ys[4] = {y0, y0, y1, y1};
  const double w[4] = {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy};
  double wsum = 0, acc[3] = {0, 0, 0};
  int matching = 0;
  for (int i = 0; i < 4; ++i) {
    const double dz = d.depth(xs[i], ys[i]);
    if (!(std::abs(dz - z) <= tol * z)) continue;
    ++matching;
    wsum += w[i];
    const uint8_t* p = img.at(xs[i], ys[i]);
    for (int c = 0; c < 3; ++c) acc[c] += w[i] * p[c];
  }
  if (matching == 4 || !(wsum > 0)) {
    reg::SampleBilinear(img, u, v, rgb);
    return matching != 4;
  }
  for (int c = 0; c < 3; ++c) rgb[c] = acc[c] / wsum;
  return true;
}

uint64_t EdgeKey(uint32_t a, uint32_t b) {
  if (a > b) std::swap(a, b);
  return (uint64_t(a) << 32) | b;
}

}  // namespace

int Resolution(double alpha, double density, int max_resolution) {
  if (!(alpha > 0) || !(density > 0)) return 1;
  const double r = std::ceil(std::sqrt(density * alpha));
  if (!(r < double(max_resolution))) return std::max(1, max_resolution);
  return std::max(1, int(r));
}

uint64_t SamplesPerTriangle(int r) { return uint64_t(r + 1) * uint64_t(r + 2) / 2; }

void PixelMetrics::Add(const PixelMetrics& o) {
  depth_pixels += o.depth_pixels;
  used_pixels += o.used_pixels;
  hit_pixels += o.hit_pixels;
  hits += o.hits;
}

PixelMetrics CountPixels(const std::vector<uint8_t>& finite, const std::vector<uint32_t>& count) {
  PixelMetrics m;
  for (size_t p = 0; p < finite.size(); ++p) {
    const uint32_t c = p < count.size() ? count[p] : 0;
    m.depth_pixels += finite[p] != 0;
    m.used_pixels += finite[p] != 0 && c > 0;
    m.hit_pixels += c > 0;
    m.hits += c;
  }
  return m;
}

Samples Upsample(const std::vector<Vec3d>& vertices,
                 const std::vector<std::array<uint32_t, 3>>& faces,
                 const std::vector<int>& resolution) {
  Samples s;
  // Face normals weighted by area (the cross product's length is twice the area).
  std::vector<Vec3d> vnormal(vertices.size());
  std::vector<uint32_t> vindex(vertices.size(), UINT32_MAX);
  std::vector<Vec3d> fn(faces.size());
  for (size_t f = 0; f < faces.size(); ++f) {
    const auto& t = faces[f];
    fn[f] = core::Cross(vertices[t[1]] - vertices[t[0]], vertices[t[2]] - vertices[t[0]]);
    // Orient the face normals of a vertex consistently with the first one met (meshes with
    // mixed winding would otherwise cancel); blending uses |cos| anyway.
    for (uint32_t v : t) {
      const double sg = core::Dot(vnormal[v], fn[f]) < 0 ? -1 : 1;
      vnormal[v] += fn[f] * sg;
    }
  }
  auto unit = [](const Vec3d& n) {
    const double l = core::Norm(n);
    return l > 0 ? n / l : Vec3d{};
  };
  for (const auto& t : faces)
    for (uint32_t v : t)
      if (vindex[v] == UINT32_MAX) {
        vindex[v] = uint32_t(s.position.size());
        s.position.push_back(vertices[v]);
        s.normal.push_back(unit(vnormal[v]));
      }
  s.vertices = s.position.size();
  // Edges: the largest R of the faces that share them, and the sum of their normals.
  struct EdgeInfo {
    int r = 1;
    Vec3d n;
  };
  std::unordered_map<uint64_t, EdgeInfo> edges;
  edges.reserve(faces.size() * 2);
  std::vector<uint64_t> order;  // first-seen order, for a deterministic output
  for (size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const uint64_t key = EdgeKey(faces[f][k], faces[f][(k + 1) % 3]);
      auto [it, fresh] = edges.try_emplace(key);
      if (fresh) order.push_back(key);
      it->second.r = std::max(it->second.r, resolution[f]);
      const double sg = core::Dot(it->second.n, fn[f]) < 0 ? -1 : 1;
      it->second.n += fn[f] * sg;
    }
  for (uint64_t key : order) {
    const EdgeInfo& e = edges[key];
    const Vec3d a = vertices[key >> 32], b = vertices[key & 0xffffffffu];
    const Vec3d n = unit(e.n);
    for (int k = 1; k < e.r; ++k) {
      const double t = double(k) / e.r;
      s.position.push_back(a + (b - a) * t);
      s.normal.push_back(n);
    }
  }
  s.edge_samples = s.position.size() - s.vertices;
  // Face interiors: barycentrics (i/R, j/R, (R - i - j)/R) with all three positive.
  for (size_t f = 0; f < faces.size(); ++f) {
    const int r = resolution[f];
    const Vec3d &a = vertices[faces[f][0]], &b = vertices[faces[f][1]], &c = vertices[faces[f][2]];
    const Vec3d n = unit(fn[f]);
    for (int i = 1; i < r; ++i)
      for (int j = 1; i + j < r; ++j) {
        const double li = double(i) / r, lj = double(j) / r, lk = double(r - i - j) / r;
        s.position.push_back(a * li + b * lj + c * lk);
        s.normal.push_back(n);
      }
  }
  s.face_samples = s.position.size() - s.vertices - s.edge_samples;
  return s;
}

core::Result<Output> ColorMesh(const io::Mesh& mesh, const std::vector<View>& views,
                               const std::vector<image::Image>& images, const Options& o,
                               const core::ProgressFn& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!(o.density > 0) || !std::isfinite(o.density))
    return core::Fail("mesh-color: the density K must be a positive number");
  if (o.max_resolution < 1) return core::Fail("mesh-color: the largest resolution must be >= 1");
  if (o.uniform_resolution < 0) return core::Fail("mesh-color: a uniform resolution must be >= 1");
  if (!(o.depth_tolerance >= 0) || !std::isfinite(o.depth_tolerance))
    return core::Fail("mesh-color: the depth tolerance must be >= 0");
  if (views.size() != images.size()) return core::Fail("mesh-color: one image per view is needed");
  if (views.empty()) return core::Fail("mesh-color: no views");
  std::vector<raster::Camera> cams;
  for (size_t k = 0; k < views.size(); ++k) {
    const View& v = views[k];
    const std::string where = "view " + std::to_string(k) + " (\"" + v.name + "\"): ";
    if (images[k].width != v.intrinsics.width || images[k].height != v.intrinsics.height)
      return core::Fail(where, "image ", v.image, " is ", std::to_string(images[k].width), "x",
                        std::to_string(images[k].height), " but the intrinsics say ",
                        std::to_string(v.intrinsics.width), "x",
                        std::to_string(v.intrinsics.height));
    raster::Camera c = ToRasterCamera(v);
    c.near_plane = o.near_plane;
    if (auto st = raster::Validate(c); !st.ok()) return core::Fail(where, st.error().message);
    cams.push_back(c);
  }
  Output out;
  Report& rep = out.report;
  // Faces: indices in range (the reader checks them too), zero-area ones skipped and counted.
  std::vector<std::array<uint32_t, 3>> faces;
  faces.reserve(mesh.faces.size());
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& t = mesh.faces[f];
    for (uint32_t i : t)
      if (i >= mesh.vertices.size())
        return core::Fail("mesh-color: face ", std::to_string(f), ": vertex index ",
                          std::to_string(i), " out of range (",
                          std::to_string(mesh.vertices.size()), " vertices)");
    const Vec3d &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    if (!core::IsFinite(a) || !core::IsFinite(b) || !core::IsFinite(c))
      return core::Fail("mesh-color: face ", std::to_string(f), ": vertex not finite");
    const Vec3d n = core::Cross(b - a, c - a);
    if (!(core::Norm(n) > 1e-14 * core::Norm(b - a) * core::Norm(c - a))) {
      ++rep.degenerate_faces;
      continue;
    }
    faces.push_back(t);
  }
  rep.faces = faces.size();
  if (faces.empty()) return core::Fail("mesh-color: the mesh has no face with a positive area");

  // 1. Depth images; the largest analytic projected area of each face over the views seeing it.
  raster::Options ro;
  ro.skip_border = o.skip_border;
  std::vector<raster::DepthBuffer> depth(views.size());
  std::vector<double> alpha(faces.size(), 0);
  rep.views.resize(views.size());
  std::vector<uint32_t> stamp(faces.size(), UINT32_MAX);
  for (size_t k = 0; k < views.size(); ++k) {
    ViewReport& vr = rep.views[k];
    vr.name = views[k].name;
    const auto tv = std::chrono::steady_clock::now();
    vr.raster = raster::RenderDepth(cams[k], mesh.vertices, faces, ro, depth[k]);
    vr.depth_seconds = Seconds(tv);
    for (int32_t id : depth[k].id)
      if (id >= 0) stamp[size_t(id)] = uint32_t(k);
    for (size_t f = 0; f < faces.size(); ++f) {
      const Vec3d &a = mesh.vertices[faces[f][0]], &b = mesh.vertices[faces[f][1]],
                  &c = mesh.vertices[faces[f][2]];
      bool seen = stamp[f] == uint32_t(k);
      if (!seen) {
        double u, v, z;
        size_t px;
        seen = Visible(cams[k], depth[k], (a + b + c) / 3.0, o.depth_tolerance, u, v, z, px);
      }
      if (!seen) continue;
      ++vr.visible_faces;
      alpha[f] = std::max(alpha[f], raster::ProjectedArea(cams[k], a, b, c));
    }
    depth[k].id.clear();
    depth[k].id.shrink_to_fit();
    if (progress) progress({"depth images", k + 1, views.size(), "views"});
  }

  // 2. Mesh-colours resolution per face, then the samples.
  std::vector<int> res(faces.size(), 1);
  for (size_t f = 0; f < faces.size(); ++f) {
    if (!o.upsample) continue;
    if (o.uniform_resolution > 0) {
      res[f] = o.uniform_resolution;
    } else {
      res[f] = Resolution(alpha[f], o.density, o.max_resolution);
      if (res[f] == o.max_resolution && o.max_resolution > 1 &&
          std::ceil(std::sqrt(o.density * alpha[f])) > o.max_resolution)
        ++rep.capped_faces;
    }
    rep.max_r = std::max(rep.max_r, res[f]);
  }
  if (rep.max_r == 0) rep.max_r = 1;
  Samples s = Upsample(mesh.vertices, faces, res);
  rep.vertices = s.vertices;
  rep.edge_samples = s.edge_samples;
  rep.face_samples = s.face_samples;

  // 3. Colour every sample from every view that sees it.
  const size_t n = s.position.size();
  io::PointChunk& pc = out.points;
  pc.attributes = io::kColor | io::kNormal;
  pc.position = std::move(s.position);
  pc.color.assign(n, io::Rgb16{});
  pc.normal.resize(n);
  out.colored.assign(n, 0);
  std::vector<std::vector<uint32_t>> counts(views.size());
  for (size_t k = 0; k < views.size(); ++k) counts[k].assign(depth[k].z.size(), 0);
  std::vector<Vec3d> centres;
  for (const auto& c : cams) centres.push_back(raster::Centre(c));
  std::vector<reg::ColorSample> cs;
  for (size_t i = 0; i < n; ++i) {
    const Vec3d& p = pc.position[i];
    const Vec3d& nrm = s.normal[i];
    pc.normal[i] = {float(nrm.x), float(nrm.y), float(nrm.z)};
    cs.clear();
    for (size_t k = 0; k < views.size(); ++k) {
      double u, v, z;
      size_t px;
      if (!Visible(cams[k], depth[k], p, o.depth_tolerance, u, v, z, px)) continue;
      reg::ColorSample c;
      if (o.depth_aware_sampling) {
        SampleDepthAware(images[k], depth[k], u, v, z, o.depth_tolerance, c.rgb);
      } else if (!reg::SampleBilinear(images[k], u, v, c.rgb)) {
        continue;
      }
      const Vec3d to_cam = centres[k] - p;
      c.distance = core::Norm(to_cam);
      c.cos_theta = core::Norm(nrm) > 0 && c.distance > 0 ? core::Dot(nrm, to_cam) / c.distance : 1;
      cs.push_back(c);
      ++counts[k][px];
      ++rep.views[k].visible_samples;
    }
    const reg::BlendResult b = reg::BlendColors(cs, o.blend);
    if (b.valid) {
      uint16_t* d[3] = {&pc.color[i].r, &pc.color[i].g, &pc.color[i].b};
      for (int c = 0; c < 3; ++c)
        *d[c] = uint16_t(std::lround(std::clamp(b.rgb[c], 0.0, 255.0)) * 257);
      out.colored[i] = 1;
      ++rep.colored;
      rep.fallback += b.fallback;
    } else {
      ++rep.uncolored;
    }
    if (progress && (i % 65536 == 0 || i + 1 == n)) progress({"colouring", i + 1, n, "points"});
  }

  // 4. PUR and PRR per view and overall.
  for (size_t k = 0; k < views.size(); ++k) {
    std::vector<uint8_t> finite(depth[k].z.size());
    for (size_t p = 0; p < finite.size(); ++p) finite[p] = std::isfinite(depth[k].z[p]);
    rep.views[k].metrics = CountPixels(finite, counts[k]);
    rep.overall.Add(rep.views[k].metrics);
  }
  rep.seconds = Seconds(t0);
  return out;
}

}  // namespace pw::mesh_color
