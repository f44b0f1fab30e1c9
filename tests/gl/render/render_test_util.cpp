#include "render_test_util.h"

#include <cstring>

namespace pw::render::test {

gfx::Context* SharedContext(std::string* why) {
  static std::unique_ptr<gfx::Context> ctx;
  static std::string error;
  static bool tried = false;
  if (!tried) {
    tried = true;
    gfx::ContextOptions o;
    o.backend = "egl";
    o.width = 256;
    o.height = 192;
    auto r = gfx::CreateContext(o);
    if (r.ok())
      ctx = std::move(r).value();
    else
      error = r.error().message;
  }
  if (!ctx && why) *why = error;
  return ctx.get();
}

DrawBatch Cloud::Batch(uint32_t id, size_t begin, size_t n) const {
  DrawBatch b;
  b.id = id;
  b.origin = origin;
  b.local = std::span<const core::Vec3f>(local).subspan(begin, n);
  if (!rgb16.empty()) b.rgb16 = std::span<const io::Rgb16>(rgb16).subspan(begin, n);
  if (!intensity.empty()) b.intensity = std::span<const float>(intensity).subspan(begin, n);
  if (!normal.empty()) b.normal = std::span<const core::Vec3f>(normal).subspan(begin, n);
  b.count = n;
  return b;
}

Cloud RandomCloud(size_t n, uint32_t seed, const core::Vec3d& eye) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), uz(-3.0f, -1.0f), u01(0.0f, 1.0f);
  std::uniform_int_distribution<int> c16(0, 65535);
  Cloud c;
  c.origin = eye + core::Vec3d{0.25, -0.125, -0.5};
  for (size_t i = 0; i < n; ++i) {
    // local = world - origin with world relative to the eye in [-1,1]^2 x [-3,-1]
    c.local.push_back({u(rng) - 0.25f, u(rng) + 0.125f, uz(rng) + 0.5f});
    c.rgb16.push_back({uint16_t(c16(rng)), uint16_t(c16(rng)), uint16_t(c16(rng))});
    c.intensity.push_back(u01(rng));
    core::Vec3d nn = core::Normalized(core::Vec3d{u(rng), u(rng), u(rng) + 1e-3});
    c.normal.push_back({float(nn.x), float(nn.y), float(nn.z)});
  }
  return c;
}

FrameParams TestFrame(const core::Vec3d& eye, int w, int h, const DrawSettings& s) {
  core::View v;
  v.position = eye;
  // n = 1, half-width 1.28, half-height 0.96: at z = -1 a point at x lands on xw = 100 x + 128.
  core::Frustum fr{-1.28, 1.28, -0.96, 0.96, 1.0, 100.0};
  return MakeFrameParams(v, fr, w, h, s);
}

Frame Render(Backend& b, const FrameParams& f, const Cloud& cloud, int batches, double spacing) {
  Frame out;
  EXPECT_TRUE(b.Begin(f).ok());
  size_t n = cloud.local.size();
  for (int k = 0; k < batches; ++k) {
    size_t lo = n * size_t(k) / size_t(batches), hi = n * size_t(k + 1) / size_t(batches);
    DrawBatch batch = cloud.Batch(uint32_t(k + 1), lo, hi - lo);
    if (spacing > 0) batch.spacing = spacing * (1 + k % 3);
    auto s = b.Draw(batch);
    EXPECT_TRUE(s.ok()) << s.error().message;
  }
  auto c = b.End();
  EXPECT_TRUE(c.ok()) << (c.ok() ? "" : c.error().message);
  auto col = b.ReadColor();
  auto ids = b.ReadIds();
  auto dep = b.ReadDepth();
  EXPECT_TRUE(col.ok() && ids.ok() && dep.ok());
  if (col.ok()) out.color = std::move(col).value();
  if (ids.ok()) out.ids = std::move(ids).value();
  if (dep.ok()) out.depth = std::move(dep).value();
  return out;
}

double ColorAgreement(const image::Image& a, const image::Image& b) {
  if (a.width != b.width || a.height != b.height || a.rgba.empty()) return 0;
  size_t same = 0, n = size_t(a.width) * size_t(a.height);
  for (size_t i = 0; i < n; ++i) same += std::memcmp(&a.rgba[i * 4], &b.rgba[i * 4], 4) == 0;
  return double(same) / double(n);
}

}  // namespace pw::render::test
