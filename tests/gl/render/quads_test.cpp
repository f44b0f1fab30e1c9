// The textured quads of pw::render (batch.h DrawQuad) on the cpu backend, no GL needed: crack
// hiding's geometry (grown by g, tilted towards the eye by at most g, nothing for g = 0), a
// face-on quad's exact pixel footprint with the alpha cut-out of one texel (magnified: no
// fallback to neighbouring texels), the minified lookup's fallback, depth and id, the
// depth test against points in both directions, near-plane clipping, and bad batches.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "render/backend.h"
#include "render/quads.h"

namespace pw::render {
namespace {

constexpr int kN = 64;

FrameParams Frame() {
  core::View v;
  v.position = {0, 0, 0};
  v.orientation = core::LookRotation({0, 0, -1}, {0, 1, 0});
  v.fov_y = M_PI / 2;
  v.aspect = 1;
  v.near_plane = 0.5;
  v.far_plane = 100;
  return MakeFrameParams(v, v.frustum(), kN, kN);
}

// A 2 x 2 quad at depth `z`, facing the eye, with a 4 x 4 texture whose texel (1, 2) is
// transparent; u runs right, v down the screen.
struct Scene {
  std::vector<uint8_t> rgba = std::vector<uint8_t>(4 * 4 * 4, 0);
  std::vector<DrawQuad> quads;
  QuadBatch batch;
  explicit Scene(double z) {
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i) {
        uint8_t* t = &rgba[size_t(j * 4 + i) * 4];
        t[0] = uint8_t(40 * i + 10);
        t[1] = uint8_t(40 * j + 20);
        t[2] = 99;
        t[3] = (i == 1 && j == 2) ? 0 : 255;
      }
    DrawQuad q;
    const float fz = float(z);
    q.corner = {core::Vec3f{-1, 1, fz}, core::Vec3f{1, 1, fz}, core::Vec3f{1, -1, fz},
                core::Vec3f{-1, -1, fz}};
    q.tex_min = {0, 0};
    q.tex_max = {4, 4};
    quads.push_back(q);
    batch.id = 7;
    batch.quads = quads;
    batch.atlas = {1, 4, 4, rgba};
  }
};

TEST(RenderQuads, WithoutGrowthTheVerticesAreTheStoredQuad) {
  Scene s(-2);
  const auto v = detail::QuadVertices(s.quads[0], {0.3, 0.2, 5}, 0);
  for (size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(v[k].p.x, double(s.quads[0].corner[k].x));
    EXPECT_EQ(v[k].p.y, double(s.quads[0].corner[k].y));
    EXPECT_EQ(v[k].p.z, double(s.quads[0].corner[k].z));
  }
  EXPECT_EQ(v[0].u, 0);
  EXPECT_EQ(v[0].v, 0);
  EXPECT_EQ(v[2].u, 4);
  EXPECT_EQ(v[2].v, 4);
}

TEST(RenderQuads, CrackHidingGrowsByGAndTiltsByAtMostG) {
  Scene s(-2);
  const double g = 0.05;
  // Face on: grown by g along both axes, no tilt; the texture coordinates by g / pitch.
  auto v = detail::QuadVertices(s.quads[0], {0, 0, 0}, g);
  EXPECT_NEAR(v[0].p.x, -1 - g, 1e-12);
  EXPECT_NEAR(v[0].p.y, 1 + g, 1e-12);
  EXPECT_NEAR(v[0].p.z, -2, 1e-12);
  EXPECT_NEAR(v[2].p.x, 1 + g, 1e-12);
  EXPECT_NEAR(v[2].p.y, -1 - g, 1e-12);
  EXPECT_NEAR(v[0].u, -g * 2, 1e-12);  // 4 texels over 2 units: pitch 0.5
  EXPECT_NEAR(v[2].v, 4 + g * 2, 1e-12);
  // Grazing: every vertex leaves the plane by at most g, the largest by exactly g sin(angle),
  // and the quad's normal turns towards the eye.
  const core::Vec3d eye{40, 0, -1.5};
  v = detail::QuadVertices(s.quads[0], eye, g);
  const core::Vec3d centre{0, 0, -2};
  const core::Vec3d e = core::Normalized(eye - centre);
  double worst = 0;
  for (const auto& q : v) worst = std::max(worst, std::fabs(q.p.z + 2));
  const double sin_a = std::sqrt(1 - e.z * e.z);
  EXPECT_LE(worst, g + 1e-12);
  EXPECT_NEAR(worst, g * sin_a, 1e-9);
  const core::Vec3d n2 = core::Normalized(core::Cross(v[1].p - v[0].p, v[3].p - v[0].p));
  EXPECT_GT(std::fabs(core::Dot(n2, e)), std::fabs(e.z));
}

TEST(RenderQuads, AFaceOnQuadCoversItsPixelsExceptTheCutOutTexel) {
  Scene s(-2);
  auto b = CreateCpuBackend({2});
  ASSERT_TRUE(b.ok());
  ASSERT_TRUE((*b)->Begin(Frame()).ok());
  ASSERT_TRUE((*b)->DrawQuads(s.batch).ok());
  auto fc = (*b)->End();
  ASSERT_TRUE(fc.ok());
  EXPECT_EQ(fc->quads, 1u);
  auto ids = (*b)->ReadIds();
  auto col = (*b)->ReadColor();
  auto dep = (*b)->ReadDepth();
  ASSERT_TRUE(ids.ok() && col.ok() && dep.ok());
  // x, y in [-1, 1] at depth 2 under a 90 degree frustum: NDC [-1/2, 1/2], pixels 16..47.
  for (int y = 0; y < kN; ++y)
    for (int x = 0; x < kN; ++x) {
      const bool inside = x >= 16 && x < 48 && y >= 16 && y < 48;
      const int i = (x - 16) / 8, j = (y - 16) / 8;
      const bool cut = inside && i == 1 && j == 2;
      SCOPED_TRACE(::testing::Message() << x << "," << y);
      if (!inside || cut) {
        EXPECT_EQ(ids->at(x, y), 0u);
        continue;
      }
      EXPECT_EQ(ids->at(x, y), 7u);
      EXPECT_NEAR(dep->data[size_t(y * kN + x)], 2.0, 1e-6);
      const uint8_t* c = col->at(x, y);
      EXPECT_EQ(c[0], 40 * i + 10);
      EXPECT_EQ(c[1], 40 * j + 20);
      EXPECT_EQ(c[3], 255);
    }
}

TEST(RenderQuads, TheNearerOfAPointAndAQuadWins) {
  for (double point_z : {-1.5, -3.0}) {
    Scene s(-2);
    std::vector<core::Vec3f> p = {{0.1f, 0.1f, float(point_z)}};
    std::vector<uint32_t> c = {0xFF0000FFu};
    DrawBatch pb;
    pb.id = 3;
    pb.local = p;
    pb.rgba8 = c;
    pb.count = 1;
    pb.point_size = 1;
    auto b = CreateCpuBackend({1});
    ASSERT_TRUE(b.ok());
    ASSERT_TRUE((*b)->Begin(Frame()).ok());
    ASSERT_TRUE((*b)->Draw(pb).ok());
    ASSERT_TRUE((*b)->DrawQuads(s.batch).ok());
    ASSERT_TRUE((*b)->End().ok());
    auto ids = (*b)->ReadIds();
    ASSERT_TRUE(ids.ok());
    size_t point_pixels = 0;
    for (uint32_t id : ids->ids) point_pixels += id == 3;
    EXPECT_EQ(point_pixels, point_z > -2 ? 1u : 0u) << point_z;
  }
}

TEST(RenderQuads, AQuadThroughTheNearPlaneIsClipped) {
  Scene s(-2);
  // Tilt the quad so that its top edge is behind the eye (z = +1) and its bottom in front.
  s.quads[0].corner[0].z = s.quads[0].corner[1].z = 1;
  auto b = CreateCpuBackend({2});
  ASSERT_TRUE(b.ok());
  ASSERT_TRUE((*b)->Begin(Frame()).ok());
  ASSERT_TRUE((*b)->DrawQuads(s.batch).ok());
  ASSERT_TRUE((*b)->End().ok());
  auto dep = (*b)->ReadDepth();
  ASSERT_TRUE(dep.ok());
  size_t drawn = 0;
  for (float d : dep->data)
    if (d > 0) {
      ++drawn;
      EXPECT_GE(d, 0.5f - 1e-6f);  // nothing nearer than the near plane
    }
  EXPECT_GT(drawn, 0u);
}

TEST(RenderQuads, MinifiedLookupsTakeAnOpaqueTexelOfTheBilinearBlock) {
  // 2 x 2 atlas, only texel (1, 1) opaque; the quad owns all four texels.
  std::vector<uint8_t> rgba(16, 0);
  rgba[12] = 9;
  rgba[15] = 255;
  const QuadAtlas a{1, 2, 2, rgba};
  // (0.9, 0.9): nearest is (0, 0), transparent; the bilinear block is (0..1, 0..1).
  EXPECT_EQ(detail::QuadTexel(a, 0.9, 0.9, 0, 1, 0, 1, false), nullptr);
  const uint8_t* t = detail::QuadTexel(a, 0.9, 0.9, 0, 1, 0, 1, true);
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t[0], 9);
  // (0.2, 0.2): the block is (-1..0, -1..0), clamped to (0, 0): nothing opaque.
  EXPECT_EQ(detail::QuadTexel(a, 0.2, 0.2, 0, 1, 0, 1, true), nullptr);
  // Clamped to the quad's own texels [0, 0] x [0, 1]: (1, 1) is not the quad's.
  EXPECT_EQ(detail::QuadTexel(a, 0.9, 0.9, 0, 0, 0, 1, true), nullptr);
  EXPECT_EQ(detail::QuadTexel(a, 1.5, 1.5, 0, 1, 0, 1, false)[0], 9);
}

TEST(RenderQuads, BadBatchesAreOneLineErrors) {
  Scene s(-2);
  auto b = CreateCpuBackend({1});
  ASSERT_TRUE(b.ok());
  ASSERT_TRUE((*b)->Begin(Frame()).ok());
  QuadBatch bad = s.batch;
  std::vector<DrawQuad> q = s.quads;
  q[0].tex_max[0] = 5;  // past the 4-texel atlas
  bad.quads = q;
  auto st = (*b)->DrawQuads(bad);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("quad batch 7"), std::string::npos) << st.error().message;
  bad = s.batch;
  bad.atlas.height = 5;  // the pixels do not match
  EXPECT_FALSE((*b)->DrawQuads(bad).ok());
  bad = s.batch;
  bad.id = 0;
  EXPECT_FALSE((*b)->DrawQuads(bad).ok());
  bad = s.batch;
  bad.grow = std::nan("");
  EXPECT_FALSE((*b)->DrawQuads(bad).ok());
  EXPECT_TRUE((*b)->End().ok());
}

}  // namespace
}  // namespace pw::render
