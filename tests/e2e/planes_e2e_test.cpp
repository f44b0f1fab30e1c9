// End-to-end `pw-prep planes` (docs/tools/planes.md): the real build/bin/pw-prep simulates the
// building-facade scene, builds its model with oct-gen and its hybrid layer with planes --json;
// the summary agrees with the layer it wrote, `info` reports it per level, `oct-verify` checks it
// (and fails on a damaged atlas, as `pw-server --hybrid` does), `pw-server --standalone --hybrid`
// draws its quads, and a missing model is a one-line error.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <nlohmann/json.hpp>

#include "octree/model.h"
#include "planes/layer.h"

namespace pw::planes {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const std::string& path) {
  std::ifstream f(path);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

TEST(PlanesE2E, SimulatedFacadeModelGetsAHybridLayer) {
  const std::string dir =
      (fs::temp_directory_path() / ("pw-planes-e2e-" + std::to_string(::getpid()))).string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string prep = std::string(PW_BINARY_DIR) + "/bin/pw-prep";
  const std::string scene = std::string(PW_SOURCE_DIR) + "/config/scenes/utm-site.toml";
  const std::string model = dir + "/model", err = dir + "/err.txt", out = dir + "/planes.json";
  auto run = [&](const std::string& cmd) { return std::system((cmd + " 2> " + err).c_str()); };
  ASSERT_EQ(run(prep + " simulate " + scene + " -o " + dir + "/sim --no-photos > /dev/null"), 0)
      << Slurp(err);
  ASSERT_EQ(
      run(prep + " oct-gen " + dir + "/sim/*.rtpi -o " + model + " --capacity 5000 > /dev/null"), 0)
      << Slurp(err);
  ASSERT_EQ(run(prep + " planes " + model + " --json > " + out), 0) << Slurp(err);
  const auto j = nlohmann::json::parse(Slurp(out));
  auto m = octree::Model::Open(model);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(j["input_points"].get<uint64_t>(), m->metadata().total_points);
  EXPECT_EQ(j["nodes"].get<uint64_t>(), m->nodes().size());
  auto l = ReadLayer(model + "/hybrid");
  ASSERT_TRUE(l.ok()) << l.error().message;
  EXPECT_TRUE(CheckLayerMatchesModel(*l, *m, model + "/hybrid/hybrid.bin").ok());
  // The per-level table sums to the layer's records.
  uint64_t quads = 0, remaining = 0, simplified = 0, texels = 0;
  for (const auto& n : l->nodes) {
    quads += n.quads;
    remaining += n.remaining;
    simplified += n.simplified;
    texels += n.texels;
  }
  uint64_t lq = 0, lr = 0, ls = 0, lt = 0;
  for (const auto& lv : j["levels"]) {
    lq += lv["quads"].get<uint64_t>();
    lr += lv["remaining_points"].get<uint64_t>();
    ls += lv["simplified_points"].get<uint64_t>();
    lt += lv["texels"].get<uint64_t>();
  }
  EXPECT_EQ(lq, quads);
  EXPECT_EQ(lr, remaining);
  EXPECT_EQ(ls, simplified);
  EXPECT_EQ(lt, texels);
  EXPECT_EQ(j["quads"].get<uint64_t>(), quads);
  // Walls, roof and ground are planes: most simplified points are replaced by quads.
  EXPECT_GT(quads, 0u);
  EXPECT_LT(remaining, simplified / 2);
  for (size_t a = 0; a < l->atlases.size(); ++a)
    EXPECT_TRUE(VerifyAtlasFile(model + "/hybrid", *l, a).ok());
  for (const char* k : {"clustering", "planes", "textures", "writing"})
    EXPECT_GE(j["seconds"][k].get<double>(), 0.0) << k;

  // info reports the layer per level, oct-verify checks it; pw-server draws it.
  ASSERT_EQ(run(prep + " info " + model + " --json > " + dir + "/info.json"), 0) << Slurp(err);
  const auto info = nlohmann::json::parse(Slurp(dir + "/info.json"));
  ASSERT_TRUE(info.contains("hybrid")) << info.dump();
  EXPECT_TRUE(info["hybrid"]["ok"].get<bool>());
  EXPECT_FALSE(info["hybrid"]["stale"].get<bool>());
  uint64_t iq = 0, ir = 0, is = 0, it = 0;
  for (const auto& lv : info["hybrid"]["levels"]) {
    iq += lv["quads"].get<uint64_t>();
    ir += lv["remaining_points"].get<uint64_t>();
    is += lv["simplified_points"].get<uint64_t>();
    it += lv["texels"].get<uint64_t>();
  }
  EXPECT_EQ(iq, quads);
  EXPECT_EQ(ir, remaining);
  EXPECT_EQ(is, simplified);
  EXPECT_EQ(it, texels);
  ASSERT_EQ(run(prep + " oct-verify " + model + " > " + dir + "/verify.txt"), 0) << Slurp(err);
  EXPECT_NE(Slurp(dir + "/verify.txt").find("hybrid layer"), std::string::npos);
  const std::string server = std::string(PW_BINARY_DIR) + "/bin/pw-server";
  if (fs::exists(server)) {
    ASSERT_EQ(run(server + " --standalone --model " + model + " --orbit 2 --width 96 --height 72 " +
                  "--hybrid --no-png --out " + dir + "/frames > /dev/null"),
              0)
        << Slurp(err);
    const auto frames = nlohmann::json::parse(Slurp(dir + "/frames/stats.json"));
    ASSERT_EQ(frames.size(), 2u);
    for (const auto& f : frames) EXPECT_GT(f["quads_drawn"].get<uint64_t>(), 0u);
  }
  // A damaged atlas: oct-verify fails with a line naming it, pw-server --hybrid refuses.
  ASSERT_FALSE(l->atlases.empty());
  const std::string atlas = model + "/hybrid/" + l->AtlasFile(0);
  {
    std::fstream f(atlas, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(40);
    f.put(char(0x5a));
  }
  EXPECT_NE(run(prep + " oct-verify " + model + " > /dev/null"), 0);
  EXPECT_NE(Slurp(err).find(l->AtlasFile(0)), std::string::npos) << Slurp(err);
  if (fs::exists(server)) {
    EXPECT_NE(run(server + " --standalone --model " + model +
                  " --orbit 1 --hybrid --no-png --out " + dir + "/frames2 > /dev/null"),
              0);
    EXPECT_NE(Slurp(err).find(l->AtlasFile(0)), std::string::npos) << Slurp(err);
  }

  // After oct-add the layer is stale: oct-verify notes it (and passes), pw-server refuses it.
  ASSERT_EQ(run(prep + " planes " + model + " > /dev/null"), 0) << Slurp(err);
  ASSERT_EQ(run(prep + " oct-add " + model + " " + dir + "/sim/*.rtpi > /dev/null"), 0)
      << Slurp(err);
  ASSERT_EQ(run(prep + " oct-verify " + model + " > " + dir + "/verify2.txt"), 0) << Slurp(err);
  EXPECT_NE(Slurp(dir + "/verify2.txt").find("stale"), std::string::npos)
      << Slurp(dir + "/verify2.txt");
  if (fs::exists(server)) {
    EXPECT_NE(run(server + " --standalone --model " + model +
                  " --orbit 1 --hybrid --no-png --out " + dir + "/frames3 > /dev/null"),
              0);
    const std::string msg3 = Slurp(err);
    EXPECT_NE(msg3.find("hybrid.bin"), std::string::npos) << msg3;
    EXPECT_EQ(std::count(msg3.begin(), msg3.end(), '\n'), 1) << msg3;
  }

  const std::string missing = dir + "/no-such-model";
  EXPECT_NE(run(prep + " planes " + missing), 0);
  const std::string msg = Slurp(err);
  EXPECT_NE(msg.find(missing), std::string::npos) << msg;
  EXPECT_EQ(std::count(msg.begin(), msg.end(), '\n'), 1) << msg;
  EXPECT_FALSE(fs::exists(missing));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pw::planes
