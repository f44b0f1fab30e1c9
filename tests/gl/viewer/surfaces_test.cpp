// Closed surfaces and visible colours through the frame renderer, in every backend: adaptive
// splats (each node's spacing projected per point) close a grid-sampled box room seen from inside
// where the spacing projects to 0.5-8 pixels and a plane seen at grazing angles; --color auto
// (and intensity) stretch format-1 LAS intensities of 8-, 12- and 16-bit ranges to the model's
// own range; a model at UTM offsets renders like at the origin.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "gfx/context.h"
#include "octree/model.h"
#include "render/batch.h"
#include "require.h"
#include "scene.h"
#include "viewer/frame_renderer.h"

namespace pw::viewer {
namespace {

const char* const kBackends[] = {"cpu", "gl-compute", "gl-points"};

class SurfacesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(test::TempDir("surfaces"));
    gfx::ContextOptions o;
    o.backend = "egl";
    auto c = gfx::CreateContext(o);
    if (c.ok())
      context_ = std::move(c).value().release();
    else
      why_ = new std::string(c.error().message);
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
    delete context_;
    delete why_;
    context_ = nullptr;
    why_ = nullptr;
  }
  void SetUp() override {
    if (!context_)
      PW_SKIP_UNLESS_REQUIRED("GL", "no GL context: " << (why_ ? *why_ : std::string("?")));
  }
  static std::unique_ptr<FrameRenderer> Make(const std::string& model, const RenderSettings& s) {
    auto r = CreateFrameRenderer(model, s, s.backend == "cpu" ? nullptr : context_);
    EXPECT_TRUE(r.ok()) << s.backend << ": " << r.error().message;
    return r.ok() ? std::move(r).value() : nullptr;
  }
  static std::string* dir_;
  static std::string* why_;
  static gfx::Context* context_;
};
std::string* SurfacesTest::dir_ = nullptr;
std::string* SurfacesTest::why_ = nullptr;
gfx::Context* SurfacesTest::context_ = nullptr;

RenderSettings Settings(const std::string& backend, int w, int h) {
  RenderSettings s;
  s.backend = backend;
  s.width = w;
  s.height = h;
  s.visibility = "frustum";
  s.complete = true;
  s.cache_bytes = 256ull << 20;
  s.look_ahead_frames = 0;
  return s;
}

core::View Look(core::Vec3d eye, core::Vec3d at, double aspect, double fov = 1.2) {
  core::View v;
  v.position = eye;
  v.orientation = core::LookRotation(at - eye, {0, 0, 1});
  v.fov_y = fov;
  v.aspect = aspect;
  v.near_plane = 0.05;
  v.far_plane = 100;
  return v;
}

// A closed box room [0, 4]^3 whose six walls are sampled on a regular grid of pitch h (as a
// scanner's grid), one colour per wall.
io::PointChunk BoxRoom(double h, core::Vec3d offset = {}) {
  io::PointChunk c;
  c.attributes = io::kColor;
  const int n = int(std::lround(4.0 / h));
  for (int wall = 0; wall < 6; ++wall) {
    const int axis = wall / 2;
    const double fixed = (wall % 2) ? 4.0 : 0.0;
    const io::Rgb16 col{uint16_t(8000 + 9000 * wall), uint16_t(60000 - 9000 * wall), 30000};
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        double p[3];
        p[axis] = fixed;
        p[(axis + 1) % 3] = (i + 0.5) * h;
        p[(axis + 2) % 3] = (j + 0.5) * h;
        c.position.push_back(core::Vec3d{p[0], p[1], p[2]} + offset);
        c.color.push_back(col);
      }
  }
  return c;
}

struct Frame {
  image::Image color, ids;
  image::FloatImage depth;
};

size_t Background(const image::Image& ids) {
  size_t n = 0;
  for (size_t k = 0; k + 4 <= ids.rgba.size(); k += 4)
    n += ids.rgba[k] == 0 && ids.rgba[k + 1] == 0 && ids.rgba[k + 2] == 0 && ids.rgba[k + 3] == 0;
  return n;
}

size_t SamePixels(const image::Image& a, const image::Image& b) {
  if (a.width != b.width || a.height != b.height) return 0;
  size_t same = 0;
  for (size_t k = 0; k + 4 <= a.rgba.size(); k += 4)
    same += !std::memcmp(&a.rgba[k], &b.rgba[k], 4);
  return same;
}

TEST_F(SurfacesTest, ClosedRoomFromInsideHasNoBackgroundPixels) {
  const std::string model = *dir_ + "/room";
  ASSERT_TRUE(test::BuildScene(model, BoxRoom(0.02), 2000).ok());
  auto m = octree::Model::Open(model);
  ASSERT_TRUE(m.ok());
  // The finest spacing: the smallest of the leaves' (every leaf is drawn in a complete frustum
  // frame).
  double leaf_min = 1e30, leaf_max = 0;
  for (const auto& n : m->nodes())
    if (n.is_leaf() && n.point_count > 0) {
      leaf_min = std::min(leaf_min, n.spacing);
      leaf_max = std::max(leaf_max, n.spacing);
    }
  struct Case {
    core::Vec3d eye, at;
    int w, h;
  };
  const Case cases[] = {
      {{0.4, 0.5, 0.6}, {4, 4, 3}, 160, 120},        // across the diagonal: far corner 6 m away
      {{2, 2, 2}, {3.5, 2.8, 2.9}, 160, 120},        // the centre, looking up into a corner
      {{3.6, 0.5, 3.5}, {0.3, 3.0, 0.2}, 320, 240},  // a corner near the ceiling, looking down
      {{1.0, 3.4, 1.5}, {1.8, 3.9, 1.4}, 320, 240},  // close to a wall at a slant
      {{0.3, 0.3, 0.3}, {4, 4, 4}, 80, 60},          // the far corner from the opposite one
  };
  double p_lo = 1e30, p_hi = 0;
  size_t background_one_pixel = 0;
  for (const char* backend : kBackends) {
    SCOPED_TRACE(backend);
    for (size_t ci = 0; ci < std::size(cases); ++ci) {
      const Case& c = cases[ci];
      auto r = Make(model, Settings(backend, c.w, c.h));
      ASSERT_TRUE(r);
      core::View v = Look(c.eye, c.at, double(c.w) / c.h);
      auto st = r->Render(v, v.frustum());
      ASSERT_TRUE(st.ok()) << st.error().message;
      auto ids = r->ReadIds();
      ASSERT_TRUE(ids.ok());
      EXPECT_EQ(Background(*ids), 0u) << "view " << ci;
      if (std::string(backend) == "cpu") {
        // How large the finest spacing is on screen in this view (depth range of the room).
        const double f = c.h / 2.0 / std::tan(v.fov_y / 2);
        double dmin = 1e30, dmax = 0;
        for (int k = 0; k < 8; ++k) {
          const core::Vec3d corner{4.0 * (k & 1), 4.0 * ((k >> 1) & 1), 4.0 * ((k >> 2) & 1)};
          dmax = std::max(dmax, core::Norm(corner - c.eye));
        }
        dmin = std::min({c.eye.x, c.eye.y, c.eye.z, 4 - c.eye.x, 4 - c.eye.y, 4 - c.eye.z});
        p_lo = std::min(p_lo, leaf_min * f / dmax);
        p_hi = std::max(p_hi, leaf_max * f / dmin);
        // Without adaptive splats (one-pixel points) the views show the background.
        RenderSettings one = Settings(backend, c.w, c.h);
        one.point_size = 1;
        auto r1 = Make(model, one);
        ASSERT_TRUE(r1 && r1->Render(v, v.frustum()).ok());
        background_one_pixel += Background(*r1->ReadIds());
      }
    }
  }
  std::printf("room: leaf spacing %.4f..%.4f m projects to %.2f..%.2f px over the views\n",
              leaf_min, leaf_max, p_lo, p_hi);
  EXPECT_LE(p_lo, 0.5);
  EXPECT_GE(p_hi, 8.0);
  std::printf("room: with one-pixel points %zu background pixels over the views\n",
              background_one_pixel);
  EXPECT_GT(background_one_pixel, 0u);
}

TEST_F(SurfacesTest, PlaneAtAGrazingAngleHasNoHoles) {
  const std::string model = *dir_ + "/plane";
  io::PointChunk c;
  c.attributes = io::kColor;
  const double h = 0.05;
  for (int i = 0; i < 400; ++i)
    for (int j = 0; j < 200; ++j) {
      c.position.push_back({(i + 0.5) * h, -5 + (j + 0.5) * h, 0});
      c.color.push_back({40000, 40000, 40000});
    }
  ASSERT_TRUE(test::BuildScene(model, std::move(c), 2000).ok());
  const int W = 200, H = 120;
  // Eye 0.3 m above the plane, looking along it slightly down: rays reach it at 1 to 30
  // degrees.
  core::View v = Look({-0.5, 0.0, 0.3}, {10, 0.3, -0.4}, double(W) / H, 0.9);
  const core::Mat4d R = core::ViewRotationOnly(v);  // world -> camera (column-major)
  const double ty = std::tan(v.fov_y / 2), tx = ty * v.aspect;
  for (const char* backend : kBackends) {
    SCOPED_TRACE(backend);
    auto r = Make(model, Settings(backend, W, H));
    ASSERT_TRUE(r);
    ASSERT_TRUE(r->Render(v, v.frustum()).ok());
    auto ids = r->ReadIds();
    ASSERT_TRUE(ids.ok());
    size_t inside = 0, holes = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        // The pixel centre's ray (camera: -z forward, y up; image rows top-down).
        const double cx = (2 * (x + 0.5) / W - 1) * tx, cy = (1 - 2 * (y + 0.5) / H) * ty;
        const core::Vec3d d{R[0] * cx + R[1] * cy - R[2], R[4] * cx + R[5] * cy - R[6],
                            R[8] * cx + R[9] * cy - R[10]};
        if (!(d.z < 0)) continue;
        const double t = -v.position.z / d.z;
        const core::Vec3d p = v.position + d * t;
        // Well inside the sampled rectangle [0, 20] x [-5, 5].
        if (p.x < 0.2 || p.x > 19.0 || std::fabs(p.y) > 4.5) continue;
        ++inside;
        const uint8_t* px = ids->at(x, y);
        holes += px[0] == 0 && px[1] == 0 && px[2] == 0 && px[3] == 0;
      }
    EXPECT_GT(inside, size_t(W * H / 4));
    EXPECT_EQ(holes, 0u) << "of " << inside << " pixels on the plane";
  }
}

// LAS 1.2, point format 1 (28-byte records, no colour), scale 1 mm.
void WriteLasFormat1(const std::string& path, const std::vector<core::Vec3d>& p,
                     const std::vector<uint16_t>& intensity) {
  std::vector<uint8_t> h(227, 0);
  auto put = [&](size_t off, const void* v, size_t n) { std::memcpy(h.data() + off, v, n); };
  std::memcpy(h.data(), "LASF", 4);
  h[24] = 1;
  h[25] = 2;
  uint16_t hs = 227;
  uint32_t offset = 227, count = uint32_t(p.size());
  uint16_t rl = 28;
  put(94, &hs, 2);
  put(96, &offset, 4);
  h[104] = 1;
  put(105, &rl, 2);
  put(107, &count, 4);
  double scale = 0.001, zero = 0;
  core::Box3d b;
  for (const auto& q : p) b.extend(q);
  for (int a = 0; a < 3; ++a) {
    put(131 + 8 * a, &scale, 8);
    put(155 + 8 * a, &zero, 8);
  }
  double mx[3] = {b.max.x, b.max.y, b.max.z}, mn[3] = {b.min.x, b.min.y, b.min.z};
  for (int a = 0; a < 3; ++a) {
    put(179 + 16 * a, &mx[a], 8);
    put(187 + 16 * a, &mn[a], 8);
  }
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(h.data()), std::streamsize(h.size()));
  for (size_t i = 0; i < p.size(); ++i) {
    uint8_t r[28] = {};
    int32_t q[3] = {int32_t(std::lround(p[i].x / scale)), int32_t(std::lround(p[i].y / scale)),
                    int32_t(std::lround(p[i].z / scale))};
    std::memcpy(r, q, 12);
    std::memcpy(r + 12, &intensity[i], 2);
    f.write(reinterpret_cast<const char*>(r), 28);
  }
}

TEST_F(SurfacesTest, IntensityOfEightTwelveAndSixteenBitScansIsStretched) {
  struct Range {
    const char* name;
    uint16_t lo, hi;
  };
  // A real terrestrial scan without RGB has intensities 17..2744 (12 bits).
  for (const Range rg :
       {Range{"8-bit", 3, 250}, Range{"12-bit", 17, 2744}, Range{"16-bit", 90, 65000}}) {
    SCOPED_TRACE(rg.name);
    std::vector<core::Vec3d> p;
    std::vector<uint16_t> in;
    std::mt19937 rng(11);
    std::uniform_int_distribution<int> d(rg.lo, rg.hi);
    for (int i = 0; i < 250; ++i)
      for (int j = 0; j < 250; ++j) {
        p.push_back({0.02 * i, 0.02 * j, 0.0});
        in.push_back(uint16_t(d(rng)));
      }
    const std::string las = *dir_ + "/" + rg.name + ".las",
                      model = *dir_ + "/" + rg.name + ".model";
    WriteLasFormat1(las, p, in);
    octree::BuildOptions o;
    o.capacity = 2000;
    o.threads = 2;
    o.memory = 64ull << 20;
    o.overwrite = true;
    auto built = octree::BuildModel({octree::FileInput(las)}, model, o);
    ASSERT_TRUE(built.ok()) << built.error().message;
    auto m = octree::Model::Open(model);
    ASSERT_TRUE(m.ok());
    const octree::Metadata& md = m->metadata();
    ASSERT_TRUE(md.has_intensity_range);
    // The stored range is the 1st and 99th percentile of the values, within their 0.2 % bins.
    std::vector<uint16_t> sorted = in;
    std::sort(sorted.begin(), sorted.end());
    const double p1 = sorted[size_t(0.01 * double(sorted.size() - 1))] / 65535.0;
    const double p99 = sorted[size_t(std::ceil(0.99 * double(sorted.size() - 1)))] / 65535.0;
    EXPECT_NEAR(md.intensity_low, p1, p1 * 0.002 + 1e-12);
    EXPECT_NEAR(md.intensity_high, p99, p99 * 0.002 + 1e-12);
    EXPECT_EQ(ResolveColorMode("auto", md), render::ColorMode::kIntensity);

    core::View v = Look({2.5, 2.5, 3.0}, {2.5, 2.51, 0}, 4.0 / 3.0, 1.2);
    std::vector<image::Image> colours;
    for (const char* backend : kBackends) {
      for (const char* mode : {"auto", "intensity"}) {
        RenderSettings s = Settings(backend, 160, 120);
        s.color_mode = mode;
        auto r = Make(model, s);
        ASSERT_TRUE(r);
        ASSERT_TRUE(r->Render(v, v.frustum()).ok());
        auto col = r->ReadColor();
        ASSERT_TRUE(col.ok());
        std::vector<int> grey;
        double sum = 0;
        for (size_t k = 0; k + 4 <= col->rgba.size(); k += 4) {
          sum += col->rgba[k];
          grey.push_back(col->rgba[k]);
        }
        std::sort(grey.begin(), grey.end());
        const double mean = sum / double(grey.size());
        std::printf("%s %s %s: mean grey %.1f, 2nd..98th percentile %d..%d\n", rg.name, backend,
                    mode, mean, grey[grey.size() / 50], grey[grey.size() * 49 / 50]);
        EXPECT_GT(mean, 90.0) << backend << " " << mode;                  // well above black
        EXPECT_LE(grey[grey.size() / 50], 20) << backend << " " << mode;  // the stretch spans
        EXPECT_GE(grey[grey.size() * 49 / 50], 235) << backend << " " << mode;
        colours.push_back(std::move(col).value());
      }
    }
    EXPECT_EQ(colours[0].rgba, colours[1].rgba);  // auto is the stretched intensity
    EXPECT_EQ(colours[2].rgba, colours[0].rgba);  // gl-compute equals cpu
    EXPECT_GE(double(SamePixels(colours[4], colours[0])) / double(160 * 120), 0.999);
  }
}

TEST_F(SurfacesTest, SurfaceAccuracyCountsPixelsOnTheRightSurface) {
  const std::string model = *dir_ + "/room_acc";
  ASSERT_TRUE(test::BuildScene(model, BoxRoom(0.04), 1000).ok());
  core::View v = Look({0.5, 0.6, 0.7}, {4, 3.5, 3}, 160.0 / 120);
  for (const char* backend : kBackends) {
    SCOPED_TRACE(backend);
    RenderSettings s = Settings(backend, 160, 120);
    s.visibility = "plp";
    s.measure_accuracy = true;
    s.point_budget = ~0ull;
    auto full = Make(model, s);
    ASSERT_TRUE(full);
    auto f = full->Render(v, v.frustum());
    ASSERT_TRUE(f.ok()) << f.error().message;
    EXPECT_EQ(f->accuracy, 1.0);
    EXPECT_EQ(f->accuracy_surface, 1.0);
    s.point_budget = 4000;
    auto small = Make(model, s);
    ASSERT_TRUE(small);
    auto g = small->Render(v, v.frustum());
    ASSERT_TRUE(g.ok()) << g.error().message;
    std::printf("%s, budget 4000: id accuracy %.4f, surface accuracy %.4f\n", backend, g->accuracy,
                g->accuracy_surface);
    // Coarse nodes cover the walls with other node ids, many of their pixels on the right
    // surface (cpu: id accuracy 0.016, surface accuracy 0.64 here).
    EXPECT_LT(g->accuracy, 0.1);
    EXPECT_GT(g->accuracy_surface, g->accuracy + 0.3);
    EXPECT_LT(g->accuracy_surface, 1.0);
  }
}

TEST_F(SurfacesTest, EightBitColoursInSixteenBitFieldsAreNotBlack) {
  // Colours 0..255 in the 16-bit fields (as in many LAS files): drawn as 8-bit colours.
  const std::string model = *dir_ + "/rgb8";
  io::PointChunk c = BoxRoom(0.05);
  for (size_t i = 0; i < c.color.size(); ++i)
    c.color[i] = {uint16_t(100 + i % 100), uint16_t(200), uint16_t(i % 256)};
  ASSERT_TRUE(test::BuildScene(model, std::move(c), 2000).ok());
  core::View v = Look({2, 2, 2}, {4, 3, 1}, 160.0 / 120);
  std::vector<image::Image> colours;
  for (const char* backend : kBackends) {
    auto r = Make(model, Settings(backend, 160, 120));
    ASSERT_TRUE(r);
    ASSERT_TRUE(r->Render(v, v.frustum()).ok());
    auto col = r->ReadColor();
    ASSERT_TRUE(col.ok());
    // Green is 200 / 255 of full scale in every pixel (every pixel shows the room).
    for (size_t k = 0; k + 4 <= col->rgba.size(); k += 4)
      ASSERT_EQ(col->rgba[k + 1], 200) << backend;
    colours.push_back(std::move(col).value());
  }
  EXPECT_EQ(colours[1].rgba, colours[0].rgba);
  EXPECT_EQ(colours[2].rgba, colours[0].rgba);
}

TEST(ColorAuto, PicksRgbThenStretchedIntensityThenElevation) {
  octree::Metadata m;
  m.attributes = io::kColor | io::kIntensity;
  EXPECT_EQ(ResolveColorMode("auto", m), render::ColorMode::kRgb);
  m.attributes = io::kIntensity;
  EXPECT_EQ(ResolveColorMode("auto", m), render::ColorMode::kElevation);  // no range (version 1)
  m.has_intensity_range = true;
  m.intensity_low = m.intensity_high = 0.25;  // constant intensity: nothing to stretch
  EXPECT_EQ(ResolveColorMode("auto", m), render::ColorMode::kElevation);
  m.intensity_high = 0.5;
  EXPECT_EQ(ResolveColorMode("auto", m), render::ColorMode::kIntensity);
  m.attributes = 0;
  EXPECT_EQ(ResolveColorMode("auto", m), render::ColorMode::kElevation);
  EXPECT_EQ(ResolveColorMode("normal", m), render::ColorMode::kNormal);
}

TEST_F(SurfacesTest, UtmOffsetRendersLikeTheOriginInEveryBackend) {
  const core::Vec3d utm{515368, 4918340, 1200};
  const std::string a = *dir_ + "/origin", b = *dir_ + "/utm";
  ASSERT_TRUE(test::BuildScene(a, test::IndoorScene(80000)).ok());
  ASSERT_TRUE(test::BuildScene(b, test::IndoorScene(80000, utm)).ok());
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(0, 1);
  for (const char* backend : kBackends) {
    SCOPED_TRACE(backend);
    for (double ps : {0.0, 1.0}) {
      RenderSettings s = Settings(backend, 160, 120);
      s.point_size = ps;
      auto ra = Make(a, s), rb = Make(b, s);
      ASSERT_TRUE(ra && rb);
      size_t n = 0, same_colour = 0, same_id = 0;
      for (int i = 0; i < 3; ++i) {
        core::Vec3d eye{1 + 18 * u(rng), 1 + 10 * u(rng), 0.5 + 2 * u(rng)};
        core::Vec3d at{20 * u(rng), 12 * u(rng), 1.0};
        core::View v = Look(eye, at, 160.0 / 120, 1.0),
                   w = Look(eye + utm, at + utm, 160.0 / 120, 1.0);
        w.orientation = v.orientation;
        ASSERT_TRUE(ra->Render(v, v.frustum()).ok());
        ASSERT_TRUE(rb->Render(w, w.frustum()).ok());
        same_colour += SamePixels(*ra->ReadColor(), *rb->ReadColor());
        same_id += SamePixels(*ra->ReadIds(), *rb->ReadIds());
        n += 160 * 120;
      }
      std::printf("utm %s, point size %g: %.6f of pixels equal in colour, %.6f in id\n", backend,
                  ps, double(same_colour) / double(n), double(same_id) / double(n));
      EXPECT_GE(double(same_colour) / double(n), 0.999) << "point size " << ps;
      EXPECT_GE(double(same_id) / double(n), 0.999) << "point size " << ps;
    }
  }
}

}  // namespace
}  // namespace pw::viewer
