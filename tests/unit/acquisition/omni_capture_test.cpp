// Simulated omnidirectional capture ([omni_capture], paper 002): scene parsing and its errors,
// the zig-zag path, exact images and poses without effects (against an analytic room), each
// effect alone, thread-count independence, the proxy mesh and its error, and the fiducial pose
// refinement against the ground truth.
#include "acquisition/omni_capture.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <unistd.h>

#include "acquisition/capture_refine.h"
#include "acquisition/rng.h"
#include "acquisition_test_util.h"
#include "image/image.h"
#include "io/mesh.h"
#include "soi/capture.h"

namespace pw::prep {
namespace {

using core::Vec3d;
namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

// A 4 x 3 x 2.5 m room of solid walls, one colour per face, and a capture section.
std::string Room(const std::string& omni, const std::string& extra = "") {
  return R"([scene]
seed = 9
[[object]]
name = "floor"
type = "plane"
origin = [0, 0, 0]
u = [4, 0, 0]
v = [0, 3, 0]
color = [200, 40, 40]
[[object]]
name = "ceiling"
type = "plane"
origin = [0, 0, 2.5]
u = [4, 0, 0]
v = [0, 3, 0]
color = [40, 200, 40]
[[object]]
name = "west"
type = "plane"
origin = [0, 0, 0]
u = [0, 3, 0]
v = [0, 0, 2.5]
color = [40, 40, 200]
[[object]]
name = "east"
type = "plane"
origin = [4, 0, 0]
u = [0, 3, 0]
v = [0, 0, 2.5]
color = [200, 200, 40]
[[object]]
name = "south"
type = "plane"
origin = [0, 0, 0]
u = [4, 0, 0]
v = [0, 0, 2.5]
color = [40, 200, 200]
[[object]]
name = "north"
type = "plane"
origin = [0, 3, 0]
u = [4, 0, 0]
v = [0, 0, 2.5]
color = [200, 40, 200]
[omni_capture]
)" + omni +
         "\n" + extra;
}

const std::string kOmni =
    "model = \"catadioptric\"\nwidth = 48\nheight = 48\narea_min = [1.5, 1.0]\n"
    "area_max = [2.5, 2.0]\nstep = 0.25\nrow_spacing = 0.5\neye_height = 1.5\n";

const std::string kFiducials =
    "[[fiducial]]\nid = 1\nposition = [0, 1.5, 2.0]\n"
    "[[fiducial]]\nid = 2\nposition = [4, 0.5, 2.2]\n"
    "[[fiducial]]\nid = 3\nposition = [2, 3, 1.9]\n"
    "[[fiducial]]\nid = 4\nposition = [1, 0, 2.1]\n"
    "[[fiducial]]\nid = 5\nposition = [3, 2, 2.5]\n";

// The analytic colours of the room above along a ray from p (inside): the nearest wall plane,
// or the walls tied within 1e-9 m where the ray meets an edge or corner of the room.
std::vector<sim::Rgb8> RoomColours(const Vec3d& p, const Vec3d& d) {
  struct Wall {
    int axis;
    double at;
    sim::Rgb8 c;
  } walls[] = {{2, 0, {200, 40, 40}},  {2, 2.5, {40, 200, 40}}, {0, 0, {40, 40, 200}},
               {0, 4, {200, 200, 40}}, {1, 0, {40, 200, 200}},  {1, 3, {200, 40, 200}}};
  double best = std::numeric_limits<double>::infinity();
  for (const auto& w : walls)
    if (d[w.axis] != 0) {
      double t = (w.at - p[w.axis]) / d[w.axis];
      if (t > 0) best = std::min(best, t);
    }
  std::vector<sim::Rgb8> out;
  for (const auto& w : walls)
    if (d[w.axis] != 0) {
      double t = (w.at - p[w.axis]) / d[w.axis];
      if (t > 0 && t <= best + 1e-9) out.push_back(w.c);
    }
  return out;
}

void ExpectOmniError(const std::string& text, const std::string& needle) {
  auto s = sim::ParseScene(text, "bad.toml", std::string(PW_SOURCE_DIR) + "/config/scenes");
  ASSERT_FALSE(s.ok()) << "accepted:\n" << text;
  EXPECT_NE(s.error().message.find(needle), std::string::npos) << s.error().message;
  EXPECT_EQ(s.error().message.rfind("bad.toml", 0), 0u) << s.error().message;
  EXPECT_EQ(s.error().message.find('\n'), std::string::npos) << s.error().message;
}

std::string TempDir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("pw-omni-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}

TEST(OmniScene, ParsesTheCaptureSection) {
  sim::Scene s = test::SceneFromText(Room(kOmni, kFiducials));
  ASSERT_TRUE(s.has_omni);
  EXPECT_EQ(s.omni.camera.model, soi::OmniModel::kCatadioptric);
  EXPECT_EQ(s.omni.camera.width, 48);
  EXPECT_DOUBLE_EQ(s.omni.camera.max_zenith, 100.0 * kPi / 180);  // the default
  EXPECT_DOUBLE_EQ(s.omni.area_min[0], 1.5);
  EXPECT_DOUBLE_EQ(s.omni.area_max[1], 2.0);
  EXPECT_DOUBLE_EQ(s.omni.step, 0.25);
  EXPECT_DOUBLE_EQ(s.omni.row_spacing, 0.5);
  EXPECT_DOUBLE_EQ(s.omni.eye_height, 1.5);
  ASSERT_EQ(s.fiducials.size(), 5u);
  EXPECT_EQ(s.fiducials[2].id, 3);
  EXPECT_DOUBLE_EQ(s.fiducials[2].position.z, 1.9);
  EXPECT_TRUE(s.effects.empty());
  // A scene without the section has none.
  EXPECT_FALSE(
      test::SceneFromText("[[object]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n")
          .has_omni);
}

TEST(OmniScene, ErrorsNameTheProblem) {
  const std::string area = "area_min = [0, 0]\narea_max = [1, 1]\n";
  ExpectOmniError(Room(area + "model = \"fisheye\"\n"), "unknown camera model 'fisheye'");
  ExpectOmniError(Room("area_min = [0, 0]\n"), "missing required key 'area_max'");
  ExpectOmniError(Room("area_min = [1, 0]\narea_max = [0, 1]\n"), "'area_max': must be >=");
  ExpectOmniError(Room(area + "step = 0\n"), "'step'");
  ExpectOmniError(Room(area + "row_spacing = -1\n"), "row_spacing and step");
  ExpectOmniError(Room(area + "width = 1\n"), "image size");
  ExpectOmniError(Room(area + "model = \"equirectangular\"\nmax_zenith_deg = 90\n"),
                  "only the catadioptric model");
  ExpectOmniError(Room(area + "max_zenith_deg = 200\n"), "[omni_capture]");
  ExpectOmniError(Room(area + "colour = 3\n"), "'colour': unknown key");
  ExpectOmniError(
      Room("area_min = [0, 0]\narea_max = [100, 100]\nstep = 0.01\nrow_spacing = 0.01\n"),
      "more than 1e6 viewpoints");
  ExpectOmniError("[[effect]]\ntype = \"pose_noise\"\nsigma_x = 0.1\n",
                  "(pose_noise): needs an [omni_capture] section");
  ExpectOmniError(Room(area, "[[effect]]\ntype = \"fiducial_noise\"\nsigma = 1\n"),
                  "lists no [[fiducial]]");
  ExpectOmniError(Room(area, "[[effect]]\ntype = \"fiducial_noise\"\n"),
                  "missing required key 'sigma'");
  ExpectOmniError(Room(area, "[[effect]]\ntype = \"sensor_noise\"\nsigma = [1, 2]\n"), "'sigma'");
  ExpectOmniError(Room(area, "[[effect]]\ntype = \"sensor_noise\"\nsigma = -1\n"), "'sigma'");
  ExpectOmniError(Room(area, "[[effect]]\ntype = \"exposure\"\ngain_min = 1.5\ngain_max = 1.2\n"),
                  "gain_min <= gain_max");
  ExpectOmniError(Room(area, "[[effect]]\ntype = \"pose_noise\"\nsigma_heading_deg = -2\n"),
                  "must be >= 0");
  ExpectOmniError(Room(area, "[[effect]]\ntype = \"proxy_error\"\n"), "'offset'");
  ExpectOmniError(
      Room(area, "[[effect]]\ntype = \"sensor_noise\"\nsigma = 2\nobjects = [\"floor\"]\n"),
      "no objects, stations or cameras filter");
  ExpectOmniError(Room(area,
                       "[[fiducial]]\nid = 1\nposition = [0, 0, 0]\n"
                       "[[fiducial]]\nid = 1\nposition = [1, 0, 0]\n"),
                  "fiducial id 1 used twice");
  ExpectOmniError(Room(area, "[[fiducial]]\nposition = [0, 0, 0]\n"), "missing required key 'id'");
  ExpectOmniError(Room(area, "[[fiducial]]\nid = 1\nposition = [0, 0]\n"), "'position'");
  ExpectOmniError("omni_capture = 3\n", "'omni_capture' must be a table");
}

TEST(OmniPath, ZigZagRowsInPathOrder) {
  sim::OmniCaptureSpec spec;
  spec.area_min[0] = 1;
  spec.area_min[1] = 2;
  spec.area_max[0] = 1.1;
  spec.area_max[1] = 2.05;
  spec.step = 0.05;
  spec.row_spacing = 0.05;
  spec.eye_height = 1.7;
  spec.heading_deg = 90;
  auto p = sim::CapturePath(spec);
  ASSERT_EQ(p.size(), 6u);  // 2 rows of 3 (the last point of each range lies on the boundary)
  const double want[6][2] = {{1, 2}, {1.05, 2}, {1.1, 2}, {1.1, 2.05}, {1.05, 2.05}, {1, 2.05}};
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_NEAR(p[i].position.x, want[i][0], 1e-12) << i;
    EXPECT_NEAR(p[i].position.y, want[i][1], 1e-12) << i;
    EXPECT_EQ(p[i].position.z, 1.7);
    EXPECT_DOUBLE_EQ(p[i].heading, kPi / 2);
    EXPECT_EQ(p[i].row, int(i / 3));
  }
  // A spacing that does not divide the area stops inside it; a zero-width area is one column.
  spec.area_max[0] = 1.12;
  EXPECT_EQ(sim::CapturePath(spec).size(), 6u);
  spec.area_max[0] = 1;
  spec.area_max[1] = 2.2;
  auto col = sim::CapturePath(spec);
  ASSERT_EQ(col.size(), 5u);
  for (const auto& q : col) EXPECT_EQ(q.position.x, 1);
  spec.area_max[1] = 2;
  EXPECT_EQ(sim::CapturePath(spec).size(), 1u);  // a point
}

TEST(OmniPath, MeanNearestDistance) {
  EXPECT_EQ(sim::MeanNearestDistance({}), 0);
  EXPECT_EQ(sim::MeanNearestDistance({{1, 2, 3}}), 0);
  EXPECT_DOUBLE_EQ(sim::MeanNearestDistance({{0, 0, 0}, {3, 4, 9}}), 5);  // horizontal only
  EXPECT_EQ(sim::MeanNearestDistance({{1, 1, 0}, {1, 1, 0}, {5, 5, 0}}),
            (0 + 0 + std::hypot(4, 4)) / 3);
  // A grid of 5 cm steps and 9 cm rows: every view's nearest neighbour is 5 cm away.
  sim::OmniCaptureSpec spec;
  spec.area_max[0] = 1;
  spec.area_max[1] = 0.9;
  spec.step = 0.05;
  spec.row_spacing = 0.09;
  std::vector<Vec3d> pos;
  for (const auto& q : sim::CapturePath(spec)) pos.push_back(q.position);
  ASSERT_EQ(pos.size(), 21u * 11u);
  EXPECT_NEAR(sim::MeanNearestDistance(pos), 0.05, 1e-12);
  // Brute force on an irregular set.
  std::vector<Vec3d> irr;
  sim::Rng rng(3);
  for (int i = 0; i < 300; ++i) irr.push_back({rng.Uniform() * 2, rng.Uniform(), 0});
  double sum = 0;
  for (size_t i = 0; i < irr.size(); ++i) {
    double b = 1e300;
    for (size_t j = 0; j < irr.size(); ++j)
      if (j != i) b = std::min(b, std::hypot(irr[i].x - irr[j].x, irr[i].y - irr[j].y));
    sum += b;
  }
  EXPECT_NEAR(sim::MeanNearestDistance(irr), sum / 300, 1e-15);
}

TEST(OmniCapture, WithoutEffectsImagesAndPosesAreExact) {
  for (const char* model : {"catadioptric", "equirectangular"}) {
    std::string omni = kOmni;
    omni.replace(omni.find("catadioptric"), 12, model);
    sim::Scene s = test::SceneFromText(Room(omni, kFiducials));
    const std::string dir = TempDir(std::string("exact-") + model);
    sim::CaptureOptions o;
    o.threads = 2;
    auto st = sim::SimulateCapture(s, dir, o);
    ASSERT_TRUE(st.ok()) << st.error().message;
    EXPECT_EQ(st->views, 15u);  // 5 per row, 3 rows
    auto cap = soi::ReadCapture(dir + "/capture.json");
    ASSERT_TRUE(cap.ok()) << cap.error().message;
    ASSERT_EQ(cap->views.size(), 15u);
    EXPECT_EQ(cap->camera.model, s.omni.camera.model);
    EXPECT_EQ(cap->proxy, "proxy.ply");
    size_t checked = 0, outside = 0, ties = 0;
    for (size_t i = 0; i < cap->views.size(); ++i) {
      const auto& v = cap->views[i];
      ASSERT_TRUE(v.has_truth);
      EXPECT_EQ(v.position, v.true_position);
      EXPECT_EQ(v.heading, v.true_heading);
      auto img = image::ReadImage(soi::ResolvePath(dir + "/capture.json", v.image));
      ASSERT_TRUE(img.ok()) << img.error().message;
      ASSERT_EQ(img->width, 48);
      for (int y = 0; y < img->height; ++y)
        for (int x = 0; x < img->width; ++x) {
          const uint8_t* px = img->at(x, y);
          auto d = soi::Unproject(cap->camera, {x + 0.5, y + 0.5});
          std::vector<sim::Rgb8> want{{0, 0, 0}};  // background outside the disc
          if (d) {
            want = RoomColours(v.true_position, soi::CameraToWorld(v.true_heading, *d));
            ++checked;
          } else {
            ++outside;
          }
          const sim::Rgb8 got{px[0], px[1], px[2]};
          ASSERT_NE(std::find(want.begin(), want.end(), got), want.end())
              << model << " view " << i << " pixel " << x << "," << y << ": " << int(got.r) << " "
              << int(got.g) << " " << int(got.b);
          ties += want.size() > 1;
        }
      // Exact observations: every one's ray points at its fiducial.
      for (const auto& ob : v.observations) {
        auto d = soi::Unproject(cap->camera, ob.pixel);
        ASSERT_TRUE(d);
        Vec3d f{};
        for (const auto& fd : cap->fiducials)
          if (fd.id == ob.fiducial) f = fd.position;
        Vec3d want = core::Normalized(f - v.true_position);
        EXPECT_LT(core::Norm(soi::CameraToWorld(v.true_heading, *d) - want), 1e-9);
      }
    }
    EXPECT_GT(checked, 0u);
    EXPECT_LT(ties, checked / 100);  // edges are rare
    if (std::string(model) == "equirectangular") {
      EXPECT_EQ(outside, 0u);
      // The equirectangular camera sees everything: all five markers in every view.
      for (const auto& v : cap->views) EXPECT_EQ(v.observations.size(), 5u);
    } else {
      EXPECT_GT(outside, 0u);
    }
    fs::remove_all(dir);
  }
}

TEST(OmniCapture, OccludedAndUnseenFiducialsAreNotObserved) {
  // A box between the cameras and marker 1; marker 6 below the catadioptric's 100 degrees.
  sim::Scene s = test::SceneFromText(Room(
      kOmni, kFiducials + "[[fiducial]]\nid = 6\nposition = [2, 0, 0.1]\n"
                          "[[object]]\nname = \"screen\"\ntype = \"box\"\nmin = [0.5, 0.5, 0]\n"
                          "max = [0.6, 2.5, 2.4]\n"));
  soi::Capture c = sim::PlanCapture(s, s.omni.camera);
  ASSERT_EQ(c.views.size(), 15u);
  for (const auto& v : c.views)
    for (const auto& o : v.observations) {
      EXPECT_NE(o.fiducial, 1);
      EXPECT_NE(o.fiducial, 6);
    }
  // Without the screen marker 1 is seen.
  sim::Scene open = test::SceneFromText(Room(kOmni, kFiducials));
  size_t ones = 0;
  for (const auto& v : sim::PlanCapture(open, open.omni.camera).views)
    for (const auto& o : v.observations) ones += o.fiducial == 1;
  EXPECT_EQ(ones, 15u);
}

TEST(OmniCapture, PoseNoiseChangesOnlyTheStoredPose) {
  std::string omni =
      "width = 8\nheight = 8\narea_min = [0.5, 0.5]\narea_max = [3.5, 2.5]\nstep = 0.05\n"
      "row_spacing = 0.05\n";
  sim::Scene exact = test::SceneFromText(Room(omni));
  sim::Scene s =
      test::SceneFromText(Room(omni,
                               "[[effect]]\ntype = \"pose_noise\"\nsigma_x = 0.02\nsigma_y = 0.05\n"
                               "sigma_heading_deg = 2\n"));
  soi::Capture a = sim::PlanCapture(exact, exact.omni.camera);
  soi::Capture b = sim::PlanCapture(s, s.omni.camera);
  ASSERT_EQ(a.views.size(), b.views.size());
  ASSERT_GT(a.views.size(), 2000u);
  double sx = 0, sy = 0, sh = 0, mx = 0;
  for (size_t i = 0; i < a.views.size(); ++i) {
    EXPECT_EQ(b.views[i].true_position, a.views[i].true_position);
    EXPECT_EQ(b.views[i].true_heading, a.views[i].true_heading);
    EXPECT_EQ(b.views[i].position.z, a.views[i].true_position.z);
    double dx = b.views[i].position.x - b.views[i].true_position.x;
    mx += dx;
    sx += dx * dx;
    sy += std::pow(b.views[i].position.y - b.views[i].true_position.y, 2);
    sh += std::pow(b.views[i].heading - b.views[i].true_heading, 2);
  }
  const double n = double(a.views.size());
  EXPECT_NEAR(std::sqrt(sx / n), 0.02, 0.002);
  EXPECT_NEAR(std::sqrt(sy / n), 0.05, 0.005);
  EXPECT_NEAR(std::sqrt(sh / n) * 180 / kPi, 2.0, 0.2);
  EXPECT_NEAR(mx / n, 0, 0.002);
}

TEST(OmniCapture, ExposureAndSensorNoise) {
  sim::Scene exact = test::SceneFromText(Room(kOmni));
  sim::Scene gain = test::SceneFromText(
      Room(kOmni, "[[effect]]\ntype = \"exposure\"\ngain_min = 0.7\ngain_max = 1.1\n"));
  sim::Scene noise =
      test::SceneFromText(Room(kOmni, "[[effect]]\ntype = \"sensor_noise\"\nsigma = [2, 4, 8]\n"));
  const Vec3d p{2, 1.5, 1.5};
  auto ref = sim::RenderOmni(exact, exact.omni.camera, p, 0.3, 0);
  EXPECT_EQ(ref.gain, 1);
  // Exact rendering ignores the view index; view -1 is exact whatever the scene lists.
  auto ref2 = sim::RenderOmni(exact, exact.omni.camera, p, 0.3, 7);
  EXPECT_EQ(ref.image.rgba, ref2.image.rgba);
  EXPECT_EQ(sim::RenderOmni(noise, noise.omni.camera, p, 0.3, -1).image.rgba, ref.image.rgba);
  std::vector<double> gains;
  for (int view = 0; view < 20; ++view) {
    auto g = sim::RenderOmni(gain, gain.omni.camera, p, 0.3, view);
    EXPECT_GE(g.gain, 0.7);
    EXPECT_LE(g.gain, 1.1);
    gains.push_back(g.gain);
    for (size_t k = 0; k < ref.image.rgba.size(); ++k) {
      if (k % 4 == 3) continue;
      long want = std::clamp(std::lround(ref.image.rgba[k] * g.gain), 0L, 255L);
      ASSERT_EQ(g.image.rgba[k], want) << k;
    }
  }
  std::sort(gains.begin(), gains.end());
  EXPECT_GT(gains.back() - gains.front(), 0.2);  // the gain changes from image to image
  // Sensor noise: zero mean and the given sigma per channel (the room's colours, 40 and 200, lie
  // more than 6 sigma from the clamps at 0 and 255).
  double sum[3] = {}, sq[3] = {};
  size_t n = 0;
  for (int view = 0; view < 30; ++view) {
    auto z = sim::RenderOmni(noise, noise.omni.camera, p, 0.3, view);
    for (int y = 0; y < 48; ++y)
      for (int x = 0; x < 48; ++x) {
        if (!soi::Unproject(noise.omni.camera, {x + 0.5, y + 0.5})) {
          for (int c = 0; c < 3; ++c) ASSERT_EQ(z.image.at(x, y)[c], 0);  // background untouched
          continue;
        }
        ++n;
        for (int c = 0; c < 3; ++c) {
          double d = double(z.image.at(x, y)[c]) - ref.image.at(x, y)[c];
          sum[c] += d;
          sq[c] += d * d;
        }
      }
  }
  const double want[3] = {2, 4, 8};
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(sum[c] / n, 0, 0.1) << c;
    // Rounding to integers adds 1/12 to the variance.
    EXPECT_NEAR(std::sqrt(sq[c] / n), std::sqrt(want[c] * want[c] + 1.0 / 12), 0.05 * want[c]) << c;
  }
}

TEST(OmniCapture, FiducialNoiseIsGaussianInPixels) {
  std::string omni =
      "model = \"equirectangular\"\nwidth = 512\nheight = 256\narea_min = [0.5, 0.5]\n"
      "area_max = [3.5, 2.5]\nstep = 0.1\nrow_spacing = 0.1\n";
  sim::Scene exact = test::SceneFromText(Room(omni, kFiducials));
  sim::Scene s = test::SceneFromText(
      Room(omni, kFiducials + "[[effect]]\ntype = \"fiducial_noise\"\nsigma = 0.7\n"));
  auto a = sim::PlanCapture(exact, exact.omni.camera);
  auto b = sim::PlanCapture(s, s.omni.camera);
  double sq = 0;
  size_t n = 0;
  for (size_t i = 0; i < a.views.size(); ++i) {
    ASSERT_EQ(a.views[i].observations.size(), b.views[i].observations.size());
    EXPECT_EQ(b.views[i].position, b.views[i].true_position);  // only the pixels change
    for (size_t k = 0; k < a.views[i].observations.size(); ++k) {
      sq += std::pow(b.views[i].observations[k].pixel.u - a.views[i].observations[k].pixel.u, 2) +
            std::pow(b.views[i].observations[k].pixel.v - a.views[i].observations[k].pixel.v, 2);
      n += 2;
    }
  }
  ASSERT_GT(n, 5000u);
  EXPECT_NEAR(std::sqrt(sq / n), 0.7, 0.03);
}

TEST(OmniCapture, SameOutputOnAnyThreadCount) {
  sim::Scene s = test::SceneFromText(Room(
      kOmni, kFiducials +
                 "[[effect]]\ntype = \"sensor_noise\"\nsigma = 3\n[[effect]]\ntype = \"exposure\"\n"
                 "[[effect]]\ntype = \"pose_noise\"\nsigma_x = 0.01\n"));
  const std::string d1 = TempDir("t1"), d2 = TempDir("t2");
  sim::CaptureOptions o;
  o.threads = 1;
  ASSERT_TRUE(sim::SimulateCapture(s, d1, o).ok());
  o.threads = 3;
  ASSERT_TRUE(sim::SimulateCapture(s, d2, o).ok());
  auto c1 = soi::ReadCapture(d1 + "/capture.json"), c2 = soi::ReadCapture(d2 + "/capture.json");
  ASSERT_TRUE(c1.ok() && c2.ok());
  ASSERT_EQ(c1->views.size(), c2->views.size());
  for (size_t i = 0; i < c1->views.size(); ++i) {
    EXPECT_EQ(c1->views[i].position, c2->views[i].position);
    auto i1 = image::ReadImage(d1 + "/" + c1->views[i].image);
    auto i2 = image::ReadImage(d2 + "/" + c2->views[i].image);
    ASSERT_TRUE(i1.ok() && i2.ok());
    EXPECT_EQ(i1->rgba, i2->rgba) << i;
  }
  fs::remove_all(d1);
  fs::remove_all(d2);
}

TEST(OmniCapture, MaxViewsAndSize) {
  sim::Scene s = test::SceneFromText(Room(kOmni));
  const std::string dir = TempDir("max");
  sim::CaptureOptions o;
  o.max_views = 4;
  o.size = 20;
  auto st = sim::SimulateCapture(s, dir, o);
  ASSERT_TRUE(st.ok()) << st.error().message;
  auto c = soi::ReadCapture(dir + "/capture.json");
  ASSERT_TRUE(c.ok());
  ASSERT_EQ(c->views.size(), 4u);
  EXPECT_EQ(c->camera.width, 20);
  EXPECT_EQ(c->views[3].image, "images/000003.png");
  auto img = image::ReadImage(dir + "/images/000003.png");
  ASSERT_TRUE(img.ok());
  EXPECT_EQ(img->width, 20);
  EXPECT_EQ(img->height, 20);
  // Without [omni_capture] there is nothing to capture.
  sim::Scene none =
      test::SceneFromText("[[object]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n");
  auto bad = sim::SimulateCapture(none, dir, o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("no [omni_capture] section"), std::string::npos);
  fs::remove_all(dir);
}

TEST(OmniProxy, TrianglesLieOnTheSurfacesAndRoundTrip) {
  sim::Scene s = test::SceneFromText(
      Room(kOmni,
           "proxy_segments = 16\n"
           "[[object]]\nname = \"crate\"\ntype = \"box\"\nmin = [1, 1, 0]\nmax = [1.4, 1.3, 0.5]\n"
           "yaw_deg = 20\n"
           "[[object]]\nname = \"ball\"\ntype = \"sphere\"\ncenter = [3, 2, 1]\nradius = 0.2\n"
           "[[object]]\nname = \"bin\"\ntype = \"cylinder\"\nbase = [3, 1, 0]\nradius = 0.15\n"
           "height = 0.4\n"
           "[[object]]\nname = \"chair\"\ntype = \"mesh\"\nfile = \"meshes/chair.obj\"\n"
           "translate = [1, 2, 0]\n"));
  // The proxy_segments key sits in [omni_capture] (appended after it above).
  ASSERT_EQ(s.omni.proxy_segments, 16);
  size_t want = 0;
  for (const auto& o : s.objects) {
    auto t = o.shape->Tessellate(s.omni.proxy_segments);
    if (o.type == "plane") {
      EXPECT_EQ(t.size(), 2u);
    }
    if (o.type == "box") {
      EXPECT_EQ(t.size(), 12u);
    }
    if (o.type == "cylinder") {
      EXPECT_EQ(t.size(), 4u * 16u);
    }
    if (o.type == "sphere") {
      EXPECT_EQ(t.size(), 2u * 16u * 8u - 2u * 16u);
    }
    if (o.type == "mesh") {
      EXPECT_EQ(t.size(), 72u);
    }
    double area = 0;
    for (const auto& tr : t) {
      for (const Vec3d* v : {&tr.a, &tr.b, &tr.c})
        EXPECT_LT(o.shape->Distance(*v), 1e-12) << o.name;
      // Triangle centroids too (flat shapes: exactly on; curved: within the chord error).
      double tol =
          (o.type == "sphere" || o.type == "cylinder") ? 0.2 * (1 - std::cos(kPi / 8)) : 1e-12;
      EXPECT_LE(o.shape->Distance((tr.a + tr.b + tr.c) / 3.0), tol) << o.name;
      area += 0.5 * core::Norm(core::Cross(tr.b - tr.a, tr.c - tr.a));
    }
    if (o.name == "floor") {
      EXPECT_NEAR(area, 12, 1e-12);
    }
    if (o.name == "crate") {
      EXPECT_NEAR(area, 2 * (0.4 * 0.3 + 0.4 * 0.5 + 0.3 * 0.5), 1e-12);
    }
    want += t.size();
  }
  auto tris = sim::ProxyTriangles(s, true);
  ASSERT_EQ(tris.size(), want);
  const std::string dir = TempDir("proxy");
  fs::create_directories(dir);
  ASSERT_TRUE(sim::WriteProxyPly(dir + "/p.ply", tris).ok());
  EXPECT_FALSE(fs::exists(dir + "/p.ply.tmp"));
  auto m = io::ReadMesh(dir + "/p.ply");
  ASSERT_TRUE(m.ok()) << m.error().message;
  ASSERT_EQ(m->faces.size(), tris.size());
  for (size_t i = 0; i < tris.size(); ++i) {
    EXPECT_EQ(m->vertices[m->faces[i][0]], tris[i].a);
    EXPECT_EQ(m->vertices[m->faces[i][1]], tris[i].b);
    EXPECT_EQ(m->vertices[m->faces[i][2]], tris[i].c);
  }
  fs::remove_all(dir);
}

TEST(OmniProxy, ProxyErrorMovesSurfacesTowardsTheCameras) {
  sim::Scene s =
      test::SceneFromText(Room(kOmni, "[[effect]]\ntype = \"proxy_error\"\noffset = 0.05\n"));
  auto exact = sim::ProxyTriangles(s, false);
  auto moved = sim::ProxyTriangles(s, true);
  ASSERT_EQ(exact.size(), 12u);
  ASSERT_EQ(moved.size(), 12u);
  // Room walls: every vertex moves 5 cm inwards, along its wall's axis.
  for (size_t i = 0; i < exact.size(); ++i) {
    Vec3d d = moved[i].a - exact[i].a;
    EXPECT_NEAR(core::Norm(d), 0.05, 1e-12);
    EXPECT_EQ(moved[i].b - exact[i].b, d);
    Vec3d centre{2, 1.5, 1.5};
    EXPECT_GT(core::Dot(d, centre - exact[i].a), 0) << i;  // towards the capture area
  }
  // A negative offset moves them away.
  sim::Scene far =
      test::SceneFromText(Room(kOmni, "[[effect]]\ntype = \"proxy_error\"\noffset = -0.1\n"));
  auto out = sim::ProxyTriangles(far, true);
  EXPECT_NEAR(out[0].a.z, -0.1, 1e-12);  // the floor drops 10 cm
}

TEST(CaptureRefine, ExactObservationsRecoverTheTruePoses) {
  sim::Scene s = test::SceneFromText(
      Room(kOmni, kFiducials + "[[effect]]\ntype = \"pose_noise\"\nsigma_x = 0.05\nsigma_y = 0.05\n"
                               "sigma_heading_deg = 3\n"));
  soi::Capture c = sim::PlanCapture(s, s.omni.camera);
  sim::RefineReport r = sim::RefineCapture(c);
  ASSERT_TRUE(r.has_truth);
  EXPECT_EQ(r.refined, c.views.size());
  EXPECT_GT(r.position_rms_before, 0.02);
  EXPECT_GT(r.heading_rms_before_deg, 1.0);
  EXPECT_LT(r.position_rms_after, 1e-7);
  EXPECT_LT(r.heading_rms_after_deg, 1e-5);
  for (const auto& v : r.views) {
    EXPECT_EQ(v.outcome, sim::ViewRefinement::Outcome::kRefined);
    EXPECT_LT(v.rms_after, 1e-6);
    EXPECT_GT(v.rms_before, v.rms_after);
  }
  EXPECT_TRUE(r.unseen_fiducials.empty());
}

TEST(CaptureRefine, NoisyObservationsReduceThePoseError) {
  std::string omni =
      "width = 256\nheight = 256\narea_min = [1.0, 0.8]\narea_max = [3.0, 2.2]\nstep = 0.1\n"
      "row_spacing = 0.2\n";
  sim::Scene s = test::SceneFromText(Room(
      omni, kFiducials +
                "[[effect]]\ntype = \"pose_noise\"\nsigma_x = 0.04\nsigma_y = 0.04\n"
                "sigma_heading_deg = 2\n[[effect]]\ntype = \"fiducial_noise\"\nsigma = 0.5\n"));
  soi::Capture c = sim::PlanCapture(s, s.omni.camera);
  ASSERT_GT(c.views.size(), 100u);
  sim::RefineReport r = sim::RefineCapture(c);
  std::printf(
      "[ refine ] %zu views, 0.5 px fiducial noise: position %.4f -> %.4f m RMS, heading "
      "%.3f -> %.3f deg RMS\n",
      c.views.size(), r.position_rms_before, r.position_rms_after, r.heading_rms_before_deg,
      r.heading_rms_after_deg);
  EXPECT_GT(r.refined, c.views.size() * 9 / 10);
  EXPECT_LT(r.position_rms_after, 0.25 * r.position_rms_before);
  EXPECT_LT(r.heading_rms_after_deg, 0.25 * r.heading_rms_before_deg);
}

TEST(CaptureRefine, TooFewObservationsAndUnseenFiducialsAreReported) {
  sim::Scene s = test::SceneFromText(
      Room(kOmni, kFiducials + "[[fiducial]]\nid = 40\nposition = [2, 1.5, -3]\n"
                               "[[effect]]\ntype = \"pose_noise\"\nsigma_x = 0.05\n"));
  soi::Capture c = sim::PlanCapture(s, s.omni.camera);
  ASSERT_GE(c.views.size(), 2u);
  c.views[0].observations.resize(1);  // one observation: 2 residuals for 3 unknowns
  c.views[1].observations.push_back({99, {10, 10}});
  const Vec3d before = c.views[0].position;
  sim::RefineReport r = sim::RefineCapture(c);
  EXPECT_EQ(r.too_few, 1u);
  EXPECT_EQ(r.views[0].outcome, sim::ViewRefinement::Outcome::kTooFewObservations);
  EXPECT_EQ(c.views[0].position, before);  // left as it was
  EXPECT_EQ(r.unknown_fiducial_observations, 1);
  ASSERT_EQ(r.unseen_fiducials.size(), 1u);
  EXPECT_EQ(r.unseen_fiducials[0], 40);  // below the floor: never seen
  EXPECT_EQ(r.refined, c.views.size() - 1);
}

TEST(CaptureRefine, MarkersOnOneLineThroughTheCameraAreIllConditioned) {
  // Both markers in the same horizontal direction from the camera: moving along that line (the
  // camera moves horizontally) changes no residual, so x, y and the heading are not all fixed.
  soi::Capture c;
  c.camera.model = soi::OmniModel::kEquirectangular;
  c.camera.width = 512;
  c.camera.height = 256;
  const Vec3d p{2, 1.5, 1.5}, d = core::Normalized(Vec3d{1, 0.5, 0});
  c.fiducials = {{1, p + d}, {2, p + d * 2.0}};
  soi::CaptureView v;
  v.image = "x.png";
  v.position = p;
  for (int id : {1, 2}) {
    auto px = soi::Project(c.camera, soi::WorldToCamera(0, d));
    ASSERT_TRUE(px);
    v.observations.push_back({id, *px});
  }
  c.views.push_back(v);
  sim::RefineReport r = sim::RefineCapture(c);
  EXPECT_EQ(r.ill_conditioned, 1u);
  EXPECT_EQ(r.views[0].outcome, sim::ViewRefinement::Outcome::kIllConditioned);
  EXPECT_EQ(c.views[0].position, p);  // left as it was
  EXPECT_FALSE(r.has_truth);
}

TEST(CaptureRefine, MarkersBeyondTheRimFromTheStoredPoseAreLeftOut) {
  // Marker 7 is seen 9.5 degrees below the horizon from view 0's true pose (within the
  // catadioptric's 100 degrees); from the stored pose, 30 cm nearer, it lies beyond the rim.
  const double drop = 2.0 * std::tan(9.5 * kPi / 180);
  sim::Scene s =
      test::SceneFromText(Room(kOmni, kFiducials + "[[fiducial]]\nid = 7\nposition = [3.5, 1.0, " +
                                          std::to_string(1.5 - drop) + "]\n"));
  soi::Capture c = sim::PlanCapture(s, s.omni.camera);
  ASSERT_EQ(c.views[0].true_position, (Vec3d{1.5, 1.0, 1.5}));
  bool seen = false;
  for (const auto& o : c.views[0].observations) seen |= o.fiducial == 7;
  ASSERT_TRUE(seen);
  c.views[0].position.x += 0.3;
  sim::RefineReport r = sim::RefineCapture(c);
  EXPECT_GE(r.unprojectable_observations, 1);
  EXPECT_EQ(r.views[0].outcome, sim::ViewRefinement::Outcome::kRefined);
  EXPECT_LT(core::Norm(c.views[0].position - c.views[0].true_position), 1e-7);
}

sim::Scene Shipped(const std::string& name) {
  auto s = sim::LoadScene(std::string(PW_SOURCE_DIR) + "/config/scenes/" + name);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().message);
  return s.ok() ? std::move(s).value() : sim::Scene{};
}

TEST(Scene, SoiOfficeIsATexturedTenSquareMetreCapture) {
  sim::Scene s = Shipped("soi-office.toml");
  ASSERT_TRUE(s.has_omni);
  EXPECT_EQ(s.omni.camera.width, 256);
  EXPECT_EQ(s.omni.camera.height, 256);
  EXPECT_EQ(s.omni.camera.model, soi::OmniModel::kCatadioptric);
  const double area =
      (s.omni.area_max[0] - s.omni.area_min[0]) * (s.omni.area_max[1] - s.omni.area_min[1]);
  EXPECT_GE(area, 10.0);
  EXPECT_GE(sim::CapturePath(s.omni).size(), 2000u);
  EXPECT_LE(s.omni.step, 0.05);    // the paper's 1.5-2 in along the path
  EXPECT_TRUE(s.effects.empty());  // exact: the effects are in soi-office-noisy.toml
  EXPECT_GE(s.fiducials.size(), 8u);
  int textured = 0;
  for (const auto& o : s.objects)
    textured += o.material.pattern == sim::Material::Pattern::kTexture;
  EXPECT_GE(textured, 8);
  // Every view sees at least three markers (enough for capture-refine).
  soi::Capture c = sim::PlanCapture(s, s.omni.camera);
  size_t fewest = 1000;
  for (const auto& v : c.views) fewest = std::min(fewest, v.observations.size());
  EXPECT_GE(fewest, 3u);
}

TEST(Scene, SoiOfficeVariantsShareTheRoom) {
  sim::Scene base = Shipped("soi-office.toml");
  for (const char* name : {"soi-office-noisy.toml", "soi-office-dense.toml",
                           "soi-office-small.toml", "soi-office-512.toml"}) {
    sim::Scene v = Shipped(name);
    ASSERT_TRUE(v.has_omni) << name;
    ASSERT_EQ(v.objects.size(), base.objects.size()) << name;
    for (size_t i = 0; i < v.objects.size(); ++i) {
      EXPECT_EQ(v.objects[i].name, base.objects[i].name) << name;
      EXPECT_EQ(v.objects[i].type, base.objects[i].type) << name;
      EXPECT_EQ(v.objects[i].bounds.min, base.objects[i].bounds.min) << name;
      EXPECT_EQ(v.objects[i].bounds.max, base.objects[i].bounds.max) << name;
    }
    ASSERT_EQ(v.fiducials.size(), base.fiducials.size());
    for (size_t i = 0; i < v.fiducials.size(); ++i)
      EXPECT_EQ(v.fiducials[i].position, base.fiducials[i].position) << name;
  }
  sim::Scene noisy = Shipped("soi-office-noisy.toml");
  EXPECT_EQ(sim::CapturePath(noisy.omni).size(), sim::CapturePath(base.omni).size());
  for (auto t :
       {sim::EffectType::kSensorNoise, sim::EffectType::kExposure, sim::EffectType::kPoseNoise,
        sim::EffectType::kFiducialNoise, sim::EffectType::kProxyError})
    EXPECT_NE(noisy.Find(t), nullptr) << sim::ToString(t);
  EXPECT_DOUBLE_EQ(noisy.Find(sim::EffectType::kProxyError)->offset, 0.05);
  sim::Scene dense = Shipped("soi-office-dense.toml");
  EXPECT_TRUE(dense.effects.empty());
  EXPECT_GT(sim::CapturePath(dense.omni).size(), 3 * sim::CapturePath(base.omni).size());
  EXPECT_LT(dense.omni.step, base.omni.step);
  sim::Scene small = Shipped("soi-office-small.toml");
  EXPECT_TRUE(small.effects.empty());
  EXPECT_EQ(sim::CapturePath(small.omni).size(), 121u);  // 11 x 11: a 2-D set for tests
  EXPECT_EQ(small.omni.camera.width, 128);
  sim::Scene prefetch = Shipped("soi-office-512.toml");
  EXPECT_TRUE(prefetch.effects.empty());
  EXPECT_EQ(sim::CapturePath(prefetch.omni).size(), 867u);  // 51 x 17 (its comment)
  EXPECT_EQ(prefetch.omni.camera.width, 512);
  EXPECT_EQ(prefetch.omni.camera.height, 512);
  EXPECT_DOUBLE_EQ(prefetch.omni.step, base.omni.step);
  EXPECT_DOUBLE_EQ(prefetch.omni.row_spacing, base.omni.row_spacing);
}

}  // namespace
}  // namespace pw::prep
