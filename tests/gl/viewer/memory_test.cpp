// A model about ten times larger than the node cache renders a camera path correctly (every
// frame equals the same frame rendered with a cache holding the whole model), while the
// process's peak memory stays within the cache budget plus one frame's nodes plus a stated
// constant (docs/architecture-viewer.md, "Memory").
#include <gtest/gtest.h>
#include <malloc.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "octree/model.h"
#include "scene.h"
#include "viewer/camera_path.h"
#include "viewer/frame_renderer.h"

namespace pw::viewer {
namespace {

uint64_t StatusField(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  size_t n = std::strlen(key);
  while (std::getline(in, line))
    if (line.compare(0, n, key) == 0) return std::stoull(line.substr(n)) * 1024;
  return 0;
}

bool ResetPeak() {
  std::ofstream f("/proc/self/clear_refs");
  f << "5";
  f.flush();
  return bool(f);
}

constexpr uint64_t kConstant = 12ull << 20;  // the stated constant: threads, framebuffers, slack

TEST(ViewerMemory, ModelTenTimesTheCacheRendersCorrectlyInBoundedMemory) {
  std::string dir = test::TempDir("memory");
  std::string model = dir + "/model";
  ASSERT_TRUE(test::BuildScene(model, test::IndoorScene(3'000'000), 4000, 32ull << 20).ok());
  uint64_t model_bytes = 0, points = 0, longest_chain = 0, biggest_node = 0;
  core::Box3d bounds;
  {
    auto m = octree::Model::Open(model);
    ASSERT_TRUE(m.ok()) << m.error().message;
    bounds = m->metadata().bounds;
    for (size_t i = 0; i < m->nodes().size(); ++i) {
      const auto& n = m->nodes()[i];
      points += n.point_count;
      uint64_t sum = 0;
      for (int32_t k = int32_t(i); k >= 0; k = m->nodes()[size_t(k)].parent)
        sum += m->nodes()[size_t(k)].point_count;
      longest_chain = std::max(longest_chain, sum);
    }
    auto probe = m->ReadNode(0);
    ASSERT_TRUE(probe.ok());
    double per_point = double(probe->bytes()) / double(std::max<size_t>(1, probe->size()));
    model_bytes = uint64_t(per_point * double(points));
    for (const auto& n : m->nodes())
      biggest_node = std::max(biggest_node, uint64_t(per_point * double(n.point_count)));
  }
  RenderSettings s;
  s.backend = "cpu";
  s.width = 160;
  s.height = 120;
  s.visibility = "plp";
  s.point_budget = 150'000;
  s.complete = true;
  s.cache_bytes = model_bytes / 10;
  const uint64_t frame_bytes =
      uint64_t(double(s.point_budget + longest_chain) * double(model_bytes) / double(points));
  auto path = OrbitPath(bounds, 24, 30, 1.0);
  ASSERT_TRUE(path.ok());
  auto render_all = [&](const RenderSettings& rs, std::vector<std::vector<uint8_t>>* ids,
                        uint64_t* read) {
    auto r = CreateFrameRenderer(model, rs);
    ASSERT_TRUE(r.ok()) << r.error().message;
    for (int i = 0; i < 24; ++i) {
      core::View v = path->ViewAt(i / 30.0, 160.0 / 120, 0.05, 500);
      (*r)->SetTime(i / 30.0);
      auto st = (*r)->Render(v, v.frustum());
      ASSERT_TRUE(st.ok()) << st.error().message;
      EXPECT_EQ(st->nodes_missing, 0u);
      *read += st->bytes_read;
      auto img = (*r)->ReadIds();
      ASSERT_TRUE(img.ok());
      ids->push_back(img->rgba);
    }
  };
  malloc_trim(0);
  if (!ResetPeak()) GTEST_SKIP() << "cannot reset the peak RSS (/proc/self/clear_refs)";
  const uint64_t base = StatusField("VmRSS:");
  std::vector<std::vector<uint8_t>> small_ids, big_ids;
  uint64_t small_read = 0, big_read = 0;
  render_all(s, &small_ids, &small_read);
  const uint64_t peak = StatusField("VmHWM:");
  const uint64_t bound = s.cache_bytes + frame_bytes + 3 * biggest_node + kConstant;
  std::printf(
      "model %.1f MB, cache %.1f MB, frame %.1f MB, peak - base %.1f MB, bound %.1f MB, read %.1f "
      "MB\n",
      model_bytes / 1e6, s.cache_bytes / 1e6, frame_bytes / 1e6, (peak - base) / 1e6, bound / 1e6,
      small_read / 1e6);
  EXPECT_LE(peak - base, bound);
  EXPECT_GT(small_read, s.cache_bytes);  // the path really streamed more than the cache holds
  RenderSettings b = s;
  b.cache_bytes = 4 * model_bytes;
  render_all(b, &big_ids, &big_read);
  ASSERT_EQ(small_ids.size(), big_ids.size());
  for (size_t i = 0; i < small_ids.size(); ++i)
    EXPECT_EQ(small_ids[i], big_ids[i]) << "frame " << i;
  EXPECT_LT(big_read, small_read);  // the small cache re-read evicted nodes
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pw::viewer
