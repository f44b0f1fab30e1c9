// Shared helpers of the render tests: one EGL context per process, scenes and image compares.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/camera.h"
#include "gfx/context.h"
#include "render/backend.h"
#include "require.h"

namespace pw::render::test {

// The process's EGL context (created on first use); nullptr with the reason when unavailable.
gfx::Context* SharedContext(std::string* why);

// Creates a backend; without a context GL backends skip the test, or fail it where a context is
// required (require.h).
#define PW_MAKE_BACKEND(var, name)                                         \
  std::unique_ptr<::pw::render::Backend> var;                              \
  {                                                                        \
    std::string why_;                                                      \
    ::pw::gfx::Context* ctx_ = nullptr;                                    \
    if (std::string(name) != "cpu") {                                      \
      ctx_ = ::pw::render::test::SharedContext(&why_);                     \
      if (!ctx_) PW_SKIP_UNLESS_REQUIRED("GL", "no GL context: " << why_); \
    }                                                                      \
    auto r_ = ::pw::render::CreateBackend(name, ctx_);                     \
    ASSERT_TRUE(r_.ok()) << r_.error().message;                            \
    var = std::move(r_).value();                                           \
  }

// Points with their attributes, owned, drawable as batches of `per_batch` points.
struct Cloud {
  core::Vec3d origin;
  std::vector<core::Vec3f> local;
  std::vector<io::Rgb16> rgb16;
  std::vector<float> intensity;
  std::vector<core::Vec3f> normal;
  DrawBatch Batch(uint32_t id, size_t begin, size_t n) const;
};

// n random points in the box [-1,1]^2 x [-3,-1] in front of an eye at `eye` looking down -z.
Cloud RandomCloud(size_t n, uint32_t seed, const core::Vec3d& eye);

// The camera of the tests: at `eye`, identity orientation (looking down -z), 256x192.
FrameParams TestFrame(const core::Vec3d& eye, int w = 256, int h = 192, const DrawSettings& s = {});

struct Frame {
  image::Image color;
  IdImage ids;
  image::FloatImage depth;
};
// Draws the batches of `cloud` (split into `batches` ids 1..batches) and reads everything back;
// with `spacing` > 0, batch k (from 0) has adaptive splats of spacing * (1 + k % 3).
Frame Render(Backend& b, const FrameParams& f, const Cloud& cloud, int batches, double spacing = 0);

// Fraction of pixels whose RGBA bytes are equal.
double ColorAgreement(const image::Image& a, const image::Image& b);

// Test names of backend-parameterised suites: "gl-points" -> "gl_points".
inline std::string BackendTestName(const ::testing::TestParamInfo<const char*>& info) {
  std::string n = info.param;
  for (char& ch : n)
    if (ch == '-') ch = '_';
  return n;
}

}  // namespace pw::render::test
