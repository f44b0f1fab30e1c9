#include "soi/build.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "image/image.h"
#include "io/mesh.h"
#include "soi/capture.h"

namespace pw::soi {
namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double CappedPsnr(const Pixels8& a, const Pixels8& b) { return std::min(100.0, Psnr(a, b)); }

}  // namespace

core::Result<BuildSummary> EncodeSoi(const OmniCamera& camera, const std::vector<Pose>& poses,
                                     const ImageFn& images, const Proxy& proxy,
                                     const BuildOptions& options, SoiIndex& index,
                                     std::vector<std::vector<uint8_t>>& frames) {
  const auto t0 = std::chrono::steady_clock::now();
  BuildSummary sum;
  sum.input_views = poses.size();
  PW_TRY(Validate(camera));
  std::vector<Point2> pts;
  for (const auto& p : poses) pts.push_back({p.position.x, p.position.y});
  TreeOptions to;
  to.priority = options.priority;
  to.levels = options.levels;
  std::vector<Pixels8> small;
  OmniCamera small_cam = camera;
  if (options.priority == Priority::kEnergy) {
    const int s = std::max(8, options.energy_size);
    small_cam.width = std::min(camera.width, s);
    small_cam.height = std::min(camera.height, s);
    small.resize(poses.size());
    for (size_t i = 0; i < poses.size(); ++i) {
      PW_TRY_ASSIGN(auto img, images(int(i)));
      small[i] = Downsample(img, small_cam.width, small_cam.height);
      if (options.progress) options.progress({"energy images", i + 1, poses.size(), "images"});
    }
    to.energy = [&](int a, int b) {
      const Pixels8 w = Warp(small_cam, small[size_t(a)], poses[size_t(a)], poses[size_t(b)],
                             ProxyPoints(small_cam, poses[size_t(b)], proxy));
      return Mse(w, small[size_t(b)]);
    };
  }
  PW_TRY_ASSIGN(Tree tree, BuildTree(pts, to));
  small.clear();
  sum.tree_seconds = Seconds(t0);
  sum.distinct = tree.distinct.size();
  sum.nodes = tree.nodes.size();

  index = {};
  SoiHeader& h = index.header;
  h.camera = camera;
  h.coding = options.coding;
  h.levels = options.levels;
  h.priority = options.priority;
  h.input_views = uint32_t(poses.size());
  h.root = uint32_t(tree.root);
  h.flat_quality = uint32_t(options.flat_quality);
  index.proxy_vertices = proxy.vertices();
  index.proxy_faces = proxy.faces();
  index.nodes.resize(tree.nodes.size());
  for (size_t i = 0; i < tree.nodes.size(); ++i) {
    index.nodes[i].tree = tree.nodes[i];
    index.nodes[i].pose = poses[size_t(tree.nodes[i].view)];
    sum.depth = std::max(sum.depth, tree.nodes[i].depth);
  }
  frames.assign(tree.nodes.size(), {});

  // Top-down (pre-order) so that every reference is decoded before the frames that use it.
  const auto t1 = std::chrono::steady_clock::now();
  std::vector<int> order, stack{tree.root};
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    order.push_back(i);
    for (int k = 1; k >= 0; --k)
      if (tree.nodes[size_t(i)].child[k] >= 0) stack.push_back(tree.nodes[size_t(i)].child[k]);
  }
  auto owner = [&](int n) {
    while (tree.nodes[size_t(n)].kind == FrameKind::kReference) n = tree.nodes[size_t(n)].parent;
    return n;
  };
  std::vector<Pixels8> decoded_intra(tree.nodes.size());
  double psnr_sum = 0, flat_sum = 0;
  uint64_t done = 0;
  image::JpegOptions flat{options.flat_quality, options.coding.subsample};
  for (int i : order) {
    const TreeNode& n = tree.nodes[size_t(i)];
    if (n.kind == FrameKind::kReference) continue;
    PW_TRY_ASSIGN(Pixels8 img, images(n.view));
    if (img.width != camera.width || img.height != camera.height || img.channels != 3)
      return core::Fail("view ", std::to_string(n.view), ": image is ", std::to_string(img.width),
                        "x", std::to_string(img.height), ", the camera ",
                        std::to_string(camera.width), "x", std::to_string(camera.height));
    const std::string where = "node " + std::to_string(i);
    Pixels8 dec;
    if (n.kind == FrameKind::kIntra) {
      PW_TRY_ASSIGN(frames[size_t(i)], EncodeIntra(img, options.coding));
      PW_TRY_ASSIGN(dec, DecodeIntra(frames[size_t(i)].data(), frames[size_t(i)].size(),
                                     camera.width, camera.height, options.coding, where));
      sum.intra++;
      sum.intra_bytes += frames[size_t(i)].size();
    } else {
      const int ref = n.reference;
      const Pixels8& ref_img = decoded_intra[size_t(owner(ref))];
      const Pose& target = index.nodes[size_t(i)].pose;
      const Pixels8 pred = Warp(camera, ref_img, index.nodes[size_t(ref)].pose, target,
                                ProxyPoints(camera, target, proxy));
      PW_TRY_ASSIGN(frames[size_t(i)], EncodeResidual(img, pred, options.coding));
      PW_TRY_ASSIGN(dec, DecodeResidual(frames[size_t(i)].data(), frames[size_t(i)].size(), pred,
                                        options.coding, where));
      sum.predicted++;
      sum.predicted_bytes += frames[size_t(i)].size();
    }
    psnr_sum += CappedPsnr(dec, img);
    PW_TRY_ASSIGN(auto fj, image::EncodeJpeg(img, flat));
    PW_TRY_ASSIGN(auto fd, image::DecodeJpeg(fj.data(), fj.size(), 3, where));
    sum.flat_bytes += fj.size();
    flat_sum += CappedPsnr(fd, img);
    if (n.kind == FrameKind::kIntra) decoded_intra[size_t(i)] = std::move(dec);
    ++done;
    if (options.progress) options.progress({"coding", done, sum.distinct, "images"});
  }
  sum.soi_psnr = psnr_sum / double(std::max<uint64_t>(done, 1));
  sum.flat_psnr = flat_sum / double(std::max<uint64_t>(done, 1));
  h.flat_bytes = sum.flat_bytes;
  h.flat_psnr = sum.flat_psnr;
  h.soi_psnr = sum.soi_psnr;
  sum.coding_seconds = Seconds(t1);
  sum.seconds = Seconds(t0);
  return sum;
}

core::Result<BuildSummary> BuildSoi(const std::string& capture_path, const std::string& out_path,
                                    const BuildOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  PW_TRY_ASSIGN(Capture cap, ReadCapture(capture_path));
  if (cap.views.empty()) return core::Fail(capture_path, ": no views");
  if (cap.proxy.empty()) return core::Fail(capture_path, ": no proxy mesh (needed to warp images)");
  const std::string mesh_path = ResolvePath(capture_path, cap.proxy);
  PW_TRY_ASSIGN(io::Mesh mesh, io::ReadMesh(mesh_path));
  auto proxy = Proxy::Build(mesh.vertices, mesh.faces);
  if (!proxy) return core::Fail(mesh_path, ": ", proxy.error().message);
  std::vector<Pose> poses;
  for (const auto& v : cap.views) poses.push_back({v.position, v.heading});
  ImageFn images = [&](int view) -> core::Result<Pixels8> {
    const std::string path = ResolvePath(capture_path, cap.views[size_t(view)].image);
    PW_TRY_ASSIGN(image::Image rgba, image::ReadImage(path));
    Pixels8 px;
    px.width = rgba.width;
    px.height = rgba.height;
    px.channels = 3;
    px.data.resize(size_t(rgba.width) * size_t(rgba.height) * 3);
    for (size_t i = 0, n = size_t(rgba.width) * size_t(rgba.height); i < n; ++i)
      for (int c = 0; c < 3; ++c) px.data[i * 3 + size_t(c)] = rgba.rgba[i * 4 + size_t(c)];
    if (px.width != cap.camera.width || px.height != cap.camera.height)
      return core::Fail(path, ": image is ", std::to_string(px.width), "x",
                        std::to_string(px.height), ", the capture's camera ",
                        std::to_string(cap.camera.width), "x", std::to_string(cap.camera.height));
    return px;
  };
  SoiIndex index;
  std::vector<std::vector<uint8_t>> frames;
  auto sum = EncodeSoi(cap.camera, poses, images, *proxy, options, index, frames);
  if (!sum) return core::Fail(capture_path, ": ", sum.error().message);
  PW_TRY(WriteSoi(out_path, std::move(index), frames));
  std::error_code ec;
  sum->file_bytes = std::filesystem::file_size(out_path, ec);
  sum->seconds = Seconds(t0);
  return sum;
}

}  // namespace pw::soi
