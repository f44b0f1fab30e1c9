#include "soi/soi_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "soi/build.h"
#include "synthetic_room.h"

namespace pw::soi {
namespace {

const OmniCamera kCam{OmniModel::kEquirectangular, 64, 32};

std::string Temp(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "pw_soi_file_test";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

struct Built {
  std::vector<Pose> poses;
  std::vector<Pixels8> images;
  SoiIndex index;
  std::vector<std::vector<uint8_t>> frames;
  BuildSummary summary;
};

Built Make(const BuildOptions& o, int nx = 6, int ny = 5) {
  const test::Room room;
  Built b;
  b.poses = test::GridPoses(nx, ny, 1.0, 0.8, 0.12);
  b.poses.push_back(b.poses[3]);  // a stopped cart: a duplicate viewpoint
  for (const auto& p : b.poses) b.images.push_back(room.Render(kCam, p));
  auto s = EncodeSoi(
      kCam, b.poses, [&](int v) -> core::Result<Pixels8> { return b.images[size_t(v)]; },
      room.MakeProxy(), o, b.index, b.frames);
  EXPECT_TRUE(s) << s.error().message;
  b.summary = *s;
  return b;
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void Spit(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

TEST(SoiFile, LosslessRoundTripIsExact) {
  BuildOptions o;
  o.coding.lossless = true;
  Built b = Make(o);
  EXPECT_EQ(b.summary.distinct, 30u);
  EXPECT_EQ(b.summary.nodes, 59u);
  EXPECT_EQ(b.summary.intra + b.summary.predicted, 30u);
  EXPECT_GT(b.summary.predicted, 0u);
  const std::string path = Temp("lossless.soi");
  ASSERT_TRUE(WriteSoi(path, b.index, b.frames));
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  auto r = SoiReader::Open(path);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ((*r)->index().nodes.size(), 59u);
  EXPECT_TRUE((*r)->index().header.coding.lossless);
  int decoded = 0;
  ASSERT_TRUE((*r)->DecodeAll([&](int node, const Pixels8& img) {
    EXPECT_EQ(img.data, b.images[size_t((*r)->index().nodes[size_t(node)].tree.view)].data) << node;
    ++decoded;
  }));
  EXPECT_EQ(decoded, 30);
}

TEST(SoiFile, LossyRoundTripMatchesTheEncoderAndKeepsAPsnrBound) {
  BuildOptions o;
  o.coding.quality = 90;
  o.coding.subsample = false;
  Built b = Make(o);
  const std::string path = Temp("lossy.soi");
  ASSERT_TRUE(WriteSoi(path, b.index, b.frames));
  auto r = SoiReader::Open(path);
  ASSERT_TRUE(r) << r.error().message;
  double sum = 0;
  int n = 0;
  ASSERT_TRUE((*r)->DecodeAll([&](int node, const Pixels8& img) {
    sum += Psnr(img, b.images[size_t((*r)->index().nodes[size_t(node)].tree.view)]);
    ++n;
  }));
  EXPECT_NEAR(sum / n, b.summary.soi_psnr, 1e-9);  // the reader decodes what the encoder measured
  EXPECT_GT(sum / n, 28.0);
  EXPECT_NEAR((*r)->index().header.soi_psnr, b.summary.soi_psnr, 0);
  EXPECT_EQ((*r)->index().header.flat_bytes, b.summary.flat_bytes);
}

TEST(SoiFile, TruncatedOrCorruptFilesAreOneLineErrorsNamingFileAndRecord) {
  BuildOptions o;
  Built b = Make(o, 4, 3);
  const std::string path = Temp("good.soi");
  ASSERT_TRUE(WriteSoi(path, b.index, b.frames));
  const std::string good = Slurp(path);
  auto expect_error = [&](const std::string& bytes, const std::string& what, bool at_open) {
    const std::string bad = Temp("bad.soi");
    Spit(bad, bytes);
    auto r = SoiReader::Open(bad);
    std::string msg;
    if (r) {
      ASSERT_FALSE(at_open) << "opened: " << what;
      auto s = (*r)->DecodeAll(nullptr);
      ASSERT_FALSE(s) << what;
      msg = s.error().message;
    } else {
      msg = r.error().message;
    }
    EXPECT_EQ(msg.find('\n'), std::string::npos);
    EXPECT_EQ(msg.rfind(bad, 0), 0u) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
  };
  for (size_t len : {size_t(0), size_t(10), size_t(159), size_t(200), good.size() - 1})
    expect_error(good.substr(0, len), len < 160 ? "header" : "truncated", true);
  std::string s = good;
  s[0] = 'X';
  expect_error(s, "bad magic", true);
  s = good;
  s[30] ^= 1;
  expect_error(s, "header: checksum", true);
  s = good;
  s[170] ^= 4;
  expect_error(s, "node table: checksum", true);
  // Flip one byte in the last frame.
  s = good;
  s[good.size() - 5] ^= 0x10;
  expect_error(s, "frame checksum mismatch", false);
  s = good + "x";
  expect_error(s, "trailing", true);
  // A node table that passes its checksum but links wrongly.
  SoiIndex broken = b.index;
  broken.nodes[0].tree.parent = 0;
  ASSERT_TRUE(WriteSoi(Temp("broken.soi"), broken, b.frames));
  expect_error(Slurp(Temp("broken.soi")), "node 0", true);
}

}  // namespace
}  // namespace pw::soi

namespace pw::soi {
namespace {

TEST(SoiFile, EnergyPriorityBuildsAValidTreeThatRoundTrips) {
  BuildOptions o;
  o.priority = Priority::kEnergy;
  o.coding.lossless = true;
  Built b = Make(o, 5, 4);
  EXPECT_EQ(b.summary.nodes, 39u);
  const std::string path = Temp("energy.soi");
  ASSERT_TRUE(WriteSoi(path, b.index, b.frames));
  auto r = SoiReader::Open(path);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ((*r)->index().header.priority, Priority::kEnergy);
  ASSERT_TRUE((*r)->DecodeAll([&](int node, const Pixels8& img) {
    EXPECT_EQ(img.data, b.images[size_t((*r)->index().nodes[size_t(node)].tree.view)].data);
  }));
}

}  // namespace
}  // namespace pw::soi
