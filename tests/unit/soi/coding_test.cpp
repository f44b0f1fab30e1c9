#include "soi/coding.h"

#include <gtest/gtest.h>

#include <cmath>

#include "synthetic_room.h"

namespace pw::soi {
namespace {

const OmniCamera kEqui{OmniModel::kEquirectangular, 128, 64};
const OmniCamera kCata{OmniModel::kCatadioptric, 96, 96};

TEST(Proxy, RaysHitTheBoxWallsFromInside) {
  const test::Room room;
  const Proxy proxy = room.MakeProxy();
  const core::Vec3d o{1, 1, 1.5};
  auto t = proxy.Intersect(o, {1, 0, 0});
  ASSERT_TRUE(t);
  EXPECT_NEAR(*t, 3.0, 1e-12);
  t = proxy.Intersect(o, core::Normalized(core::Vec3d{-1, -1, 0}));
  ASSERT_TRUE(t);
  EXPECT_NEAR(*t, std::sqrt(2.0), 1e-12);
  EXPECT_FALSE(proxy.Intersect({10, 10, 10}, {1, 0, 0}));
  EXPECT_FALSE(Proxy::Build({{0, 0, 0}}, {{0, 0, 1}}));
  EXPECT_FALSE(Proxy::Build({{0, 0, std::nan("")}}, {}));
}

class WarpTest : public ::testing::TestWithParam<OmniCamera> {};

TEST_P(WarpTest, WarpThroughTheProxyPredictsTheTargetBetterThanNoWarp) {
  const OmniCamera cam = GetParam();
  const test::Room room;
  const Proxy proxy = room.MakeProxy();
  const Pose a{{1.5, 1.2, 1.5}, 0.2}, b{{1.8, 1.45, 1.5}, -0.4};
  const Pixels8 ia = room.Render(cam, a), ib = room.Render(cam, b);
  const Pixels8 warped = Warp(cam, ia, a, b, ProxyPoints(cam, b, proxy));
  // Without the proxy: the reference seen along the same directions (the scene at infinity).
  const Pixels8 rotated =
      Warp(cam, ia, a, b, std::vector<core::Vec3d>(ib.data.size() / 3, {std::nan(""), 0, 0}));
  const double p_warp = Psnr(warped, ib), p_rot = Psnr(rotated, ib);
  EXPECT_GT(p_warp, 22.0);
  EXPECT_GT(p_warp, p_rot + 3.0) << p_warp << " vs " << p_rot;
  // A warp to its own pose reproduces the image exactly (pixel centres map to themselves).
  const Pixels8 self = Warp(cam, ia, a, a, ProxyPoints(cam, a, proxy));
  EXPECT_GT(Psnr(self, ia), 50.0);
}

INSTANTIATE_TEST_SUITE_P(Models, WarpTest, ::testing::Values(kEqui, kCata));

TEST(Coding, LosslessRoundTripsExactlyWithFullRangeResiduals) {
  const test::Room room;
  const Pixels8 img = room.Render(kEqui, {{2, 1.5, 1.5}, 0});
  Pixels8 pred = img;
  // Residuals of +-255 and +-200 (beyond what 8 bits hold) must survive.
  for (size_t i = 0; i < pred.data.size(); ++i)
    pred.data[i] = (i % 7 == 0) ? uint8_t(255 - img.data[i]) : uint8_t(img.data[i] / 2);
  pred.data[0] = 255;
  Pixels8 tmp = img;
  tmp.data[0] = 0;
  CodingOptions o;
  o.lossless = true;
  auto bytes = EncodeResidual(tmp, pred, o);
  ASSERT_TRUE(bytes) << bytes.error().message;
  auto back = DecodeResidual(bytes->data(), bytes->size(), pred, o, "test");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->data, tmp.data);
  auto ib = EncodeIntra(img, o);
  ASSERT_TRUE(ib);
  auto ii = DecodeIntra(ib->data(), ib->size(), img.width, img.height, o, "test");
  ASSERT_TRUE(ii);
  EXPECT_EQ(ii->data, img.data);
  // Truncated or mismatching data is an error that names the record.
  auto bad = DecodeIntra(ib->data(), ib->size() / 2, img.width, img.height, o, "node 3");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("node 3"), std::string::npos);
  EXPECT_FALSE(DecodeIntra(ib->data(), ib->size(), img.width + 1, img.height, o, "x"));
}

TEST(Coding, LossyFramesStayWithinAPsnrBound) {
  const test::Room room;
  const Proxy proxy = room.MakeProxy();
  const Pose a{{1.5, 1.2, 1.5}, 0}, b{{1.6, 1.3, 1.5}, 0.1};
  const Pixels8 ia = room.Render(kEqui, a), ib = room.Render(kEqui, b);
  CodingOptions o;
  o.quality = 90;
  o.subsample = false;
  auto ja = EncodeIntra(ia, o);
  ASSERT_TRUE(ja);
  auto da = DecodeIntra(ja->data(), ja->size(), ia.width, ia.height, o, "a");
  ASSERT_TRUE(da);
  EXPECT_GT(Psnr(*da, ia), 33.0);
  const Pixels8 pred = Warp(kEqui, *da, a, b, ProxyPoints(kEqui, b, proxy));
  for (int scale : {1, 2}) {
    o.residual_scale = scale;
    auto jb = EncodeResidual(ib, pred, o);
    ASSERT_TRUE(jb);
    auto db = DecodeResidual(jb->data(), jb->size(), pred, o, "b");
    ASSERT_TRUE(db) << db.error().message;
    EXPECT_GT(Psnr(*db, ib), 30.0) << "scale " << scale;
    EXPECT_GT(Psnr(*db, ib), Psnr(pred, ib) + 1.0);
  }
  std::vector<uint8_t> junk(ja->begin(), ja->begin() + 40);
  auto bad = DecodeResidual(junk.data(), junk.size(), pred, o, "node 9");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("node 9"), std::string::npos);
}

TEST(Jpeg, RoundTripAndErrors) {
  image::Pixels8 g;
  g.width = 16;
  g.height = 8;
  g.channels = 1;
  g.data.assign(128, 77);
  auto j = image::EncodeJpeg(g, {});
  ASSERT_TRUE(j);
  auto d = image::DecodeJpeg(j->data(), j->size(), 1, "g");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->width, 16);
  for (uint8_t v : d->data) EXPECT_NEAR(v, 77, 1);
  EXPECT_FALSE(image::EncodeJpeg(g, {0, true}));
  g.channels = 2;
  EXPECT_FALSE(image::EncodeJpeg(g, {}));
  const uint8_t zeros[10] = {};
  EXPECT_FALSE(image::DecodeJpeg(zeros, sizeof zeros, 3, "z"));
  EXPECT_FALSE(image::DecodeJpeg(zeros, 0, 3, "z"));
}

}  // namespace
}  // namespace pw::soi
