// The Potree export opened in a real browser: a model of an asymmetric shape (a flat "F" and a
// ball) is built with the real pw-prep, exported with export-potree, loaded by potree-core and
// three (npm) in headless Chromium (tests/interop/potree_browser.mjs), and the browser's picture
// is compared with pw-server's cpu render from the same camera: the foreground masks overlap by
// at least 90% (intersection over union), and by much less when one picture is mirrored (the
// comparison can tell a wrong camera or axis order). Label: interop. Needs node, npm (once, for
// the packages) and chromium; missing ones skip, or fail under PW_REQUIRE_TOOLS=1.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "core/camera.h"
#include "core/format.h"
#include "image/image.h"
#include "io/writer.h"
#include "require.h"
#include "tools.h"

namespace pw::interop {
namespace {

namespace fs = std::filesystem;

using test::HaveTool;
using test::Slurp;

// A flat "F" (1 cm grid in the plane y = 0) and a ball of radius 0.6 m beside its foot.
io::PointChunk Shape() {
  io::PointChunk c;
  c.attributes = io::kColor;
  auto rect = [&](double x0, double x1, double z0, double z1) {
    for (int i = 0; x0 + i * 0.01 < x1; ++i)
      for (int k = 0; z0 + k * 0.01 < z1; ++k) {
        c.position.push_back({x0 + i * 0.01, 0.0, z0 + k * 0.01});
        c.color.push_back({220 * 257, 60 * 257, 40 * 257});
      }
  };
  rect(0, 0.4, 0, 3);
  rect(0.4, 2, 2.6, 3);
  rect(0.4, 1.4, 1.4, 1.8);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1), t(0, 2 * M_PI);
  for (int i = 0; i < 40000; ++i) {
    const double z = u(rng), a = t(rng), r = std::sqrt(1 - z * z);
    c.position.push_back({2.2 + 0.6 * r * std::cos(a), 0.5 + 0.6 * r * std::sin(a), 0.6 + 0.6 * z});
    c.color.push_back({60 * 257, 180 * 257, 220 * 257});
  }
  return c;
}

std::vector<bool> Mask(const image::Image& img) {
  std::vector<bool> m(size_t(img.width) * size_t(img.height));
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const uint8_t* p = img.at(x, y);
      m[size_t(y) * size_t(img.width) + size_t(x)] = std::max({p[0], p[1], p[2]}) > 40;
    }
  return m;
}

double Overlap(const std::vector<bool>& a, const std::vector<bool>& b) {
  size_t both = 0, any = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    both += a[i] && b[i];
    any += a[i] || b[i];
  }
  return any ? double(both) / double(any) : 0;
}

TEST(PotreeBrowser, ExportDrawnByPotreeCoreMatchesOurRender) {
  const char* chromium_env = std::getenv("PW_CHROMIUM");
  const std::string chromium = chromium_env && *chromium_env ? chromium_env : "chromium";
  for (const std::string& tool : {std::string("node"), chromium})
    if (!HaveTool(tool)) PW_SKIP_UNLESS_REQUIRED("TOOLS", tool << " not found (deploy/setup.sh)");
  const std::string modules = test::NpmModules();
  if (!test::HaveNpmPackages({"potree-core"})) {
    if (!HaveTool("npm")) PW_SKIP_UNLESS_REQUIRED("TOOLS", "npm not found (deploy/setup.sh)");
    ASSERT_EQ(test::InstallNpmPackages(), 0) << "tests/interop/npm_install.sh " << modules;
  }

  const std::string dir =
      (fs::temp_directory_path() / ("pw-potree-browser-" + std::to_string(::getpid()))).string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = std::string(PW_BINARY_DIR) + "/bin/";
  const std::string err = dir + "/err.txt";
  auto run = [&](const std::string& cmd) { return std::system((cmd + " 2> " + err).c_str()); };

  io::WriterOptions wo;
  wo.attributes = io::kColor;
  {
    auto w = io::CreatePointWriter(dir + "/shape.ply", wo);
    ASSERT_TRUE(w.ok()) << w.error().message;
    ASSERT_TRUE((*w)->Write(Shape()).ok());
    ASSERT_TRUE((*w)->Close().ok());
  }
  ASSERT_EQ(run(bin + "pw-prep oct-gen " + dir + "/shape.ply -o " + dir +
                "/model --capacity 2000 > /dev/null"),
            0)
      << Slurp(err);
  ASSERT_EQ(run(bin + "pw-prep export-potree " + dir + "/model -o " + dir +
                "/potree --hierarchy-step 2 --json > " + dir + "/export.json"),
            0)
      << Slurp(err);
  const auto ex = nlohmann::json::parse(Slurp(dir + "/export.json"));
  EXPECT_GT(ex["hierarchy_chunks"].get<int>(), 1);  // Potree's loader resolves proxies

  // One camera for both renderers: obliquely in front of the shape, looking at it.
  const core::Vec3d eye{4.5, -5, 2.8}, target{1.1, 0.5, 1.5};
  const core::Quat q = core::LookRotation(target - eye, {0, 0, 1});
  // Numbers as core's formatter writes them (shortest text that reads back to the same value).
  auto join = [](std::initializer_list<double> values, char sep) {
    std::string s;
    for (double v : values) {
      if (!s.empty()) s += sep;
      core::AppendNumber(s, v);
    }
    return s;
  };
  std::string key = "0 ";
  key += join({eye.x, eye.y, eye.z, q.w, q.x, q.y, q.z}, ' ');
  key += " 50";
  { std::ofstream(dir + "/view.path") << "pwpath 1\n" << key << "\n"; }
  ASSERT_EQ(run(bin + "pw-server --standalone --model " + dir + "/model --path " + dir +
                "/view.path --out " + dir + "/ours --visibility frustum --complete --point-size 3" +
                " --width 640 --height 480 --color rgb > /dev/null"),
            0)
      << Slurp(err);
  std::string cam = " --eye ";
  cam += join({eye.x, eye.y, eye.z}, ',');
  cam += " --quat ";
  cam += join({q.w, q.x, q.y, q.z}, ',');
  cam += " --fov 50";
  ASSERT_EQ(run("node " + std::string(PW_SOURCE_DIR) + "/tests/interop/potree_browser.mjs" +
                " --cloud " + dir + "/potree --modules " + modules + "/node_modules --out " + dir +
                "/browser.png --json " + dir + "/browser.json --chromium " + chromium + cam +
                " --width 640 --height 480 --size 3 --timeout 240 > /dev/null"),
            0)
      << Slurp(err);
  const auto br = nlohmann::json::parse(Slurp(dir + "/browser.json"));
  std::printf("potree-core: %d points in %d nodes visible (%s)\n", br["visible_points"].get<int>(),
              br["visible_nodes"].get<int>(), br["gl_renderer"].get<std::string>().c_str());
  EXPECT_GT(br["visible_points"].get<int>(), 0);

  auto ours = image::ReadImage(dir + "/ours/frame_00000.png");
  ASSERT_TRUE(ours.ok()) << ours.error().message;
  auto theirs = image::ReadImage(dir + "/browser.png");
  ASSERT_TRUE(theirs.ok()) << theirs.error().message;
  ASSERT_EQ(theirs->width, 640);
  ASSERT_EQ(theirs->height, 480);
  const auto a = Mask(*ours), b = Mask(*theirs);
  size_t fa = 0, fb = 0;
  for (size_t i = 0; i < a.size(); ++i) fa += a[i], fb += b[i];
  // The shape covers a real part of the picture, not nothing and not everything.
  EXPECT_GT(double(fa) / double(a.size()), 0.05);
  EXPECT_LT(double(fa) / double(a.size()), 0.5);
  const double overlap = Overlap(a, b);
  image::Image mirrored = *theirs;
  for (int y = 0; y < mirrored.height; ++y)
    for (int x = 0; x < mirrored.width; ++x)
      std::copy_n(theirs->at(mirrored.width - 1 - x, y), 4, mirrored.at(x, y));
  const double mirrored_overlap = Overlap(a, Mask(mirrored));
  std::printf("foreground: ours %zu px, browser %zu px, overlap %.4f (mirrored %.4f)\n", fa, fb,
              overlap, mirrored_overlap);
  EXPECT_GE(overlap, 0.90);
  EXPECT_LT(mirrored_overlap, 0.6);
  // Colours: the browser draws the exported RGB (the "F" red, the ball blue; flat colours with
  // no lighting), not white. A foreground pixel counts when it is within 12 of one of the two.
  auto near = [](const uint8_t* p, int r, int g, int bl) {
    return std::abs(p[0] - r) <= 12 && std::abs(p[1] - g) <= 12 && std::abs(p[2] - bl) <= 12;
  };
  size_t red = 0, blue = 0;
  for (int y = 0; y < theirs->height; ++y)
    for (int x = 0; x < theirs->width; ++x) {
      const uint8_t* p = theirs->at(x, y);
      red += near(p, 220, 60, 40);
      blue += near(p, 60, 180, 220);
    }
  std::printf("browser colours: %zu red px, %zu blue px of %zu foreground\n", red, blue, fb);
  EXPECT_GE(double(red + blue), 0.9 * double(fb));
  EXPECT_GT(red, fb / 10);
  EXPECT_GT(blue, fb / 10);
  if (!HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace pw::interop
