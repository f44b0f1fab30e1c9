// The GL draw backends through the out-of-core frame renderer (FrameRenderer), not only through
// the backend interface: the same model and views rendered with cpu, gl-compute and gl-points
// (gl-compute equal to cpu pixel for pixel, gl-points on at least 99.9% of the pixels), the ID
// buffer's accuracy measurement on the GL backends, and a 2x2 wall with bezels rendered tile by
// tile through SetCanvas as pw-server's ranks do, stitched and compared with one render of the
// whole canvas.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "gfx/context.h"
#include "require.h"
#include "scene.h"
#include "viewer/frame_renderer.h"
#include "wall/geometry.h"

namespace pw::viewer {
namespace {

const char* const kBackends[] = {"cpu", "gl-compute", "gl-points"};

class ViewerGlTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(test::TempDir("gl_backends"));
    auto r = test::BuildScene(*dir_ + "/model", test::IndoorScene(200000));
    ASSERT_TRUE(r.ok()) << r.error().message;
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
  // One renderer per backend; the GL ones draw through the suite's context.
  static std::unique_ptr<FrameRenderer> Make(const RenderSettings& s) {
    auto r = CreateFrameRenderer(model(), s, s.backend == "cpu" ? nullptr : context_);
    EXPECT_TRUE(r.ok()) << s.backend << ": " << r.error().message;
    return r.ok() ? std::move(r).value() : nullptr;
  }
  static std::string* dir_;
  static std::string* why_;
  static gfx::Context* context_;
};
std::string* ViewerGlTest::dir_ = nullptr;
std::string* ViewerGlTest::why_ = nullptr;
gfx::Context* ViewerGlTest::context_ = nullptr;

RenderSettings Settings(const std::string& backend, int w, int h, double point_size) {
  RenderSettings s;
  s.backend = backend;
  s.width = w;
  s.height = h;
  s.visibility = "frustum";
  s.complete = true;
  s.point_size = point_size;
  s.cache_bytes = 128ull << 20;
  s.look_ahead_frames = 0;
  return s;
}

core::View RandomView(std::mt19937_64& rng, double aspect) {
  std::uniform_real_distribution<double> x(0.5, 19.5), y(0.5, 11.5), z(0.5, 2.5),
      a(0, 2 * std::numbers::pi);
  core::View v;
  v.position = {x(rng), y(rng), z(rng)};
  double yaw = a(rng);
  v.orientation = core::LookRotation({std::cos(yaw), std::sin(yaw), -0.2}, {0, 0, 1});
  v.fov_y = 1.0;
  v.aspect = aspect;
  v.near_plane = 0.05;
  v.far_plane = 100;
  return v;
}

struct Images {
  image::Image color, ids;  // ids: FrameRenderer::ReadIds (encoded node index + 1)
};
Images Read(FrameRenderer& r) {
  Images im;
  auto c = r.ReadColor();
  auto i = r.ReadIds();
  EXPECT_TRUE(c.ok() && i.ok());
  if (c.ok()) im.color = std::move(c).value();
  if (i.ok()) im.ids = std::move(i).value();
  return im;
}

size_t SamePixels(const image::Image& a, const image::Image& b) {
  if (a.width != b.width || a.height != b.height) return 0;
  size_t same = 0;
  for (size_t k = 0; k + 4 <= a.rgba.size(); k += 4)
    same += !std::memcmp(&a.rgba[k], &b.rgba[k], 4);
  return same;
}

TEST_F(ViewerGlTest, GlBackendsRenderTheModelLikeTheCpuBackend) {
  for (double ps : {0.0, 3.0}) {
    std::vector<std::unique_ptr<FrameRenderer>> r;
    for (const char* b : kBackends) {
      r.push_back(Make(Settings(b, 160, 120, ps)));
      ASSERT_TRUE(r.back());
    }
    std::mt19937_64 rng(13);
    size_t n = 0, same_color[3] = {}, same_id[3] = {};
    for (int i = 0; i < 6; ++i) {
      core::View v = RandomView(rng, 160.0 / 120);
      std::vector<Images> im;
      for (size_t k = 0; k < r.size(); ++k) {
        auto st = r[k]->Render(v, v.frustum());
        ASSERT_TRUE(st.ok()) << kBackends[k] << ": " << st.error().message;
        EXPECT_GT(st->points_drawn, 0u);
        im.push_back(Read(*r[k]));
      }
      n += size_t(160 * 120);
      for (size_t k = 0; k < r.size(); ++k) {
        same_color[k] += SamePixels(im[0].color, im[k].color);
        same_id[k] += SamePixels(im[0].ids, im[k].ids);
      }
      // gl-compute: the cpu backend's image, bit for bit, in every view.
      EXPECT_EQ(im[1].color.rgba, im[0].color.rgba) << "view " << i << " point size " << ps;
      EXPECT_EQ(im[1].ids.rgba, im[0].ids.rgba) << "view " << i << " point size " << ps;
    }
    for (size_t k = 1; k < r.size(); ++k)
      std::printf("viewer, point size %g: %s vs cpu: %.6f of pixels agree in colour, %.6f in id\n",
                  ps, kBackends[k], double(same_color[k]) / double(n),
                  double(same_id[k]) / double(n));
    EXPECT_EQ(same_color[1], n);
    EXPECT_GE(double(same_color[2]) / double(n), 0.999) << "point size " << ps;
    EXPECT_GE(double(same_id[2]) / double(n), 0.999) << "point size " << ps;
  }
}

TEST_F(ViewerGlTest, AccuracyIsMeasuredOnTheGlBackendsIdBuffers) {
  std::mt19937_64 rng(5);
  core::View v = RandomView(rng, 160.0 / 120);
  double small_accuracy[3] = {};
  for (size_t k = 0; k < 3; ++k) {
    SCOPED_TRACE(kBackends[k]);
    RenderSettings s = Settings(kBackends[k], 160, 120, 0);
    s.visibility = "plp";
    s.point_budget = ~0ull;
    s.measure_accuracy = true;
    auto full = Make(s);
    ASSERT_TRUE(full);
    auto f = full->Render(v, v.frustum());
    ASSERT_TRUE(f.ok()) << f.error().message;
    EXPECT_EQ(f->accuracy, 1.0);
    s.point_budget = 3000;
    auto small = Make(s);
    ASSERT_TRUE(small);
    auto g = small->Render(v, v.frustum());
    ASSERT_TRUE(g.ok()) << g.error().message;
    EXPECT_LT(g->accuracy, 1.0);
    EXPECT_GT(g->accuracy, 0.0);
    small_accuracy[k] = g->accuracy;
  }
  EXPECT_EQ(small_accuracy[1], small_accuracy[0]);  // the same ID buffers as cpu
  EXPECT_NEAR(small_accuracy[2], small_accuracy[0], 0.001);
}

// 2x2 tiles of 96x72 with bezels of 6 and 4 pixels: a 198x148 canvas.
wall::WallGeometry Wall() {
  wall::WallGeometry g;
  g.columns = 2;
  g.rows = 2;
  g.tile_width = 96;
  g.tile_height = 72;
  g.bezel_x = 6;
  g.bezel_y = 4;
  return g;
}

TEST_F(ViewerGlTest, StitchedWallTilesEqualTheWholeCanvas) {
  const wall::WallGeometry g = Wall();
  const int W = g.total_width(), H = g.total_height();
  for (double ps : {0.0, 3.0}) {
    std::vector<std::unique_ptr<FrameRenderer>> whole, tiles;
    for (const char* b : kBackends) {
      whole.push_back(Make(Settings(b, W, H, ps)));
      tiles.push_back(Make(Settings(b, g.tile_width, g.tile_height, ps)));
      ASSERT_TRUE(whole.back() && tiles.back());
    }
    std::mt19937_64 rng(17);
    size_t n = 0, same_whole[3] = {}, same_cpu[3] = {}, same_id_whole[3] = {};
    for (int v_i = 0; v_i < 3; ++v_i) {
      core::View v = RandomView(rng, g.aspect());
      const core::Frustum global =
          wall::GlobalFrustumFromFov(g, v.fov_y, v.near_plane, v.far_plane);
      std::vector<Images> ref;
      for (size_t k = 0; k < 3; ++k) {
        ASSERT_TRUE(whole[k]->Render(v, global).ok());
        ref.push_back(Read(*whole[k]));
      }
      for (int j = 0; j < g.rows; ++j)
        for (int i = 0; i < g.columns; ++i) {
          const wall::TileOrigin o = wall::TileOriginBottomUp(g, i, j);
          const wall::CropRect c = wall::TileCropTopDown(g, i, j);
          CanvasPlacement cp;
          cp.global = global;
          cp.width = W;
          cp.height = H;
          cp.x = o.x0;
          cp.y = o.y0;
          n += size_t(c.width) * size_t(c.height);
          for (size_t k = 0; k < 3; ++k) {
            tiles[k]->SetCanvas(cp);
            auto st = tiles[k]->Render(v, wall::TileFrustum(global, g, i, j));
            ASSERT_TRUE(st.ok()) << kBackends[k] << ": " << st.error().message;
            Images t = Read(*tiles[k]);
            ASSERT_EQ(t.color.width, c.width);
            for (int y = 0; y < c.height; ++y)
              for (int x = 0; x < c.width; ++x) {
                same_whole[k] +=
                    !std::memcmp(t.color.at(x, y), ref[k].color.at(c.x + x, c.y + y), 4);
                same_cpu[k] += !std::memcmp(t.color.at(x, y), ref[0].color.at(c.x + x, c.y + y), 4);
                same_id_whole[k] +=
                    !std::memcmp(t.ids.at(x, y), ref[k].ids.at(c.x + x, c.y + y), 4);
              }
          }
        }
    }
    for (size_t k = 0; k < 3; ++k)
      std::printf(
          "viewer wall tiles, point size %g: %s stitched vs its whole canvas %.6f "
          "(id %.6f), vs the cpu canvas %.6f\n",
          ps, kBackends[k], double(same_whole[k]) / double(n), double(same_id_whole[k]) / double(n),
          double(same_cpu[k]) / double(n));
    for (size_t k = 0; k < 2; ++k) {  // cpu and gl-compute: exact
      EXPECT_EQ(same_whole[k], n) << kBackends[k] << " point size " << ps;
      EXPECT_EQ(same_id_whole[k], n) << kBackends[k] << " point size " << ps;
      EXPECT_EQ(same_cpu[k], n) << kBackends[k] << " point size " << ps;
    }
    EXPECT_GE(double(same_whole[2]) / double(n), 0.999) << "point size " << ps;
    EXPECT_GE(double(same_id_whole[2]) / double(n), 0.999) << "point size " << ps;
    EXPECT_GE(double(same_cpu[2]) / double(n), 0.999) << "point size " << ps;
  }
}

// A wall at UTM coordinates: the same model shifted by (515368, 4918340, 1200), seen from the
// same shifted views, tile by tile through SetCanvas as pw-server's ranks draw, gives exactly the
// tiles of the model at the origin (colour and ids, every pixel) in every backend, gl-points
// included: the backends draw relative to each node's origin, so the offset never reaches float
// precision.
TEST_F(ViewerGlTest, WallTilesAtUtmCoordinatesEqualTheTilesAtTheOrigin) {
  const core::Vec3d utm{515368, 4918340, 1200};
  const std::string far_model = *dir_ + "/utm";
  ASSERT_TRUE(test::BuildScene(far_model, test::IndoorScene(200000, utm)).ok());
  const wall::WallGeometry g = Wall();
  const int W = g.total_width(), H = g.total_height();
  for (double ps : {0.0, 3.0}) {
    for (size_t k = 0; k < 3; ++k) {
      SCOPED_TRACE(std::string(kBackends[k]) + ", point size " + std::to_string(ps));
      const RenderSettings s = Settings(kBackends[k], g.tile_width, g.tile_height, ps);
      auto near_r = Make(s);
      auto far_r = CreateFrameRenderer(far_model, s, s.backend == "cpu" ? nullptr : context_);
      ASSERT_TRUE(near_r && far_r.ok());
      std::mt19937_64 rng(23);
      size_t n = 0, same_color = 0, same_id = 0, lit = 0;
      for (int v_i = 0; v_i < 3; ++v_i) {
        const core::View v = RandomView(rng, g.aspect());
        core::View w = v;
        w.position = v.position + utm;
        const core::Frustum global =
            wall::GlobalFrustumFromFov(g, v.fov_y, v.near_plane, v.far_plane);
        for (int j = 0; j < g.rows; ++j)
          for (int i = 0; i < g.columns; ++i) {
            const wall::TileOrigin o = wall::TileOriginBottomUp(g, i, j);
            CanvasPlacement cp;
            cp.global = global;
            cp.width = W;
            cp.height = H;
            cp.x = o.x0;
            cp.y = o.y0;
            const core::Frustum tile = wall::TileFrustum(global, g, i, j);
            near_r->SetCanvas(cp);
            (*far_r)->SetCanvas(cp);
            ASSERT_TRUE(near_r->Render(v, tile).ok());
            ASSERT_TRUE((*far_r)->Render(w, tile).ok());
            const Images a = Read(*near_r), b = Read(**far_r);
            n += size_t(a.color.width) * size_t(a.color.height);
            same_color += SamePixels(a.color, b.color);
            same_id += SamePixels(a.ids, b.ids);
            for (size_t p = 0; p + 4 <= a.ids.rgba.size(); p += 4)
              lit += (a.ids.rgba[p] | a.ids.rgba[p + 1] | a.ids.rgba[p + 2]) != 0;
          }
      }
      std::printf(
          "wall tiles at utm, %s, point size %g: %.6f of pixels equal in colour, %.6f in "
          "id (%zu pixels, %zu lit)\n",
          kBackends[k], ps, double(same_color) / double(n), double(same_id) / double(n), n, lit);
      EXPECT_GT(lit, n / 4) << "the views see too little of the model to compare";
      EXPECT_EQ(same_color, n);
      EXPECT_EQ(same_id, n);
    }
  }
}

}  // namespace
}  // namespace pw::viewer
