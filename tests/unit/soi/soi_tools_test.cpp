// pw-prep soi-build / soi-verify / soi-info on a capture written to disk (box room images as PNG,
// the box as a PLY proxy).
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <nlohmann/json.hpp>

#include "image/image.h"
#include "soi/capture.h"
#include "synthetic_room.h"

namespace pw::soi {
namespace {

const std::string kPwPrep = std::string(PW_BINARY_DIR) + "/bin/pw-prep";
const std::string kPwServer = std::string(PW_BINARY_DIR) + "/bin/pw-server";

struct ToolRun {
  int rc = 0;
  std::string out;
};

ToolRun Exec(const std::string& args, const std::string& tool = kPwPrep) {
  ToolRun r;
  FILE* p = popen((tool + " " + args + " 2>&1").c_str(), "r");
  if (!p) return {-1, "popen failed"};
  std::array<char, 4096> buf{};
  size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  r.rc = pclose(p);
  return r;
}

std::string WriteCaptureDir() {
  const auto dir = std::filesystem::temp_directory_path() / "pw_soi_tools_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "images");
  const test::Room room;
  Capture cap;
  cap.camera = {OmniModel::kCatadioptric, 64, 64};
  cap.proxy = "room.ply";
  {
    std::ofstream ply(dir / "room.ply");
    const auto v = room.Vertices();
    const auto f = room.Faces();
    ply << "ply\nformat ascii 1.0\nelement vertex " << v.size()
        << "\nproperty double x\nproperty double y\nproperty double z\nelement face " << f.size()
        << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (const auto& p : v) ply << p.x << " " << p.y << " " << p.z << "\n";
    for (const auto& t : f) ply << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  }
  int k = 0;
  for (const auto& pose : test::GridPoses(5, 4, 1.2, 1.0, 0.15)) {
    const Pixels8 px = room.Render(cap.camera, pose);
    image::Image img(px.width, px.height);
    for (size_t i = 0; i < size_t(px.width) * size_t(px.height); ++i) {
      for (int c = 0; c < 3; ++c) img.rgba[i * 4 + size_t(c)] = px.data[i * 3 + size_t(c)];
      img.rgba[i * 4 + 3] = 255;
    }
    CaptureView v;
    v.image = "images/" + std::to_string(k++) + ".png";
    v.position = pose.position;
    v.heading = pose.heading;
    EXPECT_TRUE(image::WritePng((dir / v.image).string(), img));
    cap.views.push_back(v);
  }
  EXPECT_TRUE(WriteCapture((dir / "capture.json").string(), cap));
  return dir.string();
}

TEST(SoiTools, BuildVerifyInfoAndOneLineErrors) {
  ASSERT_TRUE(std::filesystem::exists(kPwPrep)) << kPwPrep << " is not built";
  const std::string dir = WriteCaptureDir();
  const std::string soi = dir + "/room.soi";
  ToolRun r = Exec("soi-build " + dir + "/capture.json -o " + soi + " --json");
  ASSERT_EQ(r.rc, 0) << r.out;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["distinct_viewpoints"].get<int>(), 20);
  EXPECT_EQ(j["nodes"].get<int>(), 39);
  EXPECT_GT(j["flat_jpeg_bytes"].get<double>(), 0);
  r = Exec("soi-verify " + soi);
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("20 frames decoded"), std::string::npos) << r.out;
  r = Exec("soi-info " + soi + " --json");
  ASSERT_EQ(r.rc, 0) << r.out;
  auto info = nlohmann::json::parse(r.out);
  EXPECT_EQ(info["nodes"], j["nodes"]);
  EXPECT_EQ(info["file_bytes"], j["file_bytes"]);
  EXPECT_EQ(info["i_frames"].get<int>() + info["p_frames"].get<int>(), 20);
  EXPECT_NEAR(info["ratio_to_flat"].get<double>(), j["ratio_to_flat"].get<double>(), 1e-12);
  r = Exec("soi-build " + dir + "/capture.json -o " + dir + "/lossless.soi --lossless");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_EQ(Exec("soi-verify " + dir + "/lossless.soi").rc, 0);

  // Truncated: one line naming the file, non-zero exit.
  std::string bytes;
  {
    std::ifstream in(soi, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::string bad = dir + "/bad.soi";
  std::ofstream(bad, std::ios::binary) << bytes.substr(0, bytes.size() - 100);
  r = Exec("soi-verify " + bad);
  EXPECT_NE(r.rc, 0);
  EXPECT_EQ(r.out, "pw-prep: " + bad + ": truncated: " + std::to_string(bytes.size() - 100) +
                       " bytes, the header says " + std::to_string(bytes.size()) + "\n");
  bytes[bytes.size() - 3] ^= 0x55;
  std::ofstream(bad, std::ios::binary | std::ios::trunc) << bytes;
  r = Exec("soi-verify " + bad);
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.out.find(bad + ": node "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("frame checksum mismatch"), std::string::npos) << r.out;
  r = Exec("soi-build " + dir + "/missing.json -o " + dir + "/x.soi");
  EXPECT_NE(r.rc, 0);
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.soi"));

  // pw-server --standalone --soi: a walk through the room to PNG frames and statistics.
  ASSERT_TRUE(std::filesystem::exists(kPwServer)) << kPwServer << " is not built";
  std::ofstream(dir + "/walk.path") << "pwpath 1\n0 1.3 1.1 1.5 0.5 0.5 -0.5 -0.5 60\n"
                                       "1 1.7 1.4 1.5 0.5 0.5 -0.5 -0.5 60\n";
  r = Exec("--standalone --soi " + soi + " --path " + dir + "/walk.path --out " + dir +
               "/frames --fps 4 --width 80 --height 60 --json",
           kPwServer);
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary["frames"].get<int>(), 5);
  EXPECT_EQ(summary["cache"], "thread");
  EXPECT_EQ(summary["frames_without_triangle"].get<int>(), 0);
  EXPECT_TRUE(std::filesystem::exists(dir + "/frames/frame_00004.png"));
  std::ifstream stats(dir + "/frames/stats.json");
  const auto frames = nlohmann::json::parse(stats);
  ASSERT_EQ(frames.size(), 5u);
  for (const auto& f : frames) {
    EXPECT_GE(f["quality_ratio"].get<double>(), 1.0);
    EXPECT_EQ(f["images"].get<int>(), 3);  // the path stays inside the viewpoints' hull
    EXPECT_TRUE(f["triangle"].get<bool>());
  }
  // --soi-sync: one update per frame on the render thread; a throttled disk only slows it.
  r = Exec("--standalone --soi " + soi + " --path " + dir + "/walk.path --out " + dir +
               "/frames-sync --fps 4 --width 80 --height 60 --no-png --soi-sync "
               "--soi-read-mbps 50 --json",
           kPwServer);
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto sync = nlohmann::json::parse(r.out);
  EXPECT_EQ(sync["cache"], "sync");
  EXPECT_EQ(sync["frames"].get<int>(), 5);
  EXPECT_EQ(sync["frames_without_triangle"].get<int>(), 0);
  EXPECT_GT(sync["bytes_read"].get<int64_t>(), 0);
  r = Exec("--standalone --soi " + bad + " --path " + dir + "/walk.path --out " + dir + "/frames",
           kPwServer);
  EXPECT_NE(r.rc, 0);
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << r.out;
  EXPECT_NE(r.out.find(bad + ": node "), std::string::npos) << r.out;
}

}  // namespace
}  // namespace pw::soi
