// The views file (docs/formats/views.md): exact round trip, file references to colorize's
// intrinsics and pose files, and one-line errors.
#include "mesh_color/views.h"

#include <gtest/gtest.h>

#include <fstream>

#include "mesh_color_test_util.h"

namespace pw::mesh_color {
namespace {

void Expect(const std::string& text, const std::string& message) {
  auto r = ParseViews(text, "v.json", "");
  ASSERT_FALSE(r.ok()) << text;
  EXPECT_EQ(r.error().message, message);
}

TEST(Views, RoundTripIsExact) {
  test::TempDir dir;
  std::vector<View> v = {test::LookAt("front", {0.1, 0.2, 3.3}, {0, 0, 0}, 640, 480, 525.123456789),
                         test::LookAt("side", {2.7, -0.3, 1.1}, {0, 0.1, 0}, 320, 240, 300.5)};
  v[1].intrinsics.cy = 119.25;
  v[1].image = "img/side.jpg";
  ASSERT_TRUE(WriteViews(dir.File("views.json"), v).ok());
  auto r = ReadViews(dir.File("views.json"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const View &a = v[i], &b = (*r)[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.image, b.image);
    EXPECT_EQ(a.intrinsics.width, b.intrinsics.width);
    EXPECT_EQ(a.intrinsics.height, b.intrinsics.height);
    EXPECT_EQ(a.intrinsics.fx, b.intrinsics.fx);
    EXPECT_EQ(a.intrinsics.fy, b.intrinsics.fy);
    EXPECT_EQ(a.intrinsics.cx, b.intrinsics.cx);
    EXPECT_EQ(a.intrinsics.cy, b.intrinsics.cy);
    EXPECT_EQ(a.pose.R, b.pose.R);  // bit for bit
    EXPECT_EQ(a.pose.t, b.pose.t);
  }
  EXPECT_EQ(FormatViews(*r), FormatViews(v));
  EXPECT_EQ(ResolveImage(dir.File("views.json"), (*r)[1]), dir.File("img/side.jpg"));
}

TEST(Views, FileReferencesUseColorizeFormats) {
  test::TempDir dir;
  const View v = test::LookAt("a", {0, 0, 2}, {0, 0, 0}, 64, 48, 50);
  ASSERT_TRUE(reg::WriteIntrinsics(dir.File("K.json"), v.intrinsics).ok());
  ASSERT_TRUE(reg::WriteCameraPose(dir.File("a.pose.json"), v.pose).ok());
  {
    std::ofstream f(dir.File("views.json"));
    f << R"({"format": "pw-views", "version": 1, "views": [
           {"image": "photos/a.png", "intrinsics": "K.json", "pose": "a.pose.json"}]})";
  }
  auto r = ReadViews(dir.File("views.json"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)[0].name, "a");  // the image's stem
  EXPECT_EQ((*r)[0].intrinsics.fx, 50);
  EXPECT_NEAR(((*r)[0].pose.R - v.pose.R).norm(), 0, 1e-12);
  // Without file access (the fuzz target), references are refused.
  std::ifstream in(dir.File("views.json"));
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ParseOptions po;
  po.read_files = false;
  auto nf = ParseViews(text, "v.json", dir.path(), po);
  ASSERT_FALSE(nf.ok());
  EXPECT_EQ(nf.error().message,
            "v.json: view 0 (\"a\"): intrinsics file references are not allowed here");
  // A missing referenced file names the view and the file.
  auto missing = ParseViews(text, "v.json", dir.File("nowhere"));
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("v.json: view 0 (\"a\"): "), std::string::npos);
  EXPECT_NE(missing.error().message.find("K.json: cannot open"), std::string::npos);
}

TEST(Views, BadInputIsOneLineError) {
  const std::string K =
      R"("intrinsics": {"width": 4, "height": 3, "fx": 2, "fy": 2, "cx": 1.5, "cy": 1})";
  const std::string P = R"("pose": {"R": [1,0,0, 0,1,0, 0,0,1], "t": [0,0,0]})";
  auto views = [](const std::string& body) {
    return R"({"format": "pw-views", "version": 1, "views": [)" + body + "]}";
  };
  Expect("[1]", "v.json: not a JSON object");
  Expect(R"({"format": "pw-camera-pose", "version": 1})", "v.json: format is not \"pw-views\"");
  Expect(R"({"format": "pw-views", "version": 2, "views": []})",
         "v.json: unsupported version (expected 1)");
  Expect(views(""), "v.json: \"views\" must be a non-empty array");
  Expect(views("{" + K + ", " + P + "}"), "v.json: view 0: \"image\" must be a non-empty string");
  Expect(views(R"({"image": "a.png", )" + P + "}"), "v.json: view 0 (\"a\"): no \"intrinsics\"");
  Expect(views(R"({"image": "a.png", )" + K + "}"), "v.json: view 0 (\"a\"): no \"pose\"");
  Expect(views(R"({"image": "a.png", "intrinsics": {"width": 4.5, "height": 3}, )" + P + "}"),
         "v.json: view 0 (\"a\"): intrinsics: \"width\" must be an integer");
  Expect(
      views(R"({"image": "a.png", "intrinsics": {"width": 4, "height": 3, "fx": "x"}, )" + P + "}"),
      "v.json: view 0 (\"a\"): intrinsics: \"fx\" must be a finite number");
  Expect(
      views(
          R"({"image": "a.png", "intrinsics": {"width": 4, "height": 3, "fx": -2, "fy": 2, "cx": 1, "cy": 1}, )" +
          P + "}"),
      "v.json: view 0 (\"a\"): fx and fy must be positive");
  Expect(
      views(
          R"({"image": "a.png", "intrinsics": {"width": 4, "height": 3, "fx": 2, "fy": 2, "cx": 1, "cy": 1, "distortion": [0.1, 0, 0, 0, 0]}, )" +
          P + "}"),
      "v.json: view 0 (\"a\"): lens distortion is not supported; undistort the image first "
      "(distortion must be zero)");
  Expect(views(R"({"image": "a.png", )" + K +
               R"(, "pose": {"R": [1,0,0, 0,1,0, 0,0,1], "t": [0,0]}})"),
         "v.json: view 0 (\"a\"): pose needs \"R\" (9 numbers, row-major) and \"t\" (3 numbers)");
  Expect(views(R"({"image": "a.png", )" + K +
               R"(, "pose": {"R": [1,0,0, 0,1,0, 0,0,1], "t": [0,"x",0]}})"),
         "v.json: view 0 (\"a\"): pose: t[1] is not a finite number");
  Expect(views(R"({"image": "a.png", )" + K +
               R"(, "pose": {"R": [2,0,0, 0,1,0, 0,0,1], "t": [0,0,0]}})"),
         "v.json: view 0 (\"a\"): pose: R is not a rotation");
  Expect(views(R"({"image": "a.png", )" + K +
               R"(, "pose": {"R": [-1,0,0, 0,1,0, 0,0,1], "t": [0,0,0]}})"),
         "v.json: view 0 (\"a\"): pose: R is not a rotation");
  // The second view is named in its error.
  Expect(views(R"({"image": "a.png", )" + K + ", " + P +
               R"(}, {"name": "cam2", "image": "b.png", )" + K + "}"),
         "v.json: view 1 (\"cam2\"): no \"pose\"");
  auto ok = ParseViews(views(R"({"image": "a.png", )" + K + ", " + P + "}"), "v.json", "");
  EXPECT_TRUE(ok.ok()) << ok.error().message;
}

}  // namespace
}  // namespace pw::mesh_color
