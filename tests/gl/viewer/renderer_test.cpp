// The out-of-core frame renderer on the cpu backend: cPLP frames equal exact frames pixel for
// pixel on random viewpoints; infinite-budget PLP is exact and reports accuracy 1; a small budget
// reports less; a model far from the origin renders like the same model at the origin; the
// standalone mode writes frames and statistics.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

#include <nlohmann/json.hpp>

#include "octree/model.h"
#include "scene.h"
#include "server/standalone.h"
#include "viewer/camera_path.h"
#include "viewer/frame_renderer.h"

namespace pw::viewer {
namespace {

class ViewerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(test::TempDir("scene"));
    auto r = test::BuildScene(*dir_ + "/model", test::IndoorScene(300000));
    ASSERT_TRUE(r.ok()) << r.error().message;
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
  }
  static std::string model() { return *dir_ + "/model"; }
  static std::string* dir_;
};
std::string* ViewerTest::dir_ = nullptr;

RenderSettings Settings(const std::string& vis, uint64_t budget) {
  RenderSettings s;
  s.backend = "cpu";
  s.width = 160;
  s.height = 120;
  s.visibility = vis;
  s.point_budget = budget;
  s.complete = true;
  s.cache_bytes = 256ull << 20;
  return s;
}

core::View RandomView(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> x(0.5, 19.5), y(0.5, 11.5), z(0.5, 2.5),
      a(0, 2 * std::numbers::pi);
  core::View v;
  v.position = {x(rng), y(rng), z(rng)};
  double yaw = a(rng);
  v.orientation = core::LookRotation({std::cos(yaw), std::sin(yaw), -0.2}, {0, 0, 1});
  v.fov_y = 1.0;
  v.aspect = 160.0 / 120;
  v.near_plane = 0.05;
  v.far_plane = 100;
  return v;
}

TEST_F(ViewerTest, ConservativeFramesEqualExactFrames) {
  for (double ps : {0.0, 3.0}) {
    // Adaptive splats (ps 0) at most 4 pixels: cPLP grows every cell's rectangle by half the
    // widest splat, and at 160x120 the default 16 leaves nothing to cull.
    auto s_exact = Settings("frustum", 0);
    s_exact.point_size = ps;
    s_exact.max_point_size = 4;
    auto s_cplp = Settings("cplp", 20000);
    s_cplp.point_size = ps;
    s_cplp.max_point_size = 4;
    auto exact = CreateFrameRenderer(model(), s_exact);
    ASSERT_TRUE(exact.ok()) << exact.error().message;
    auto cplp = CreateFrameRenderer(model(), s_cplp);
    ASSERT_TRUE(cplp.ok()) << cplp.error().message;
    std::mt19937_64 rng(11);
    uint64_t saved = 0;
    for (int i = 0; i < 10; ++i) {
      core::View v = RandomView(rng);
      auto a = (*exact)->Render(v, v.frustum());
      auto b = (*cplp)->Render(v, v.frustum());
      ASSERT_TRUE(a.ok() && b.ok());
      auto ia = (*exact)->ReadIds(), ib = (*cplp)->ReadIds();
      ASSERT_TRUE(ia.ok() && ib.ok());
      ASSERT_EQ(ia->rgba, ib->rgba) << "view " << i << " point size " << ps;
      auto ca = (*exact)->ReadColor(), cb = (*cplp)->ReadColor();
      ASSERT_EQ(ca->rgba, cb->rgba) << "view " << i;
      EXPECT_EQ(b->nodes_missing, 0u);
      saved += a->nodes_drawn - b->nodes_drawn;
    }
    EXPECT_GT(saved, 0u);  // occlusion did save nodes
  }
}

TEST_F(ViewerTest, AccuracyOfBudgets) {
  std::mt19937_64 rng(5);
  core::View v = RandomView(rng);
  auto s = Settings("plp", ~0ull);
  s.measure_accuracy = true;
  auto full = CreateFrameRenderer(model(), s);
  ASSERT_TRUE(full.ok());
  auto f = (*full)->Render(v, v.frustum());
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->accuracy, 1.0);
  EXPECT_EQ(f->accuracy_foreground, 1.0);
  s.point_budget = 3000;
  auto small = CreateFrameRenderer(model(), s);
  auto g = (*small)->Render(v, v.frustum());
  ASSERT_TRUE(g.ok());
  EXPECT_LT(g->accuracy, 1.0);
  EXPECT_GT(g->accuracy, 0.0);
  EXPECT_LE(g->accuracy_foreground, g->accuracy);
  // The budget, plus at most one cell's chain of nodes (root .. leaf) past it.
  auto m = octree::Model::Open(model());
  ASSERT_TRUE(m.ok());
  uint64_t longest_chain = 0;
  for (const auto& n : m->nodes()) {
    uint64_t sum = 0;
    for (int32_t k = int32_t(&n - m->nodes().data()); k >= 0; k = m->nodes()[size_t(k)].parent)
      sum += m->nodes()[size_t(k)].point_count;
    longest_chain = std::max(longest_chain, sum);
  }
  EXPECT_LE(g->points_drawn, 3000u + longest_chain);
  EXPECT_LT(g->points_drawn, f->points_drawn);
  // The colour image returned is the PLP frame's, not the exact one drawn for the comparison.
  auto ids = (*small)->ReadIds();
  ASSERT_TRUE(ids.ok());
  s.measure_accuracy = false;
  auto again = CreateFrameRenderer(model(), s);
  ASSERT_TRUE((*again)->Render(v, v.frustum()).ok());
  EXPECT_EQ((*again)->ReadIds()->rgba, ids->rgba);
}

TEST(ViewerPrecision, FarFromTheOriginRendersLikeAtTheOrigin) {
  std::string dir = test::TempDir("utm");
  ASSERT_TRUE(test::BuildScene(dir + "/a", test::IndoorScene(60000)).ok());
  ASSERT_TRUE(test::BuildScene(dir + "/b", test::IndoorScene(60000, {500000, 5000000, 100})).ok());
  auto s = Settings("frustum", 0);
  auto ra = CreateFrameRenderer(dir + "/a", s);
  auto rb = CreateFrameRenderer(dir + "/b", s);
  ASSERT_TRUE(ra.ok() && rb.ok());
  std::mt19937_64 rng(3);
  int differing = 0;
  for (int i = 0; i < 4; ++i) {
    core::View v = RandomView(rng);
    core::View w = v;
    w.position = v.position + core::Vec3d{500000, 5000000, 100};
    ASSERT_TRUE((*ra)->Render(v, v.frustum()).ok());
    ASSERT_TRUE((*rb)->Render(w, w.frustum()).ok());
    auto ca = (*ra)->ReadColor(), cb = (*rb)->ReadColor();
    for (size_t k = 0; k < ca->rgba.size(); k += 4)
      differing += !std::equal(&ca->rgba[k], &ca->rgba[k] + 4, &cb->rgba[k]);
  }
  EXPECT_EQ(differing, 0);
  std::filesystem::remove_all(dir);
}

TEST_F(ViewerTest, StandaloneWritesFramesAndStatistics) {
  std::string out = test::TempDir("standalone");
  server::StandaloneOptions o;
  o.model = model();
  o.orbit = 3;
  o.out = out;
  o.render = Settings("plp", 20000);
  o.render.measure_accuracy = true;
  o.cache_mb = 64;
  ASSERT_EQ(server::RunStandalone(o), 0);
  for (int i = 0; i < 3; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "/frame_%05d.png", i);
    EXPECT_TRUE(std::filesystem::exists(out + name)) << name;
  }
  EXPECT_FALSE(std::filesystem::exists(out + "/frame_00003.png"));
  std::ifstream in(out + "/stats.json");
  auto j = nlohmann::json::parse(in);
  ASSERT_EQ(j.size(), 3u);
  for (const char* k :
       {"frame_ms", "points_drawn", "nodes_visible", "nodes_drawn", "nodes_missing", "cache_hits",
        "bytes_read", "prefetch_hits", "accuracy", "accuracy_foreground"})
    EXPECT_TRUE(j[0].contains(k)) << k;
  EXPECT_GT(j[0]["bytes_read"].get<uint64_t>(), 0u);
  EXPECT_GT(j[0]["accuracy"].get<double>(), 0.5);
  // A path file plays back too; bad inputs give an error exit.
  CameraPath p;
  p.keys.push_back({0, {2, 6, 1.5}, core::LookRotation({1, 0, 0}, {0, 0, 1}), 1.0});
  p.keys.push_back({1, {8, 6, 1.5}, core::LookRotation({1, 0, 0}, {0, 0, 1}), 1.0});
  ASSERT_TRUE(WriteCameraPath(out + "/p.path", p).ok());
  server::StandaloneOptions q = o;
  q.orbit = 0;
  q.path = out + "/p.path";
  q.fps = 2;
  q.out = out + "/p";
  ASSERT_EQ(server::RunStandalone(q), 0);
  EXPECT_TRUE(std::filesystem::exists(out + "/p/frame_00002.png"));
  q.model = out + "/no-such-model";
  EXPECT_EQ(server::RunStandalone(q), 1);
  q.model = model();
  q.path = out + "/missing.path";
  EXPECT_EQ(server::RunStandalone(q), 1);
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace pw::viewer
