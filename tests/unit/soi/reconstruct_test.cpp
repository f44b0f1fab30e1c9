#include "soi/reconstruct.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "soi/build.h"
#include "soi/soi_file.h"
#include "synthetic_room.h"

namespace pw::soi {
namespace {

const OmniCamera kCam{OmniModel::kEquirectangular, 128, 64};

TEST(Reconstruct, AtACapturedViewpointItReproducesTheDecodedImage) {
  const test::Room room;
  std::vector<Pose> poses = test::GridPoses(4, 4, 1.2, 1.0, 0.2);
  std::vector<Pixels8> images;
  for (const auto& p : poses) images.push_back(room.Render(kCam, p));
  SoiIndex index;
  std::vector<std::vector<uint8_t>> frames;
  BuildOptions o;
  auto s = EncodeSoi(
      kCam, poses, [&](int v) -> core::Result<Pixels8> { return images[size_t(v)]; },
      room.MakeProxy(), o, index, frames);
  ASSERT_TRUE(s) << s.error().message;
  const auto path = (std::filesystem::temp_directory_path() / "pw_soi_reconstruct.soi").string();
  ASSERT_TRUE(WriteSoi(path, index, frames));
  auto r = SoiReader::Open(path);
  ASSERT_TRUE(r) << r.error().message;
  std::vector<Pixels8> decoded(index.nodes.size());
  ASSERT_TRUE((*r)->DecodeAll([&](int node, const Pixels8& img) { decoded[size_t(node)] = img; }));
  // Everything cached: the cut is the leaves; each leaf's image is its owner's decoded image.
  Delaunay dt;
  for (size_t i = 0; i < (*r)->index().nodes.size(); ++i) {
    const auto& n = (*r)->index().nodes[i];
    if (!n.tree.leaf()) continue;
    ASSERT_TRUE(dt.Insert(n.pose.position.x, n.pose.position.y, int(i)));
  }
  for (int leaf : {0, 5, 11}) {
    const auto& n = (*r)->index().nodes[size_t(leaf)];
    const Location loc = dt.Locate(n.pose.position.x, n.pose.position.y);
    ASSERT_GE(loc.count, 1);
    std::vector<Source> src;
    for (int k = 0; k < loc.count; ++k) {
      const int node = loc.id[size_t(k)];
      src.push_back({(*r)->index().nodes[size_t(node)].pose, &decoded[size_t((*r)->Owner(node))],
                     loc.weight[size_t(k)]});
    }
    OutputView view;
    view.kind = OutputView::Kind::kOmni;
    view.omni = kCam;
    view.pose = n.pose;
    const Pixels8 out = Reconstruct(kCam, (*r)->proxy(), view, src);
    EXPECT_GE(Psnr(out, decoded[size_t((*r)->Owner(leaf))]), 40.0) << "leaf " << leaf;
  }
}

TEST(Reconstruct, ProxyMorphBeatsNearestAndUnwarpedBlendAtAHeldBackViewpoint) {
  const test::Room room;
  const Proxy proxy = room.MakeProxy();
  const Pose a{{1.5, 1.2, 1.5}, 0.0}, b{{2.0, 1.2, 1.5}, 0.3}, c{{1.7, 1.7, 1.5}, -0.2};
  const Pose novel{{1.75, 1.4, 1.5}, 0.1};
  const Pixels8 ia = room.Render(kCam, a), ib = room.Render(kCam, b), ic = room.Render(kCam, c);
  const Pixels8 truth = room.Render(kCam, novel);
  const auto w = Barycentric({1.5, 1.2}, {2.0, 1.2}, {1.7, 1.7}, {1.75, 1.4});
  const std::vector<Source> three{{a, &ia, w[0]}, {b, &ib, w[1]}, {c, &ic, w[2]}};
  OutputView view;
  view.kind = OutputView::Kind::kOmni;
  view.omni = kCam;
  view.pose = novel;
  const double morph = Psnr(Reconstruct(kCam, proxy, view, three), truth);
  const double blend = Psnr(Reconstruct(kCam, proxy, view, three, WarpMode::kUnwarped), truth);
  int nearest_i = 0;
  double best = 1e9;
  for (int i = 0; i < 3; ++i) {
    const double d = core::Norm(three[size_t(i)].pose.position - novel.position);
    if (d < best) {
      best = d;
      nearest_i = i;
    }
  }
  Source nearest_src = three[size_t(nearest_i)];
  nearest_src.weight = 1;
  const double nearest =
      Psnr(Reconstruct(kCam, proxy, view, {nearest_src}, WarpMode::kUnwarped), truth);
  EXPECT_GT(morph, blend + 1.0) << morph << " vs " << blend;
  EXPECT_GT(morph, nearest + 1.0) << morph << " vs " << nearest;
}

TEST(Reconstruct, PlanarAndCylindricalRaysLookAlongTheHeading) {
  OutputView v;
  v.width = 64;
  v.height = 48;
  v.pose.heading = 0.5;
  core::Vec3d d;
  ASSERT_TRUE(OutputRay(v, 31, 23, d));  // near the centre
  EXPECT_NEAR(std::atan2(d.y, d.x), 0.5, 0.03);
  EXPECT_NEAR(d.z, 0, 0.03);
  ASSERT_TRUE(OutputRay(v, 0, 24, d));  // left edge: 45 degrees to the left
  EXPECT_NEAR(std::atan2(d.y, d.x), 0.5 + 0.785, 0.03);
  v.kind = OutputView::Kind::kCylindrical;
  v.hfov = 3.0;
  ASSERT_TRUE(OutputRay(v, 0, 24, d));
  EXPECT_NEAR(std::atan2(d.y, d.x), 0.5 + 1.5, 0.03);
}

}  // namespace
}  // namespace pw::soi
