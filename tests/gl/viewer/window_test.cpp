// The interactive walkthrough (pw-server --standalone --window): opens a GLFW window, renders a
// few frames through the cpu backend's Display, and records the flown path. Needs a display
// (CTest runs it under xvfb-run); skips without one.
#include <gtest/gtest.h>

#include <filesystem>

#include "gfx/context.h"
#include "require.h"
#include "scene.h"
#include "server/standalone.h"
#include "viewer/camera_path.h"

namespace pw::viewer {
namespace {

TEST(ViewerWindow, WalkthroughRendersAndRecords) {
  if (!gfx::WindowSystemAvailable())
    PW_SKIP_UNLESS_REQUIRED("DISPLAY", "no DISPLAY: the walkthrough needs a window system");
  std::string dir = test::TempDir("window");
  ASSERT_TRUE(test::BuildScene(dir + "/model", test::IndoorScene(50000)).ok());
  server::StandaloneOptions o;
  o.model = dir + "/model";
  o.window = true;
  o.window_frames = 5;
  o.record = dir + "/flown.path";
  o.render.width = 320;
  o.render.height = 240;
  o.cache_mb = 32;
  ASSERT_EQ(server::RunStandalone(o), 0);
  auto p = ReadCameraPath(o.record);
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_GE(p->keys.size(), 2u);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pw::viewer
