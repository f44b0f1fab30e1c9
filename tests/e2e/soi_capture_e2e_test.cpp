// End-to-end Sea of Images capture: the real pw-prep runs simulate on the shipped soi-office scenes
// (a prefix of the path, small images) and capture-refine on the noisy one; the capture folders
// are read back with soi::ReadCapture and checked against the in-process renderer and the ground
// truth; bad inputs give one-line errors and a non-zero exit.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include "acquisition/omni_capture.h"
#include "acquisition/scene.h"
#include "image/image.h"
#include "io/mesh.h"
#include "soi/capture.h"

namespace pw {
namespace {

namespace fs = std::filesystem;

std::string PwPrep() {
  if (const char* e = std::getenv("PW_PREP")) return e;
  return std::string(PW_BINARY_DIR) + "/bin/pw-prep";
}

std::string Quote(const fs::path& p) {
  std::string s(1, '\'');
  s += p.string();
  s += '\'';
  return s;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Ran {
  int rc = -1;
  std::string out, err;
};

Ran PwPrepRun(const fs::path& work, const std::string& args) {
  const fs::path so = work / "last.stdout", se = work / "last.stderr";
  const std::string cmd = PwPrep() + " " + args + " >" + Quote(so) + " 2>" + Quote(se);
  std::printf("$ pw-prep %s\n", args.c_str());
  int rc = std::system(cmd.c_str());
  Ran r;
  r.rc = WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
  r.out = Slurp(so);
  r.err = Slurp(se);
  std::printf("%s%s  -> exit %d\n", r.out.c_str(), r.err.c_str(), r.rc);
  return r;
}

fs::path Work() {
  fs::path w = fs::path(PW_BINARY_DIR) / "tests" / "e2e" / "soi-capture-work";
  fs::remove_all(w);
  fs::create_directories(w);
  return w;
}

std::string Scene(const char* name) {
  return Quote(fs::path(PW_SOURCE_DIR) / "config" / "scenes" / name);
}

TEST(SoiCaptureE2E, ExactCaptureMatchesTheRenderer) {
  const fs::path w = Work();
  Ran r = PwPrepRun(w, "simulate " + Scene("soi-office.toml") + " -o " + Quote(w / "exact") +
                           " --max-views 12 --size 64 --threads 2 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["capture"]["views"], 12);
  EXPECT_EQ(j["capture"]["width"], 64);
  EXPECT_GE(j["capture"]["area_m2"].get<double>(), 10.0);
  EXPECT_NEAR(j["capture"]["mean_nearest_m"].get<double>(), 0.05, 1e-9);  // one row: 5 cm steps
  auto cap = soi::ReadCapture((w / "exact" / "capture.json").string());
  ASSERT_TRUE(cap.ok()) << cap.error().message;
  ASSERT_EQ(cap->views.size(), 12u);
  auto scene = prep::sim::LoadScene(std::string(PW_SOURCE_DIR) + "/config/scenes/soi-office.toml");
  ASSERT_TRUE(scene.ok());
  for (size_t i = 0; i < cap->views.size(); ++i) {
    const auto& v = cap->views[i];
    EXPECT_EQ(v.position, v.true_position);
    EXPECT_EQ(v.heading, v.true_heading);
    EXPECT_GE(v.observations.size(), 3u);
    auto img = image::ReadImage(soi::ResolvePath((w / "exact" / "capture.json").string(), v.image));
    ASSERT_TRUE(img.ok()) << img.error().message;
    auto want = prep::sim::RenderOmni(*scene, cap->camera, v.true_position, v.true_heading, -1);
    EXPECT_EQ(img->rgba, want.image.rgba) << v.image;
  }
  auto mesh = io::ReadMesh(soi::ResolvePath((w / "exact" / "capture.json").string(), cap->proxy));
  ASSERT_TRUE(mesh.ok()) << mesh.error().message;
  EXPECT_EQ(mesh->faces.size(), j["capture"]["proxy_triangles"].get<size_t>());
  EXPECT_GT(mesh->faces.size(), 100u);
}

TEST(SoiCaptureE2E, NoisyCaptureRefinesTowardsTheTruth) {
  const fs::path w = Work();
  Ran r = PwPrepRun(w, "simulate " + Scene("soi-office-noisy.toml") + " -o " + Quote(w / "noisy") +
                           " --max-views 120 --threads 2 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  auto cap = soi::ReadCapture((w / "noisy" / "capture.json").string());
  ASSERT_TRUE(cap.ok()) << cap.error().message;
  ASSERT_EQ(cap->views.size(), 120u);
  size_t moved = 0;
  for (const auto& v : cap->views) moved += !(v.position == v.true_position);
  EXPECT_EQ(moved, 120u);  // pose noise on every stored pose
  // Refine into another folder: image and proxy names are rewritten relative to it.
  fs::create_directories(w / "refined");
  r = PwPrepRun(w, "capture-refine " + Quote(w / "noisy" / "capture.json") + " -o " +
                       Quote(w / "refined" / "capture.json") + " --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  std::printf("[ refine ] position %.4f -> %.4f m RMS, heading %.3f -> %.3f deg RMS\n",
              j["position_rms_before_m"].get<double>(), j["position_rms_after_m"].get<double>(),
              j["heading_rms_before_deg"].get<double>(), j["heading_rms_after_deg"].get<double>());
  EXPECT_EQ(j["refined"], 120);
  EXPECT_LT(j["position_rms_after_m"].get<double>(),
            0.5 * j["position_rms_before_m"].get<double>());
  EXPECT_LT(j["heading_rms_after_deg"].get<double>(),
            0.5 * j["heading_rms_before_deg"].get<double>());
  auto ref = soi::ReadCapture((w / "refined" / "capture.json").string());
  ASSERT_TRUE(ref.ok()) << ref.error().message;
  ASSERT_EQ(ref->views.size(), 120u);
  EXPECT_TRUE(
      fs::exists(soi::ResolvePath((w / "refined" / "capture.json").string(), ref->views[7].image)));
  EXPECT_TRUE(fs::exists(soi::ResolvePath((w / "refined" / "capture.json").string(), ref->proxy)));
  EXPECT_EQ(ref->views[7].true_position, cap->views[7].true_position);
}

TEST(SoiCaptureE2E, BadInputsAreOneLineErrors) {
  const fs::path w = Work();
  // A truncated capture file.
  Ran r = PwPrepRun(w, "simulate " + Scene("soi-office.toml") + " -o " + Quote(w / "c") +
                           " --max-views 2 --size 16");
  ASSERT_EQ(r.rc, 0) << r.err;
  std::string text = Slurp(w / "c" / "capture.json");
  { std::ofstream(w / "c" / "cut.json") << text.substr(0, text.size() / 2); }
  r = PwPrepRun(
      w, "capture-refine " + Quote(w / "c" / "cut.json") + " -o " + Quote(w / "c" / "o.json"));
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("cut.json"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
  EXPECT_FALSE(fs::exists(w / "c" / "o.json"));
  // A scene with a bad capture key.
  {
    std::ofstream(w / "bad.toml") << "[omni_capture]\narea_min = [0, 0]\narea_max = [1, 1]\n"
                                     "step = -2\n";
  }
  r = PwPrepRun(w, "simulate " + Quote(w / "bad.toml") + " -o " + Quote(w / "b"));
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("bad.toml: [omni_capture]"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
  // Capture options on a scene without a capture.
  r = PwPrepRun(w, "simulate " + Scene("office.toml") + " -o " + Quote(w / "o") + " --max-views 3");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("[omni_capture]"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace pw
