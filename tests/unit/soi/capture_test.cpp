#include "soi/capture.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace pw::soi {
namespace {

Capture Sample() {
  Capture c;
  c.camera = {OmniModel::kCatadioptric, 256, 256, 1.7};
  c.proxy = "proxy.ply";
  c.fiducials = {{1, {0.5, 2.0, 1.2}}, {7, {-1, 3, 0.3}}};
  CaptureView a;
  a.image = "images/000000.png";
  a.position = {1.0 / 3.0, 2, 1.5};
  a.heading = 0.1;
  a.has_truth = true;
  a.true_position = {0.3, 2.01, 1.5};
  a.true_heading = 0.0999;
  a.observations = {{7, {10.25, 200.5}}};
  CaptureView b;
  b.image = "images/000001.png";
  b.position = {1e-17, -5e6, 1.5};
  b.heading = -3.0;
  c.views = {a, b};
  return c;
}

std::string Temp(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "pw_soi_capture_test";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

TEST(Capture, RoundTripIsExact) {
  const Capture c = Sample();
  const std::string path = Temp("capture.json");
  ASSERT_TRUE(WriteCapture(path, c));
  auto r = ReadCapture(path);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->camera.model, c.camera.model);
  EXPECT_EQ(r->camera.width, 256);
  EXPECT_NEAR(r->camera.max_zenith, 1.7, 1e-14);
  EXPECT_EQ(r->proxy, "proxy.ply");
  ASSERT_EQ(r->fiducials.size(), 2u);
  EXPECT_EQ(r->fiducials[1].position, c.fiducials[1].position);
  ASSERT_EQ(r->views.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(r->views[i].image, c.views[i].image);
    EXPECT_EQ(r->views[i].position, c.views[i].position);  // doubles survive the text exactly
    EXPECT_EQ(r->views[i].heading, c.views[i].heading);
    EXPECT_EQ(r->views[i].has_truth, c.views[i].has_truth);
  }
  EXPECT_EQ(r->views[0].true_position, c.views[0].true_position);
  ASSERT_EQ(r->views[0].observations.size(), 1u);
  EXPECT_EQ(r->views[0].observations[0].pixel.u, 10.25);
  EXPECT_EQ(ResolvePath(path, "images/a.png"),
            (std::filesystem::path(path).parent_path() / "images/a.png").string());
}

void ExpectError(const std::string& text, const std::string& needle) {
  auto r = ParseCapture(text, "c.json");
  ASSERT_FALSE(r) << text;
  EXPECT_NE(r.error().message.find("c.json"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find(needle), std::string::npos) << r.error().message;
  EXPECT_EQ(r.error().message.find('\n'), std::string::npos);
}

TEST(Capture, BadFilesAreOneLineErrorsNamingTheElement) {
  const std::string cam = R"("camera":{"model":"equirectangular","width":64,"height":32})";
  const std::string head = R"({"format":"pointwall-capture","version":1,)" + cam;
  ExpectError("{", "not valid JSON");
  ExpectError("[]", "not a JSON object");
  ExpectError(R"({"format":"x","version":1})", "not pointwall-capture");
  ExpectError(R"({"format":"pointwall-capture","version":2})", "version 2");
  ExpectError(head + "}", "views");
  ExpectError(head + R"(,"views":[{"image":"a.png","position":[0,0],"heading":0}]})",
              "views[0].position");
  ExpectError(head + R"(,"views":[{"image":"a.png","position":[0,0,0],"heading":"x"}]})",
              "views[0].heading");
  ExpectError(head + R"(,"views":[{"image":"a.png","position":[0,0,1e999],"heading":0}]})",
              "not valid JSON");
  ExpectError(head + R"(,"views":[{"image":"a.png","position":[0,0,0],"heading":0,)" +
                  R"("observations":[{"fiducial":3,"u":1,"v":2}]}]})",
              "not a listed fiducial");
  ExpectError(
      R"({"format":"pointwall-capture","version":1,"camera":{"model":"fisheye","width":4,"height":4},"views":[]})",
      "fisheye");
  ExpectError(
      R"({"format":"pointwall-capture","version":1,"camera":{"model":"equirectangular","width":0,"height":4},"views":[]})",
      "camera");
  ExpectError(
      head +
          R"(,"fiducials":[{"id":1,"position":[0,0,0]},{"id":1,"position":[1,0,0]}],"views":[]})",
      "repeats");
}

TEST(Capture, MissingFileNamesIt) {
  auto r = ReadCapture("/nonexistent/capture.json");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("/nonexistent/capture.json"), std::string::npos);
}

}  // namespace
}  // namespace pw::soi
