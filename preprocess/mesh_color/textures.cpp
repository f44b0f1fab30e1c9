#include "mesh_color/textures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>

#include "core/file.h"
#include "core/format.h"
#include "raster/raster.h"
#include "registration/kdtree.h"

namespace pw::mesh_color {
namespace {

namespace fs = std::filesystem;

// Layers of one view's texture before the remaining faces share the last one.
constexpr int kMaxLayers = 16;

bool InsideImage(const raster::Camera& cam, const core::Vec3d& p, double& u, double& v) {
  double z = 0;
  if (!raster::Project(cam, p, u, v, z)) return false;
  return u >= -0.5 && u < cam.width - 0.5 && v >= -0.5 && v < cam.height - 0.5;
}

// Whether the face's centroid passes the depth test of `buf` (for faces too small to own a
// pixel of the depth image).
bool CentroidVisible(const raster::Camera& cam, const raster::DepthBuffer& buf,
                     const core::Vec3d& centroid, double tolerance) {
  double u = 0, v = 0, z = 0;
  if (!raster::Project(cam, centroid, u, v, z)) return false;
  const int x = int(std::floor(u + 0.5)), y = int(std::floor(v + 0.5));
  if (x < 0 || y < 0 || x >= buf.width || y >= buf.height) return false;
  const double d = buf.depth(x, y);
  return !std::isfinite(d) || z <= d + tolerance * z;
}

uint8_t To8(uint16_t c) { return uint8_t((uint32_t(c) + 128) / 257); }

// Grows the coloured region by one texel per pass: an empty texel next to coloured ones (4-way)
// takes their mean, so bilinear lookups at patch borders do not blend in empty texels.
void Dilate(image::Image& img, int passes) {
  for (int pass = 0; pass < passes; ++pass) {
    image::Image next = img;
    for (int y = 0; y < img.height; ++y) {
      for (int x = 0; x < img.width; ++x) {
        if (img.at(x, y)[3]) continue;
        int sum[3] = {0, 0, 0}, n = 0;
        const int nb[4][2] = {{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}};
        for (const auto& q : nb) {
          if (q[0] < 0 || q[1] < 0 || q[0] >= img.width || q[1] >= img.height) continue;
          const uint8_t* c = img.at(q[0], q[1]);
          if (!c[3]) continue;
          for (int i = 0; i < 3; ++i) sum[i] += c[i];
          ++n;
        }
        if (!n) continue;
        uint8_t* o = next.at(x, y);
        for (int i = 0; i < 3; ++i) o[i] = uint8_t((sum[i] + n / 2) / n);
        o[3] = 255;
      }
    }
    img = std::move(next);
  }
}

}  // namespace

core::Result<TextureSet> GenerateTextures(const io::Mesh& mesh, const std::vector<View>& views,
                                          const io::PointChunk& samples,
                                          const std::vector<uint8_t>& colored,
                                          const TextureOptions& o) {
  const size_t nf = mesh.faces.size();
  for (size_t f = 0; f < nf; ++f)
    for (uint32_t i : mesh.faces[f])
      if (i >= mesh.vertices.size())
        return core::Fail("face ", std::to_string(f), ": vertex index ", std::to_string(i),
                          " out of range");
  if (samples.color.size() != samples.size() || colored.size() != samples.size())
    return core::Fail("textures: the samples carry no colours");
  if (o.gutter < 0 || o.gutter > 64) return core::Fail("textures: gutter must be in 0..64");
  std::vector<core::Vec3d> pts;
  std::vector<uint32_t> sample_of;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!colored[i]) continue;
    pts.push_back(samples.position[i]);
    sample_of.push_back(uint32_t(i));
  }
  if (pts.empty()) return core::Fail("textures: no sample was coloured, nothing to texture from");
  const reg::KdTree tree(std::move(pts));

  // Assignment: the view that sees the face whole (every corner inside the image) with the
  // largest projected area times |cos| of the angle between the face normal and the direction
  // to the camera (the paper's alpha cos(theta)).
  std::vector<double> best(nf, 0.0);
  std::vector<int> best_view(nf, -1);
  std::vector<raster::Camera> cams;
  for (size_t k = 0; k < views.size(); ++k) {
    raster::Camera cam = ToRasterCamera(views[k]);
    cam.near_plane = o.near_plane;
    cams.push_back(cam);
    raster::DepthBuffer buf;
    (void)raster::RenderDepth(cam, mesh.vertices, mesh.faces, {}, buf);
    std::vector<uint8_t> owns(nf, 0);
    for (int32_t id : buf.id)
      if (id >= 0) owns[size_t(id)] = 1;
    const core::Vec3d centre = raster::Centre(cam);
    for (size_t f = 0; f < nf; ++f) {
      const core::Vec3d& a = mesh.vertices[mesh.faces[f][0]];
      const core::Vec3d& b = mesh.vertices[mesh.faces[f][1]];
      const core::Vec3d& c = mesh.vertices[mesh.faces[f][2]];
      double u = 0, v = 0;
      if (!InsideImage(cam, a, u, v) || !InsideImage(cam, b, u, v) || !InsideImage(cam, c, u, v))
        continue;
      const core::Vec3d centroid = (a + b + c) / 3.0;
      if (!owns[f] && !CentroidVisible(cam, buf, centroid, o.depth_tolerance)) continue;
      const core::Vec3d n = core::Cross(b - a, c - a);
      const core::Vec3d d = centre - centroid;
      const double nn = core::Norm(n), dn = core::Norm(d);
      if (!(nn > 0) || !(dn > 0)) continue;
      const double score =
          raster::ProjectedArea(cam, a, b, c) * std::abs(core::Dot(n, d)) / (nn * dn);
      if (score > best[f]) {
        best[f] = score;
        best_view[f] = int(k);
      }
    }
  }

  TextureSet set;
  set.face_patch.assign(nf, -1);
  set.face_uv.assign(nf, {0, 0, 0, 0, 0, 0});
  std::map<int, std::vector<uint32_t>> faces_of_view;
  for (size_t f = 0; f < nf; ++f) {
    if (best_view[f] < 0) {
      ++set.untextured_faces;
      continue;
    }
    faces_of_view[best_view[f]].push_back(uint32_t(f));
    ++set.textured_faces;
  }

  // Faces of one view that overlap in its image (one behind another) cannot share a texture:
  // each view's faces are split into layers in which every face owns all the pixels it covers.
  std::vector<std::pair<int, std::vector<uint32_t>>> layers;
  for (const auto& [k, faces] : faces_of_view) {
    const raster::Camera& cam = cams[size_t(k)];
    std::vector<uint32_t> rest = faces;
    for (int layer = 0; !rest.empty(); ++layer) {
      if (layer == kMaxLayers - 1) {
        layers.push_back({k, rest});
        break;
      }
      std::vector<std::array<uint32_t, 3>> tri;
      for (uint32_t f : rest) tri.push_back(mesh.faces[f]);
      raster::DepthBuffer buf;
      (void)raster::RenderDepth(cam, mesh.vertices, tri, {}, buf);
      std::vector<uint64_t> owned(rest.size(), 0);
      for (int32_t id : buf.id)
        if (id >= 0) ++owned[size_t(id)];
      std::vector<uint32_t> here, later;
      for (size_t i = 0; i < rest.size(); ++i) {
        uint64_t covered = 0;
        const auto& f = mesh.faces[rest[i]];
        (void)raster::RasterizeTriangle(cam, mesh.vertices[f[0]], mesh.vertices[f[1]],
                                        mesh.vertices[f[2]], {},
                                        [&](const raster::Fragment&) { ++covered; });
        (owned[i] == covered ? here : later).push_back(rest[i]);
      }
      // Faces that overlap in a cycle all lose a pixel: keep the first so every layer progresses.
      if (here.empty()) {
        here.push_back(later.front());
        later.erase(later.begin());
      }
      layers.push_back({k, std::move(here)});
      rest = std::move(later);
    }
  }

  for (const auto& [k, faces] : layers) {
    const raster::Camera& cam = cams[size_t(k)];
    double umin = 1e300, vmin = 1e300, umax = -1e300, vmax = -1e300;
    std::vector<std::array<uint32_t, 3>> tri;
    tri.reserve(faces.size());
    for (uint32_t f : faces) {
      tri.push_back(mesh.faces[f]);
      for (uint32_t i : mesh.faces[f]) {
        double u = 0, v = 0, z = 0;
        (void)raster::Project(cam, mesh.vertices[i], u, v, z);
        umin = std::min(umin, u), umax = std::max(umax, u);
        vmin = std::min(vmin, v), vmax = std::max(vmax, v);
      }
    }
    TexturePatch p;
    p.view = k;
    p.faces = faces.size();
    const int g = o.gutter + 1;
    p.x0 = std::max(0, int(std::floor(umin)) - g);
    p.y0 = std::max(0, int(std::floor(vmin)) - g);
    const int x1 = std::min(cam.width - 1, int(std::ceil(umax)) + g);
    const int y1 = std::min(cam.height - 1, int(std::ceil(vmax)) + g);
    p.image = image::Image(x1 - p.x0 + 1, y1 - p.y0 + 1);
    // Only the layer's own faces: a face partly hidden in this view still gets every texel.
    raster::DepthBuffer buf;
    (void)raster::RenderDepth(cam, mesh.vertices, tri, {}, buf);
    reg::Neighbor nb;
    for (int y = p.y0; y <= y1; ++y) {
      for (int x = p.x0; x <= x1; ++x) {
        const double z = buf.depth(x, y);
        if (!std::isfinite(z)) continue;
        const core::Vec3d world = raster::BackProject(cam, x, y, z);
        if (!tree.Nearest(world, std::numeric_limits<double>::infinity(), nb)) continue;
        const io::Rgb16& c = samples.color[sample_of[nb.index]];
        uint8_t* t = p.image.at(x - p.x0, y - p.y0);
        t[0] = To8(c.r), t[1] = To8(c.g), t[2] = To8(c.b), t[3] = 255;
        ++p.texels;
      }
    }
    Dilate(p.image, o.gutter);
    const int patch = int(set.patches.size());
    for (uint32_t f : faces) {
      set.face_patch[f] = patch;
      for (int j = 0; j < 3; ++j) {
        double u = 0, v = 0, z = 0;
        (void)raster::Project(cam, mesh.vertices[mesh.faces[f][size_t(j)]], u, v, z);
        set.face_uv[f][size_t(2 * j)] = (u - p.x0 + 0.5) / p.image.width;
        set.face_uv[f][size_t(2 * j + 1)] = (v - p.y0 + 0.5) / p.image.height;
      }
    }
    set.patches.push_back(std::move(p));
  }
  return set;
}

core::Status WriteTexturedObj(const std::string& obj_path, const std::string& texture_dir,
                              const io::Mesh& mesh, const TextureSet& set) {
  if (set.face_patch.size() != mesh.faces.size() || set.face_uv.size() != mesh.faces.size())
    return core::Fail(obj_path, ": the textures do not belong to this mesh");
  const fs::path obj(obj_path);
  const fs::path obj_dir = obj.has_parent_path() ? obj.parent_path() : fs::path(".");
  std::error_code ec;
  for (const fs::path& d : {obj_dir, fs::path(texture_dir)}) {
    fs::create_directories(d, ec);
    if (ec) return core::Fail(d.string(), ": cannot create (", ec.message(), ")");
  }
  const std::string stem = obj.stem().string();
  const fs::path rel_dir = fs::relative(fs::absolute(texture_dir), fs::absolute(obj_dir), ec);
  if (ec) return core::Fail(texture_dir, ": not reachable from ", obj_dir.string());

  std::string mtl = "# pointwall mesh-color textures\n";
  for (size_t i = 0; i < set.patches.size(); ++i) {
    const TexturePatch& p = set.patches[i];
    const std::string name =
        stem + "_" + std::to_string(i) + "_view" + std::to_string(p.view) + ".png";
    const fs::path png = fs::path(texture_dir) / name;
    PW_TRY(image::WritePng(png.string(), p.image));  // crash-safe itself
    mtl += "newmtl patch" + std::to_string(i) + "\nKa 1 1 1\nKd 1 1 1\nd 1\nillum 1\nmap_Kd " +
           (rel_dir / name).generic_string() + "\n";
  }
  if (set.untextured_faces) mtl += "newmtl untextured\nKd 0.5 0.5 0.5\nd 1\nillum 1\n";
  const std::string mtl_name = stem + ".mtl";
  PW_TRY(core::WriteFileAtomic((obj_dir / mtl_name).string(), mtl));

  std::string s = "# pointwall mesh-color textured mesh\nmtllib " + mtl_name + "\n";
  for (const core::Vec3d& v : mesh.vertices) {
    s += "v ";
    core::AppendNumber(s, v.x);
    s += ' ';
    core::AppendNumber(s, v.y);
    s += ' ';
    core::AppendNumber(s, v.z);
    s += '\n';
  }
  // One vt per textured face corner, in face order; faces grouped by patch.
  std::vector<uint64_t> first_vt(mesh.faces.size(), 0);
  uint64_t vt = 0;
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    if (set.face_patch[f] < 0) continue;
    first_vt[f] = vt + 1;
    for (int j = 0; j < 3; ++j) {
      s += "vt ";
      core::AppendNumber(s, set.face_uv[f][size_t(2 * j)]);
      s += ' ';
      core::AppendNumber(s, 1.0 - set.face_uv[f][size_t(2 * j + 1)]);
      s += '\n';
    }
    vt += 3;
  }
  for (int patch = -1; patch < int(set.patches.size()); ++patch) {
    bool header = false;
    for (size_t f = 0; f < mesh.faces.size(); ++f) {
      if (set.face_patch[f] != patch) continue;
      if (!header) {
        s += patch < 0 ? "usemtl untextured\n" : "usemtl patch" + std::to_string(patch) + "\n";
        header = true;
      }
      s += 'f';
      for (int j = 0; j < 3; ++j) {
        s += ' ' + std::to_string(mesh.faces[f][size_t(j)] + 1);
        if (patch >= 0) s += '/' + std::to_string(first_vt[f] + uint64_t(j));
      }
      s += '\n';
    }
  }
  return core::WriteFileAtomic(obj_path, s);
}

}  // namespace pw::mesh_color
