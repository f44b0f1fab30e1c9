// Scene files: every shipped scene parses (also under a comma-decimal locale), errors name the
// file, the element and the line.
#include "acquisition/scene.h"

#include "acquisition/bias.h"
#include "acquisition/intensity_tools.h"

#include <gtest/gtest.h>

#include <locale.h>
#include <algorithm>
#include <array>
#include <clocale>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "acquisition_test_util.h"

namespace pw::prep {
namespace {

std::vector<std::string> ShippedScenes() {
  std::vector<std::string> out;
  for (const auto& e :
       std::filesystem::directory_iterator(std::string(PW_SOURCE_DIR) + "/config/scenes"))
    if (e.path().extension() == ".toml") out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

void CheckShippedScenes() {
  auto files = ShippedScenes();
  ASSERT_GE(files.size(), 4u);
  for (const auto& f : files) {
    auto s = sim::LoadScene(f);
    ASSERT_TRUE(s.ok()) << s.error().message;
    EXPECT_FALSE(s->objects.empty()) << f;
    // Every scene acquires something: scanner stations or an omnidirectional capture path.
    EXPECT_TRUE(!s->stations.empty() || s->has_omni) << f;
    for (const auto& o : s->objects) EXPECT_FALSE(o.bounds.empty()) << f << ": " << o.name;
  }
}

TEST(Scene, EveryShippedSceneParses) { CheckShippedScenes(); }

TEST(Scene, ShippedScenesParseUnderCommaDecimalLocale) {
  const char* found = nullptr;
  for (const char* name :
       {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "fr_FR.utf8", "nl_NL.UTF-8", "ru_RU.UTF-8"})
    if (std::setlocale(LC_ALL, name)) {
      found = name;
      break;
    }
  if (!found)
    GTEST_SKIP() << "no comma-decimal locale installed (tried de_DE, fr_FR, nl_NL, ru_RU; e.g. "
                    "localedef -i de_DE -f UTF-8 DIR/de_DE.UTF-8 and run with LOCPATH=DIR)";
  ASSERT_EQ(std::localeconv()->decimal_point[0], ',') << found;
  CheckShippedScenes();
  // The bias table and the histogram CSV are locale-free too.
  BiasTable t;
  t.bias[3] = 0.0125;
  t.plane_rms = 1.5e-3;
  auto back = ParseBiasTable(FormatBiasTable(t), "t.table");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->bias[3], 0.0125);
  EXPECT_EQ(back->plane_rms, 1.5e-3);
  Histogram h;
  h.counts[128] = 3;
  EXPECT_NE(HistogramCsv(h).find("\n128,0.5019608,3\n"), std::string::npos);
  auto s = sim::LoadScene(std::string(PW_SOURCE_DIR) + "/config/scenes/office.toml");
  std::setlocale(LC_ALL, "C");
  ASSERT_TRUE(s.ok());
  EXPECT_DOUBLE_EQ(s->stations[0].h_step_deg, 0.75);
}

TEST(Scene, OfficeContents) {
  auto s = sim::LoadScene(std::string(PW_SOURCE_DIR) + "/config/scenes/office.toml");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->name, "office");
  EXPECT_EQ(s->stations.size(), 3u);
  EXPECT_EQ(s->cameras.size(), 3u);
  EXPECT_EQ(s->stations[0].preset, "deltasphere3000");
  EXPECT_DOUBLE_EQ(s->stations[0].max_range, 12.0);
  EXPECT_DOUBLE_EQ(s->stations[0].accuracy, 0.0127);
  bool mesh = false, texture = false;
  for (const auto& o : s->objects) {
    mesh |= o.type == "mesh";
    texture |= o.material.pattern == sim::Material::Pattern::kTexture;
  }
  EXPECT_TRUE(mesh);
  EXPECT_TRUE(texture);
  ASSERT_NE(s->Find(sim::EffectType::kIntensityBias), nullptr);
  EXPECT_DOUBLE_EQ(s->Find(sim::EffectType::kIntensityBias)->Bias(125), 0.01);
  // Total rays: keep the demo small (~100-300k points).
  uint64_t rays = 0;
  for (const auto& st : s->stations) rays += uint64_t(st.strips()) * st.samples_per_strip();
  EXPECT_LT(rays, 400000u);
  EXPECT_GT(rays, 100000u);
}

void ExpectError(const std::string& text, const std::string& needle) {
  auto s = sim::ParseScene(text, "bad.toml", std::string(PW_SOURCE_DIR) + "/config/scenes");
  ASSERT_FALSE(s.ok()) << "accepted:\n" << text;
  EXPECT_NE(s.error().message.find(needle), std::string::npos) << s.error().message;
  EXPECT_EQ(s.error().message.rfind("bad.toml", 0), 0u) << s.error().message;
  EXPECT_EQ(s.error().message.find('\n'), std::string::npos) << s.error().message;
}

TEST(Scene, ErrorsNameTheProblem) {
  const std::string st = "[[station]]\nposition = [0, 0, 0]\n";
  ExpectError("[scene\n", "line 1");
  ExpectError("[[object]]\ntype = \"cube\"\n", "unknown object type 'cube'");
  ExpectError("[[object]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\ncolour = [1, 2, 3]\n",
              "(line 5): 'colour': unknown key");
  ExpectError("[[object]]\ntype = \"sphere\"\ncenter = [0, 0]\nradius = 1\n", "'center'");
  ExpectError("[[object]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1\n",
              "'radius': must be positive");
  ExpectError("[[object]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\n",
              "missing required key 'radius'");
  ExpectError("[[object]]\ntype = \"plane\"\norigin = [0, 0, 0]\nu = [1, 0, 0]\nv = [1, 1, 0]\n",
              "perpendicular");
  ExpectError("[[object]]\ntype = \"mesh\"\nfile = \"missing.obj\"\n", "cannot open mesh");
  ExpectError(
      "[[object]]\ntype = \"plane\"\norigin = [0, 0, 0]\nu = [1, 0, 0]\nv = [0, 1, 0]\ntexture = "
      "\"nope.png\"\n",
      "'texture'");
  ExpectError(st + "hfov_deg = 400\n", "'hfov_deg'");
  ExpectError(st + "preset = \"faro\"\n", "unknown preset 'faro'");
  ExpectError(st + "h_step_deg = 0\n", "'h_step_deg'");
  ExpectError(st + "min_range = 5\nmax_range = 2\n", "min_range < max_range");
  ExpectError("[[station]]\nyaw_deg = 3\n", "missing required key 'position'");
  ExpectError("[[station]]\nname = \"../evil\"\nposition = [0, 0, 0]\n",
              "'name': '../evil' must be");
  ExpectError("[[camera]]\nposition = [0, 0, 0]\n", "needs look_at or quaternion");
  ExpectError("[[camera]]\nposition = [0, 0, 0]\nlook_at = [0, 0, 5]\n", "parallel");
  ExpectError("[[effect]]\ntype = \"rain\"\n", "unknown effect 'rain'");
  ExpectError("[[effect]]\ntype = \"dropout\"\nrate = 1.5\n", "'rate': must be in [0, 1]");
  ExpectError("[[effect]]\ntype = \"range_noise\"\nsigma = \"big\"\n",
              "'sigma': expected a finite number");
  ExpectError("[[effect]]\ntype = \"range_noise\"\nobjects = [\"ghost\"]\n",
              "no object named 'ghost'");
  ExpectError("[[effect]]\ntype = \"intensity_bias\"\nkind = \"table\"\npoints = [[300, 0.1]]\n",
              "'points'");
  ExpectError("planets = 3\n", "unknown top-level key 'planets'");
  ExpectError("[scene]\nversion = 2\n", "'version': scene format version 2 is not supported");
  ExpectError("object = 3\n", "[[object]]");
  ExpectError(
      "[[object]]\nname = \"a\"\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n"
      "[[object]]\nname = \"a\"\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n",
      "used twice");
}

TEST(Scene, MeshLoaders) {
  std::vector<std::array<double, 6>> uv;
  auto obj = sim::LoadMesh(std::string(PW_SOURCE_DIR) + "/config/scenes/meshes/chair.obj", &uv);
  ASSERT_TRUE(obj.ok()) << obj.error().message;
  EXPECT_EQ(obj->size(), 6u * 12u);
  auto ply = sim::LoadMesh(std::string(PW_SOURCE_DIR) + "/config/scenes/meshes/plant.ply", nullptr);
  ASSERT_TRUE(ply.ok()) << ply.error().message;
  EXPECT_EQ(ply->size(), 16u);
  // Binary PLY and a bad index.
  auto dir = std::filesystem::temp_directory_path();
  std::string bin =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  float v[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  bin.append(reinterpret_cast<const char*>(v), sizeof v);
  unsigned char n = 3;
  int idx[3] = {0, 1, 2};
  bin.append(reinterpret_cast<const char*>(&n), 1);
  bin.append(reinterpret_cast<const char*>(idx), sizeof idx);
  std::string p = (dir / "pw_tri.ply").string();
  { std::ofstream(p, std::ios::binary) << bin; }
  auto tri = sim::LoadMesh(p, nullptr);
  ASSERT_TRUE(tri.ok()) << tri.error().message;
  ASSERT_EQ(tri->size(), 1u);
  EXPECT_EQ((*tri)[0].b.x, 1.0);
  { std::ofstream(p, std::ios::binary) << bin.substr(0, bin.size() - 4); }
  EXPECT_FALSE(sim::LoadMesh(p, nullptr).ok());
  std::string o = (dir / "pw_bad.obj").string();
  { std::ofstream(o) << "v 0 0 0\nv 1 0 0\nf 1 2 3\n"; }
  auto bad = sim::LoadMesh(o, nullptr);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("line 3"), std::string::npos) << bad.error().message;
  std::filesystem::remove(p);
  std::filesystem::remove(o);
}

TEST(Scene, StationGridIsCentredAndStepExact) {
  sim::Station s;
  s.hfov_deg = 90;
  s.h_step_deg = 1;
  s.vfov_deg = 10;
  s.v_step_deg = 0.5;
  EXPECT_EQ(s.strips(), 90);
  EXPECT_EQ(s.samples_per_strip(), 20);
  EXPECT_NEAR(s.Theta(1) - s.Theta(0), 3.14159265358979 / 180, 1e-15);
  EXPECT_NEAR(s.Theta(0) + s.Theta(89), 0.0, 1e-15);
  EXPECT_NEAR(s.Phi(0) + s.Phi(19), 0.0, 1e-15);
  s.hfov_deg = 360;
  s.theta_center_deg = 180;
  for (int j = 0; j < s.strips(); ++j) {
    EXPECT_GT(s.Theta(j), -3.14159265358979324);
    EXPECT_LE(s.Theta(j), 3.14159265358979324);
  }
}

}  // namespace
}  // namespace pw::prep
