// Paper 001's hybrid rendering through the frame renderer (docs/architecture-viewer.md "Hybrid
// rendering"): a room of smoothly coloured planes with a sphere (not planar: remaining points),
// built into a model and its hybrid layer (pw-prep planes' BuildHybrid), rendered points-only and
// hybrid from the same views in every backend. Pins: the hybrid frame covers >= 99% of the
// points-only foreground with mean |dRGB| <= 8 on the pixels both cover; crack hiding removes
// hole pixels to <= 10% of the count without it (the grow includes half a pixel's diagonal:
// hybrid.h CrackHidingGrow); cpu
// and gl-compute hybrid frames are equal pixel for pixel (quads rasterised by the same CPU
// rasteriser); PLP and cPLP run with
// --hybrid; a model without a layer is a one-line error naming it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "gfx/context.h"
#include "planes/hybrid.h"
#include "require.h"
#include "scene.h"
#include "viewer/frame_renderer.h"

namespace pw::viewer {
namespace {

const char* const kBackends[] = {"cpu", "gl-compute", "gl-points"};
constexpr int kW = 192, kH = 144;

// Floor 8 x 6 and four walls 3 high, colours that vary smoothly with position, and a sphere of
// radius 1 on the floor.
io::PointChunk Room(size_t points, uint32_t seed) {
  io::PointChunk c;
  c.attributes = io::kColor;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  auto colour = [](const core::Vec3d& p) {
    auto ch = [](double v) { return uint16_t(std::clamp(v, 0.0, 1.0) * 65535); };
    return io::Rgb16{ch(0.5 + 0.4 * std::sin(p.x * 0.7)), ch(0.5 + 0.4 * std::cos(p.y * 0.9)),
                     ch(0.5 + 0.3 * std::sin(p.z * 1.3 + p.x * 0.2))};
  };
  const size_t sphere = points / 10, planes = points - sphere;
  for (size_t i = 0; i < planes; ++i) {
    // Area-weighted: floor 48, walls 24 + 24 + 18 + 18.
    double a = u(rng) * 132, s = u(rng), t = u(rng);
    core::Vec3d p;
    if (a < 48)
      p = {8 * s, 6 * t, 0};
    else if (a < 72)
      p = {8 * s, 0, 3 * t};
    else if (a < 96)
      p = {8 * s, 6, 3 * t};
    else if (a < 114)
      p = {0, 6 * s, 3 * t};
    else
      p = {8, 6 * s, 3 * t};
    c.position.push_back(p);
    c.color.push_back(colour(p));
  }
  std::normal_distribution<double> g(0, 1);
  for (size_t i = 0; i < sphere; ++i) {
    core::Vec3d d{g(rng), g(rng), g(rng)};
    core::Vec3d p = core::Vec3d{5, 3, 1} + core::Normalized(d);
    c.position.push_back(p);
    c.color.push_back(colour(p));
  }
  return c;
}

class HybridGlTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(test::TempDir("hybrid"));
    auto r = test::BuildScene(model(), Room(800000, 5), 5000);
    ASSERT_TRUE(r.ok()) << r.error().message;
    planes::HybridOptions ho;
    auto h = planes::BuildHybrid(model(), ho);
    ASSERT_TRUE(h.ok()) << h.error().message;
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
  static std::string model() { return *dir_ + "/model"; }
  static std::unique_ptr<FrameRenderer> Make(const RenderSettings& s) {
    auto r = CreateFrameRenderer(model(), s, s.backend == "cpu" ? nullptr : context_);
    EXPECT_TRUE(r.ok()) << s.backend << ": " << r.error().message;
    return r.ok() ? std::move(r).value() : nullptr;
  }
  static std::string* dir_;
  static std::string* why_;
  static gfx::Context* context_;
};
std::string* HybridGlTest::dir_ = nullptr;
std::string* HybridGlTest::why_ = nullptr;
gfx::Context* HybridGlTest::context_ = nullptr;

RenderSettings Settings(const std::string& backend, bool hybrid) {
  RenderSettings s;
  s.backend = backend;
  s.width = kW;
  s.height = kH;
  s.visibility = "frustum";
  s.complete = true;
  s.cache_bytes = 128ull << 20;
  s.look_ahead_frames = 0;
  s.hybrid = hybrid;
  // One-pixel points: the point render's foreground is where points are, not where splats
  // grown to the spacing reach past a surface's outline (the model is dense enough to be closed
  // at one pixel per point).
  s.point_size = 1;
  return s;
}

// Views from outside and above the room, looking at its middle.
std::vector<core::View> Views() {
  std::vector<core::View> out;
  const core::Vec3d centre{4, 3, 0.8};
  for (int i = 0; i < 4; ++i) {
    const double a = 0.4 + i * 1.3;
    core::View v;
    v.position = centre + core::Vec3d{9 * std::cos(a), 9 * std::sin(a), 7};
    v.orientation = core::LookRotation(centre - v.position, {0, 0, 1});
    v.fov_y = 1.0;
    v.aspect = double(kW) / kH;
    v.near_plane = 0.1;
    v.far_plane = 100;
    out.push_back(v);
  }
  return out;
}

struct Frame {
  image::Image color, ids;
  FrameStats stats;
};
Frame RenderFrame(FrameRenderer& r, const core::View& v) {
  Frame f;
  auto st = r.Render(v, v.frustum());
  EXPECT_TRUE(st.ok()) << st.error().message;
  if (!st.ok()) return f;
  f.stats = *st;
  auto c = r.ReadColor();
  auto i = r.ReadIds();
  EXPECT_TRUE(c.ok() && i.ok());
  if (c.ok()) f.color = std::move(c).value();
  if (i.ok()) f.ids = std::move(i).value();
  return f;
}
bool Foreground(const Frame& f, size_t p) {
  const uint8_t* id = &f.ids.rgba[p * 4];
  return id[0] | id[1] | id[2] | id[3];
}

struct Compare {
  size_t foreground = 0, covered = 0, holes = 0;
  size_t extra = 0;  // hybrid foreground where the point render shows background
  double drgb = 0;   // sum over shared pixels of the mean |dRGB| of the channels
};
void Accumulate(const Frame& points, const Frame& hybrid, Compare& c) {
  ASSERT_EQ(points.ids.rgba.size(), hybrid.ids.rgba.size());
  for (size_t p = 0; p < size_t(kW) * kH; ++p) {
    if (!Foreground(points, p)) {
      c.extra += Foreground(hybrid, p) ? 1 : 0;
      continue;
    }
    ++c.foreground;
    if (!Foreground(hybrid, p)) {
      ++c.holes;
      continue;
    }
    ++c.covered;
    double d = 0;
    for (int k = 0; k < 3; ++k)
      d += std::abs(int(points.color.rgba[p * 4 + size_t(k)]) -
                    int(hybrid.color.rgba[p * 4 + size_t(k)]));
    c.drgb += d / 3;
  }
}

TEST_F(HybridGlTest, HybridCoversThePointRenderInEveryBackend) {
  for (const char* b : kBackends) {
    auto pts = Make(Settings(b, false));
    auto hyb = Make(Settings(b, true));
    ASSERT_TRUE(pts && hyb);
    Compare c;
    uint64_t quads = 0;
    for (const core::View& v : Views()) {
      Frame fp = RenderFrame(*pts, v), fh = RenderFrame(*hyb, v);
      quads += fh.stats.quads_drawn;
      EXPECT_EQ(fp.stats.quads_drawn, 0u);
      Accumulate(fp, fh, c);
    }
    EXPECT_GT(quads, 0u) << b;
    ASSERT_GT(c.foreground, size_t(kW) * kH) << b;
    const double coverage = double(c.covered) / double(c.foreground);
    const double mean = c.drgb / double(std::max<size_t>(c.covered, 1));
    std::printf("%s: coverage %.4f of %zu foreground pixels, mean |dRGB| %.2f, %llu quads\n", b,
                coverage, c.foreground, mean, (unsigned long long)quads);
    EXPECT_GE(coverage, 0.99) << b;  // 0.9982 in every backend
    EXPECT_LE(mean, 8.0) << b;
  }
}

TEST_F(HybridGlTest, CrackHidingRemovesHoles) {
  for (const char* b : kBackends) {
    auto pts = Make(Settings(b, false));
    RenderSettings on = Settings(b, true), off = on;
    off.crack_hiding = false;
    auto hon = Make(on), hoff = Make(off);
    ASSERT_TRUE(pts && hon && hoff);
    Compare con, coff;
    for (const core::View& v : Views()) {
      Frame fp = RenderFrame(*pts, v);
      Accumulate(fp, RenderFrame(*hon, v), con);
      Accumulate(fp, RenderFrame(*hoff, v), coff);
    }
    std::printf(
        "%s: hole pixels %zu with crack hiding, %zu without; pixels beyond the point render's "
        "outline %zu with, %zu without (of %zu foreground)\n",
        b, con.holes, coff.holes, con.extra, coff.extra, con.foreground);
    EXPECT_GT(coff.holes, 0u) << b;  // the measurement can fail: without it there are cracks
    // Growing by eps alone left 37% (314 of 844), nearly all on outlines a quad shares with
    // empty space; with the half-pixel diagonal this scene gives 7.1% (60 of 844).
    EXPECT_LE(double(con.holes), 0.10 * double(coff.holes)) << b;
    // The price: quads reach past the outline by at most about a pixel.
    EXPECT_LE(double(con.extra), 0.05 * double(con.foreground)) << b;
  }
}

TEST_F(HybridGlTest, CpuAndGlComputeDrawTheSameHybridFrame) {
  auto cpu = Make(Settings("cpu", true));
  auto glc = Make(Settings("gl-compute", true));
  ASSERT_TRUE(cpu && glc);
  for (const core::View& v : Views()) {
    Frame a = RenderFrame(*cpu, v), b = RenderFrame(*glc, v);
    EXPECT_GT(a.stats.quads_drawn, 0u);
    EXPECT_EQ(a.stats.quads_drawn, b.stats.quads_drawn);
    ASSERT_EQ(a.color.rgba.size(), b.color.rgba.size());
    size_t diff_c = 0, diff_i = 0;
    for (size_t k = 0; k < a.color.rgba.size(); k += 4) {
      diff_c += std::memcmp(&a.color.rgba[k], &b.color.rgba[k], 4) != 0;
      diff_i += std::memcmp(&a.ids.rgba[k], &b.ids.rgba[k], 4) != 0;
    }
    EXPECT_EQ(diff_c, 0u);
    EXPECT_EQ(diff_i, 0u);
  }
}

TEST_F(HybridGlTest, PlpAndCplpRunOnHybridNodes) {
  for (const char* vis : {"plp", "cplp"}) {
    RenderSettings s = Settings("cpu", true);
    s.visibility = vis;
    s.measure_accuracy = true;
    auto r = Make(s);
    auto full = Make(Settings("cpu", true));
    ASSERT_TRUE(r && full);
    for (const core::View& v : Views()) {
      Frame f = RenderFrame(*r, v), g = RenderFrame(*full, v);
      EXPECT_GT(f.stats.quads_drawn, 0u) << vis;
      EXPECT_LE(f.stats.nodes_drawn, g.stats.nodes_drawn) << vis;
      // Accuracy against the full-resolution point render: a hybrid pixel is right where the
      // point render shows a node of its subtree.
      // 0.84 to 0.85 on these views (quads grown over outlines, nodes of other subtrees).
      EXPECT_GT(f.stats.accuracy_foreground, 0.8) << vis;
      if (std::string(vis) == "cplp") {
        // Conservative: the same pixels as the frustum-culled hybrid frame.
        size_t diff = 0;
        for (size_t k = 0; k < f.ids.rgba.size(); k += 4)
          diff += std::memcmp(&f.ids.rgba[k], &g.ids.rgba[k], 4) != 0;
        EXPECT_LE(double(diff), 0.01 * kW * kH) << vis;
      }
    }
  }
}

TEST_F(HybridGlTest, AModelWithoutALayerIsAOneLineError) {
  const std::string bare = *dir_ + "/bare";
  auto r = test::BuildScene(bare, Room(20000, 9), 5000);
  ASSERT_TRUE(r.ok()) << r.error().message;
  auto f = CreateFrameRenderer(bare, Settings("cpu", true));
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.error().message.find(bare), std::string::npos) << f.error().message;
  EXPECT_EQ(f.error().message.find('\n'), std::string::npos) << f.error().message;
}

}  // namespace
}  // namespace pw::viewer
