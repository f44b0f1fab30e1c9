// End to end: a wall and an occluding panel with known colour at every surface point, photographed
// by the simulator's ray caster (preprocess/acquisition/geometry.h) from four views; mesh-color
// must give every sample its true colour (small error), and leave samples no view sees uncoloured.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <vector>

#include "acquisition/geometry.h"
#include "io/mesh.h"
#include "mesh_color/mesh_color.h"
#include "mesh_color/textures.h"
#include "mesh_color_test_util.h"

namespace pw::mesh_color {
namespace {

using core::Vec3d;

constexpr double kPanelZ = 0.6;

// The true colour of the surface at p (the panel is the plane z = kPanelZ).
std::array<double, 3> TrueColor(const Vec3d& p) {
  if (std::abs(p.z - kPanelZ) < 1e-6) return {230, 40 + 120 * (p.x + 0.25), 50};
  return {128 + 90 * std::sin(2.5 * p.x + 0.3), 128 + 90 * std::cos(2 * p.y),
          128 + 60 * std::sin(1.7 * (p.x + p.y))};
}

struct Scene {
  io::Mesh mesh;
  std::vector<prep::sim::Object> objects;
};

Scene MakeScene() {
  Scene s;
  auto add_grid = [&](Vec3d o, Vec3d u, Vec3d v, int n) {
    const uint32_t base = uint32_t(s.mesh.vertices.size());
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i)
        s.mesh.vertices.push_back(o + u * (double(i) / n) + v * (double(j) / n));
    std::vector<prep::sim::Triangle> tris;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const uint32_t a = base + uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n + 1) + 1,
                       d = a + uint32_t(n + 1);
        for (const auto& f : {std::array<uint32_t, 3>{a, b, c}, std::array<uint32_t, 3>{a, c, d}}) {
          s.mesh.faces.push_back(f);
          tris.push_back({s.mesh.vertices[f[0]], s.mesh.vertices[f[1]], s.mesh.vertices[f[2]]});
        }
      }
    prep::sim::Object obj;
    obj.type = "mesh";
    obj.shape = prep::sim::MakeMesh(tris, {});
    obj.bounds = obj.shape->Bounds();
    s.objects.push_back(std::move(obj));
  };
  add_grid({-1, -1, 0}, {2, 0, 0}, {0, 2, 0}, 6);                  // the wall
  add_grid({-0.25, -0.25, kPanelZ}, {0.5, 0, 0}, {0, 0.5, 0}, 1);  // the panel in front
  return s;
}

image::Image Photograph(const Scene& s, const View& v) {
  const raster::Camera cam = ToRasterCamera(v);
  const Vec3d eye = raster::Centre(cam);
  image::Image img(cam.width, cam.height);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const Vec3d dir = core::Normalized(raster::BackProject(cam, x, y, 1) - eye);
      prep::sim::Hit h;
      uint8_t* p = img.at(x, y);
      p[3] = 255;
      if (!prep::sim::CastRay(s.objects, {eye, dir}, 1e-9, 1e9, h)) continue;
      const auto c = TrueColor(eye + dir * h.t);
      for (int k = 0; k < 3; ++k) p[k] = uint8_t(std::lround(std::clamp(c[k], 0.0, 255.0)));
    }
  return img;
}

struct Errors {
  double mean = 0, p95 = 0;
  size_t n = 0;
};

Errors ColorErrors(const Output& out) {
  std::vector<double> e;
  for (size_t i = 0; i < out.points.size(); ++i) {
    if (!out.colored[i]) continue;
    const auto t = TrueColor(out.points.position[i]);
    const auto& c = out.points.color[i];
    const double got[3] = {c.r / 257.0, c.g / 257.0, c.b / 257.0};
    double d = 0;
    for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(got[k] - t[k]));
    e.push_back(d);
  }
  Errors r;
  r.n = e.size();
  if (e.empty()) return r;
  for (double x : e) r.mean += x;
  r.mean /= double(e.size());
  std::sort(e.begin(), e.end());
  r.p95 = e[size_t(0.95 * double(e.size() - 1))];
  return r;
}

TEST(MeshColorE2E, FourViewsGiveTrueColours) {
  const Scene s = MakeScene();
  const std::vector<View> views = {
      test::LookAt("front", {0, 0, 3}, {0, 0, 0}, 160, 120, 150),
      test::LookAt("right", {1.2, 0.3, 2.8}, {0, 0, 0}, 160, 120, 150),
      test::LookAt("left", {-1.1, -0.2, 2.9}, {0, 0, 0}, 160, 120, 150),
      test::LookAt("top", {0.2, 1.1, 2.7}, {0, 0, 0}, 160, 120, 150)};
  std::vector<image::Image> imgs;
  for (const auto& v : views) imgs.push_back(Photograph(s, v));
  auto r = ColorMesh(s.mesh, views, imgs, {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  const Report& rep = r->report;
  EXPECT_GT(rep.max_r, 3);  // upsampled
  EXPECT_GT(rep.face_samples, rep.vertices);
  const Errors e = ColorErrors(*r);
  std::printf("adaptive K=1: %zu points, mean error %.3f, p95 %.3f, PUR %.4f PRR %.4f\n",
              r->points.size(), e.mean, e.p95, rep.overall.pur(), rep.overall.prr());
  EXPECT_GT(e.n, 0.97 * double(r->points.size()));  // nearly everything is seen by some view
  EXPECT_LT(e.mean, 1.5) << "p95 " << e.p95;
  EXPECT_LT(e.p95, 4.0) << "mean " << e.mean;
  // Upsampling keeps the photos' detail: most depth pixels receive a sample (paper 003's PUR).
  EXPECT_GT(rep.overall.pur(), 0.3);
  EXPECT_LT(rep.overall.prr(), 3);

  // Without upsampling far fewer pixels are used.
  Options vo;
  vo.upsample = false;
  auto vr = ColorMesh(s.mesh, views, imgs, vo);
  ASSERT_TRUE(vr.ok());
  EXPECT_LT(vr->report.overall.pur(), 0.2 * rep.overall.pur());

  // The paper's plain bilinear samples let the background and the panel bleed into the samples
  // at silhouettes: the depth-aware samples must do better.
  Options po;
  po.depth_aware_sampling = false;
  auto pr = ColorMesh(s.mesh, views, imgs, po);
  ASSERT_TRUE(pr.ok());
  const Errors pe = ColorErrors(*pr);
  std::printf("plain bilinear: mean error %.3f, p95 %.3f\n", pe.mean, pe.p95);
  EXPECT_LT(e.mean, pe.mean);
}

// One view: the wall behind the panel is hidden (uncoloured), never given the panel's colour;
// with visibility switched off (an enormous tolerance) the same samples take the panel's red.
TEST(MeshColorE2E, OccludedSamplesStayUncoloured) {
  const Scene s = MakeScene();
  const std::vector<View> views = {test::LookAt("front", {0, 0, 3}, {0, 0, 0}, 160, 120, 150)};
  const std::vector<image::Image> imgs = {Photograph(s, views[0])};
  for (double tol : {0.01, 1e9}) {
    Options o;
    o.depth_tolerance = tol;
    auto r = ColorMesh(s.mesh, views, imgs, o);
    ASSERT_TRUE(r.ok());
    size_t hidden = 0, hidden_colored = 0, open = 0, open_ok = 0;
    for (size_t i = 0; i < r->points.size(); ++i) {
      const Vec3d& p = r->points.position[i];
      if (p.z != 0) continue;  // wall only
      // The panel (half-size 0.25 at distance 2.4) shades |x|, |y| < 0.3125 of the wall.
      const double m = std::max(std::abs(p.x), std::abs(p.y));
      if (m < 0.29) {
        ++hidden;
        hidden_colored += r->colored[i];
      } else if (m > 0.34 && std::abs(p.x) < 0.95 && std::abs(p.y) < 0.75) {
        ++open;
        const auto t = TrueColor(p);
        const auto& c = r->points.color[i];
        open_ok += r->colored[i] && std::abs(c.r / 257.0 - t[0]) < 6 &&
                   std::abs(c.g / 257.0 - t[1]) < 6 && std::abs(c.b / 257.0 - t[2]) < 6;
      }
    }
    ASSERT_GT(hidden, 20u);
    ASSERT_GT(open, 100u);
    if (tol < 1) {
      EXPECT_EQ(hidden_colored, 0u);
      EXPECT_GE(double(open_ok), 0.99 * double(open));
    } else {
      EXPECT_EQ(hidden_colored, hidden);  // the test would see a visibility failure
    }
  }
}

std::vector<View> FourViews() {
  return {test::LookAt("front", {0, 0, 3}, {0, 0, 0}, 160, 120, 150),
          test::LookAt("right", {1.2, 0.3, 2.8}, {0, 0, 0}, 160, 120, 150),
          test::LookAt("left", {-1.1, -0.2, 2.9}, {0, 0, 0}, 160, 120, 150),
          test::LookAt("top", {0.2, 1.1, 2.7}, {0, 0, 0}, 160, 120, 150)};
}

// PSNR of a textured render of the mesh against a photo, over the pixels both show surface.
double TexturedPsnr(const io::Mesh& mesh, const TextureSet& set, const View& view,
                    const image::Image& photo, double* coverage) {
  std::vector<raster::Texture> tex;
  for (const TexturePatch& p : set.patches)
    tex.push_back({p.image.width, p.image.height, p.image.rgba.data()});
  std::vector<raster::TexturedTriangle> tris;
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    if (set.face_patch[f] < 0) continue;
    raster::TexturedTriangle t;
    for (int j = 0; j < 3; ++j) {
      t.p[j] = mesh.vertices[mesh.faces[f][size_t(j)]];
      t.uv[j][0] = set.face_uv[f][size_t(2 * j)];
      t.uv[j][1] = set.face_uv[f][size_t(2 * j + 1)];
    }
    t.texture = set.face_patch[f];
    tris.push_back(t);
  }
  raster::DepthBuffer buf;
  (void)raster::RenderTextured(ToRasterCamera(view), tris, tex, {}, buf);
  double se = 0;
  size_t n = 0, surface = 0;
  for (int y = 0; y < buf.height; ++y)
    for (int x = 0; x < buf.width; ++x) {
      const uint8_t* ph = photo.at(x, y);
      if (ph[0] == 0 && ph[1] == 0 && ph[2] == 0) continue;  // background in the photo
      ++surface;
      if (buf.id[buf.index(x, y)] < 0) continue;
      const uint8_t* c = &buf.rgba[buf.index(x, y) * 4];
      for (int k = 0; k < 3; ++k) se += double(c[k] - ph[k]) * double(c[k] - ph[k]);
      ++n;
    }
  if (coverage) *coverage = surface ? double(n) / double(surface) : 0;
  const double mse = n ? se / (3.0 * double(n)) : 1e9;
  return 10 * std::log10(255.0 * 255.0 / std::max(mse, 1e-12));
}

// Leave one out: textures generated from four photos, rendered from a fifth viewpoint, against
// the fifth photo. Upsampled colours must give textures at least 2 dB better than vertex colours.
TEST(MeshColorTextures, HeldOutPhotoIsReproduced) {
  const Scene s = MakeScene();
  const std::vector<View> views = FourViews();
  std::vector<image::Image> imgs;
  for (const auto& v : views) imgs.push_back(Photograph(s, v));
  const View held = test::LookAt("held", {0.6, -0.7, 2.6}, {0.05, 0.05, 0}, 160, 120, 150);
  const image::Image held_photo = Photograph(s, held);
  double psnr[2] = {0, 0};
  for (int up = 0; up < 2; ++up) {
    Options o;
    o.upsample = up == 1;
    auto r = ColorMesh(s.mesh, views, imgs, o);
    ASSERT_TRUE(r.ok()) << r.error().message;
    auto t = GenerateTextures(s.mesh, views, r->points, r->colored, {});
    ASSERT_TRUE(t.ok()) << t.error().message;
    EXPECT_EQ(t->untextured_faces, 0u);  // the front view sees the whole wall
    EXPECT_EQ(t->textured_faces, s.mesh.faces.size());
    double coverage = 0;
    psnr[up] = TexturedPsnr(s.mesh, *t, held, held_photo, &coverage);
    EXPECT_GT(coverage, 0.99);
    std::printf("%s: %zu textures, held-out PSNR %.2f dB, coverage %.4f\n",
                up ? "upsampled" : "vertices only", t->patches.size(), psnr[up], coverage);
  }
  EXPECT_GE(psnr[1], psnr[0] + 2.0);
  EXPECT_GT(psnr[1], 28.0);
}

// The face goes to the view with the largest projected area times cos(theta): of two views at
// the same distance the frontal one; a view that cuts the face at its border never gets it.
TEST(MeshColorTextures, AssignmentPrefersTheFrontalWholeView) {
  io::Mesh m;
  m.vertices = {{-0.2, -0.2, 0}, {0.2, -0.2, 0}, {0.2, 0.2, 0}, {-0.2, 0.2, 0}};
  m.faces = {{0, 1, 2}, {0, 2, 3}};
  const double d = 2;
  std::vector<View> views = {
      test::LookAt("oblique", {d * std::sin(0.8), 0, d * std::cos(0.8)}, {0, 0, 0}, 64, 64, 100),
      test::LookAt("frontal", {0, 0, d}, {0, 0, 0}, 64, 64, 100),
      test::LookAt("near", {0, 0, 0.5}, {0, 0, 0}, 64, 64, 100)};  // the quad overflows it
  io::PointChunk pts;
  pts.attributes = io::kColor;
  for (const auto& v : m.vertices) {
    pts.position.push_back(v);
    pts.color.push_back({51400, 25700, 12850});
  }
  const std::vector<uint8_t> colored(pts.size(), 1);
  auto t = GenerateTextures(m, views, pts, colored, {});
  ASSERT_TRUE(t.ok()) << t.error().message;
  ASSERT_EQ(t->patches.size(), 1u);
  EXPECT_EQ(t->patches[0].view, 1);
  EXPECT_EQ(t->face_patch[0], 0);
  EXPECT_EQ(t->face_patch[1], 0);
  // Every texel of the patch carries the samples' colour (200, 100, 50).
  const TexturePatch& p = t->patches[0];
  EXPECT_GT(p.texels, 100u);
  for (int y = 0; y < p.image.height; ++y)
    for (int x = 0; x < p.image.width; ++x) {
      const uint8_t* c = p.image.at(x, y);
      if (!c[3]) continue;
      ASSERT_EQ(c[0], 200);
      ASSERT_EQ(c[1], 100);
      ASSERT_EQ(c[2], 50);
    }
  // Corner texture coordinates lie inside the patch.
  for (const auto& uv : t->face_uv)
    for (double c : uv) {
      EXPECT_GT(c, 0.0);
      EXPECT_LT(c, 1.0);
    }
  // Only the near view: no view sees the quad whole, both faces stay untextured.
  auto n = GenerateTextures(m, {views[2]}, pts, colored, {});
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(n->untextured_faces, 2u);
  EXPECT_TRUE(n->patches.empty());
}

// Two faces of one view that overlap in its image (a quad in front of another) go into two
// textures (layers) of that view, each texel with its own face's colour.
TEST(MeshColorTextures, OverlappingFacesGetTheirOwnLayer) {
  io::Mesh m;
  m.vertices = {{-0.3, -0.3, 0},   {0.3, -0.3, 0},   {0.3, 0.3, 0},   {-0.3, 0.3, 0},
                {-0.1, -0.1, 0.5}, {0.1, -0.1, 0.5}, {0.1, 0.1, 0.5}, {-0.1, 0.1, 0.5}};
  m.faces = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}};
  io::PointChunk pts;
  pts.attributes = io::kColor;
  for (size_t i = 0; i < m.vertices.size(); ++i) {
    pts.position.push_back(m.vertices[i]);
    pts.color.push_back(i < 4 ? io::Rgb16{65535, 0, 0} : io::Rgb16{0, 0, 65535});
  }
  const std::vector<View> views = {test::LookAt("v", {0, 0, 2}, {0, 0, 0}, 64, 64, 80)};
  auto t = GenerateTextures(m, views, pts, std::vector<uint8_t>(pts.size(), 1), {});
  ASSERT_TRUE(t.ok()) << t.error().message;
  ASSERT_EQ(t->patches.size(), 2u);
  EXPECT_EQ(t->patches[0].view, 0);
  EXPECT_EQ(t->patches[1].view, 0);
  EXPECT_EQ(t->untextured_faces, 0u);
  EXPECT_NE(t->face_patch[0], t->face_patch[2]);  // the back quad is not in the front's layer
  EXPECT_EQ(t->face_patch[0], t->face_patch[1]);
  for (size_t f = 0; f < 4; ++f) {
    const TexturePatch& p = t->patches[size_t(t->face_patch[f])];
    // The texel under the face's centroid has the face's colour.
    double s = 0, tt = 0;
    for (int j = 0; j < 3; ++j) {
      s += t->face_uv[f][size_t(2 * j)] / 3;
      tt += t->face_uv[f][size_t(2 * j + 1)] / 3;
    }
    const uint8_t* c = p.image.at(int(s * p.image.width), int(tt * p.image.height));
    EXPECT_EQ(c[0], f < 2 ? 255 : 0) << f;
    EXPECT_EQ(c[2], f < 2 ? 0 : 255) << f;
  }
}

TEST(MeshColorTextures, ObjMtlPngRoundTrip) {
  const Scene s = MakeScene();
  const std::vector<View> views = FourViews();
  std::vector<image::Image> imgs;
  for (const auto& v : views) imgs.push_back(Photograph(s, v));
  auto r = ColorMesh(s.mesh, views, imgs, {});
  ASSERT_TRUE(r.ok());
  auto t = GenerateTextures(s.mesh, views, r->points, r->colored, {});
  ASSERT_TRUE(t.ok());
  test::TempDir dir;
  const std::string obj = dir.File("out/mesh.obj");
  std::filesystem::create_directories(dir.File("out"));
  ASSERT_TRUE(WriteTexturedObj(obj, dir.File("out/tex"), s.mesh, *t));
  auto back = io::ReadMesh(obj);
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_EQ(back->vertices, s.mesh.vertices);  // shortest round-trip text: exact
  ASSERT_EQ(back->faces.size(), s.mesh.faces.size());
  ASSERT_EQ(back->corner_uv.size(), s.mesh.faces.size());
  std::map<std::array<uint32_t, 3>, size_t> index;
  for (size_t f = 0; f < s.mesh.faces.size(); ++f) index[s.mesh.faces[f]] = f;
  for (size_t i = 0; i < back->faces.size(); ++i) {
    auto it = index.find(back->faces[i]);
    ASSERT_NE(it, index.end());
    const auto& want = t->face_uv[it->second];
    for (int j = 0; j < 3; ++j) {
      EXPECT_DOUBLE_EQ(back->corner_uv[i][size_t(2 * j)], want[size_t(2 * j)]);
      EXPECT_DOUBLE_EQ(back->corner_uv[i][size_t(2 * j + 1)], 1.0 - want[size_t(2 * j + 1)]);
    }
  }
  // The MTL names each texture; each PNG reads back with its patch's size and pixels.
  for (size_t i = 0; i < t->patches.size(); ++i) {
    const TexturePatch& p = t->patches[i];
    const std::string png =
        dir.File("out/tex/mesh_" + std::to_string(i) + "_view" + std::to_string(p.view) + ".png");
    auto img = image::ReadImage(png);
    ASSERT_TRUE(img.ok()) << img.error().message;
    EXPECT_EQ(img->width, p.image.width);
    EXPECT_EQ(img->rgba, p.image.rgba);
  }
  EXPECT_FALSE(std::filesystem::exists(obj + ".tmp"));
}

TEST(MeshColorTextures, BadInput) {
  io::Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.faces = {{0, 1, 2}};
  io::PointChunk pts;
  pts.attributes = io::kColor;
  pts.position = m.vertices;
  pts.color.assign(3, {0, 0, 0});
  const std::vector<View> views = {test::LookAt("v", {0.3, 0.3, 2}, {0.3, 0.3, 0}, 32, 32, 40)};
  auto none = GenerateTextures(m, views, pts, std::vector<uint8_t>(3, 0), {});
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().message.find("no sample was coloured"), std::string::npos);
  io::Mesh bad = m;
  bad.faces = {{0, 1, 7}};
  auto oob = GenerateTextures(bad, views, pts, std::vector<uint8_t>(3, 1), {});
  ASSERT_FALSE(oob.ok());
  EXPECT_NE(oob.error().message.find("out of range"), std::string::npos);
  io::PointChunk plain = pts;
  plain.color.clear();
  EXPECT_FALSE(GenerateTextures(m, views, plain, std::vector<uint8_t>(3, 1), {}).ok());
}

}  // namespace
}  // namespace pw::mesh_color
