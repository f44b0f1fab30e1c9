// The graphics contexts: EGL offscreen (surfaceless, device platform, fallback) and GLFW windows
// (this binary is run under xvfb-run when it exists; without a display the window cases skip).
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "gfx/context.h"
#include "render/backend.h"
#include "require.h"

namespace pw::gfx {
namespace {

TEST(EglContext, SurfacelessGivesGl45Core) {
  ContextOptions o;
  o.backend = "egl";
  auto c = CreateContext(o);
  if (!c.ok()) PW_SKIP_UNLESS_REQUIRED("GL", "no EGL context here: " << c.error().message);
  EXPECT_FALSE((*c)->has_window());
  EXPECT_EQ((*c)->info().backend, "egl");
  EXPECT_FALSE((*c)->info().gl_version.empty());
  EXPECT_EQ((*c)->width(), 1024);
  EXPECT_NE((*c)->GetProcAddress("glDispatchCompute"), nullptr);
  EXPECT_TRUE((*c)->Present().ok());
  EXPECT_TRUE((*c)->PollEvents().empty());
  EXPECT_FALSE((*c)->ShouldClose());
}

TEST(EglContext, DeviceIndexPicksADeviceOrFallsBackWithAReason) {
  int n = CountEglDevices();
  ContextOptions o;
  o.device = 0;
  auto c = CreateEglContext(o);
  if (!c.ok()) PW_SKIP_UNLESS_REQUIRED("GL", "no EGL context here: " << c.error().message);
  if (n > 0) {
    EXPECT_EQ((*c)->info().platform, "device 0");
    EXPECT_TRUE((*c)->info().notes.empty()) << (*c)->info().notes;
  }
  o.device = n + 5;
  auto f = CreateEglContext(o);
  ASSERT_TRUE(f.ok()) << f.error().message;
  EXPECT_NE((*f)->info().notes.find("device " + std::to_string(n + 5)), std::string::npos)
      << (*f)->info().notes;
  EXPECT_NE((*f)->info().notes.find("using"), std::string::npos);
}

TEST(EglContext, TwoContextsCoexist) {
  auto a = CreateEglContext({});
  if (!a.ok()) PW_SKIP_UNLESS_REQUIRED("GL", a.error().message);
  auto b = CreateEglContext({});
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_TRUE((*a)->MakeCurrent().ok());
  b->reset();
  EXPECT_TRUE((*a)->MakeCurrent().ok());
}

TEST(Context, RejectsUnknownBackendsAndBadSizes) {
  ContextOptions o;
  o.backend = "wgl";
  auto c = CreateContext(o);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().message.find("wgl"), std::string::npos);
  o.backend = "egl";
  o.width = 0;
  EXPECT_FALSE(CreateContext(o).ok());
}

TEST(GlfwContext, WindowShowsTheRenderedFrame) {
  if (!WindowSystemAvailable()) {
    ContextOptions o;
    o.backend = "glfw";
    auto c = CreateContext(o);
    ASSERT_FALSE(c.ok());
    EXPECT_NE(c.error().message.find("DISPLAY"), std::string::npos) << c.error().message;
    PW_SKIP_UNLESS_REQUIRED("DISPLAY",
                            "no DISPLAY (the test runs under xvfb-run where it is installed)");
  }
  ContextOptions o;
  o.backend = "glfw";
  o.width = 160;
  o.height = 120;
  o.visible = true;
  auto c = CreateContext(o);
  ASSERT_TRUE(c.ok()) << c.error().message;
  Context& ctx = **c;
  EXPECT_TRUE(ctx.has_window());
  EXPECT_EQ(ctx.width(), 160);
  EXPECT_EQ(ctx.height(), 120);
  for (const char* name : {"cpu", "gl-points", "gl-compute"}) {
    auto b = render::CreateBackend(name, &ctx);
    ASSERT_TRUE(b.ok()) << b.error().message;
    render::DrawSettings s;
    s.background = {40, 80, 120, 255};
    core::View v;
    render::FrameParams f = render::MakeFrameParams(v, {-1, 1, -0.75, 0.75, 1, 10}, 160, 120, s);
    std::vector<core::Vec3f> p = {{0, 0, -2}};
    std::vector<uint32_t> col = {0xFF0000FFu};
    ASSERT_TRUE((*b)->Begin(f).ok());
    ASSERT_TRUE((*b)->Draw({.id = 1, .local = p, .rgba8 = col, .count = 1, .point_size = 9}).ok());
    ASSERT_TRUE((*b)->End().ok());
    auto shown = (*b)->Display(ctx);
    ASSERT_TRUE(shown.ok()) << shown.error().message;
    auto img = render::ReadWindow(ctx);
    ASSERT_TRUE(img.ok()) << img.error().message;
    ASSERT_EQ(img->width, 160);
    EXPECT_EQ(img->at(80, 60)[0], 255) << name;  // the splat at the centre
    EXPECT_EQ(img->at(80, 60)[2], 0) << name;
    EXPECT_EQ(img->at(5, 5)[0], 40) << name;  // background
    EXPECT_EQ(img->at(5, 5)[2], 120) << name;
    EXPECT_TRUE(ctx.Present().ok());
    ctx.PollEvents();
    EXPECT_FALSE(ctx.ShouldClose());
  }
}

TEST(GlfwContext, FullscreenOnAMonitorThatDoesNotExistFails) {
  if (!WindowSystemAvailable()) PW_SKIP_UNLESS_REQUIRED("DISPLAY", "no DISPLAY");
  ContextOptions o;
  o.backend = "glfw";
  o.fullscreen = true;
  o.monitor = 7;
  auto c = CreateContext(o);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().message.find("monitor 7"), std::string::npos) << c.error().message;
  o.monitor = 0;
  auto f = CreateContext(o);
  ASSERT_TRUE(f.ok()) << f.error().message;
  EXPECT_GT((*f)->width(), 0);
  EXPECT_NE((*f)->info().platform.find("fullscreen on monitor 0"), std::string::npos);
}

}  // namespace
}  // namespace pw::gfx
