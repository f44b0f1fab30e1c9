// pw::image: PNG and EXR round trips, one-line errors naming the file, no partial files, and
// OpenImageIO loaded only on the first image call (not at start-up).
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "image/image.h"

namespace pw::image {
namespace {

namespace fs = std::filesystem;

bool OpenImageIoMapped() {
  std::ifstream maps("/proc/self/maps");
  std::stringstream ss;
  ss << maps.rdbuf();
  return ss.str().find("libOpenImageIO") != std::string::npos;
}

fs::path Dir() {
  fs::path d = fs::temp_directory_path() / ("pw_image_test_" + std::to_string(getpid()));
  fs::create_directories(d);
  return d;
}

// First in this file: nothing has touched an image yet.
TEST(Image, OpenImageIoIsLoadedOnFirstUseOnly) {
  EXPECT_FALSE(OpenImageIoMapped()) << "OpenImageIO was loaded at start-up";
  Image img(3, 2);
  ASSERT_TRUE(WritePng((Dir() / "first.png").string(), img).ok());
  EXPECT_TRUE(OpenImageIoMapped());
}

TEST(Image, PngRoundTripIsExact) {
  Image img(17, 9);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      uint8_t* p = img.at(x, y);
      p[0] = uint8_t(x * 13), p[1] = uint8_t(y * 29), p[2] = uint8_t(x ^ y),
      p[3] = uint8_t(255 - x);
    }
  const std::string path = (Dir() / "rgba.png").string();
  ASSERT_TRUE(WritePng(path, img).ok());
  auto back = ReadImage(path);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->width, 17);
  EXPECT_EQ(back->height, 9);
  EXPECT_EQ(back->rgba, img.rgba);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

TEST(Image, FloatRoundTripIsExact) {
  FloatImage f{5, 4, 2, {}};
  for (int i = 0; i < 5 * 4 * 2; ++i) f.data.push_back(0.1f * float(i) - 1.7f);
  f.data[3] = 1e30f;
  const std::string path = (Dir() / "depth.exr").string();
  ASSERT_TRUE(WriteFloat(path, f).ok());
  auto back = ReadFloat(path);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->width, 5);
  EXPECT_EQ(back->height, 4);
  EXPECT_EQ(back->channels, 2);
  EXPECT_EQ(back->data, f.data);
}

TEST(Image, ErrorsNameTheFileAndLeaveNothingBehind) {
  const fs::path d = Dir();
  auto missing = ReadImage((d / "nope.png").string());
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("nope.png"), std::string::npos) << missing.error().message;
  EXPECT_EQ(missing.error().message.find('\n'), std::string::npos);

  Image img(4, 4);
  auto bad_type = WritePng((d / "picture.notanimage").string(), img);
  ASSERT_FALSE(bad_type.ok());
  EXPECT_NE(bad_type.error().message.find("picture.notanimage"), std::string::npos);
  EXPECT_FALSE(fs::exists(d / "picture.notanimage"));
  EXPECT_FALSE(fs::exists(d / "picture.notanimage.tmp"));

  Image wrong;
  wrong.width = 4;
  wrong.height = 4;  // no pixels
  EXPECT_FALSE(WritePng((d / "wrong.png").string(), wrong).ok());
  EXPECT_FALSE(fs::exists(d / "wrong.png"));

  // A truncated PNG is an error, not a short image.
  const std::string good = (d / "good.png").string();
  Image big(64, 64);
  for (size_t i = 0; i < big.rgba.size(); ++i) big.rgba[i] = uint8_t(i * 7);
  ASSERT_TRUE(WritePng(good, big).ok());
  const auto size = fs::file_size(good);
  fs::copy_file(good, d / "cut.png");
  fs::resize_file(d / "cut.png", size / 2);
  auto cut = ReadImage((d / "cut.png").string());
  EXPECT_FALSE(cut.ok());
  if (!cut.ok()) {
    EXPECT_NE(cut.error().message.find("cut.png"), std::string::npos);
  }

  // Not an image at all.
  std::ofstream(d / "text.png") << "this is not a PNG file\n";
  auto text = ReadImage((d / "text.png").string());
  EXPECT_FALSE(text.ok());
  fs::remove_all(d);
}

}  // namespace
}  // namespace pw::image
