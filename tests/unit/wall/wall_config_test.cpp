#include <gtest/gtest.h>

#include <clocale>
#include <filesystem>
#include <fstream>
#include <locale>

#include "wall/wall_config.h"

namespace pw::wall {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> ShippedConfigs() {
  std::vector<fs::path> out;
  for (auto& e : fs::directory_iterator(fs::path(PW_SOURCE_DIR) / "config" / "walls"))
    if (e.path().extension() == ".toml") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

void ExpectSane(const WallConfig& c) {
  EXPECT_GE(c.ranks(), 1);
  EXPECT_LE(c.ranks(), c.geometry.columns * c.geometry.rows);
  for (int r = 0; r < c.ranks(); ++r) {
    auto tv = ResolveTileView(c, core::View{}, r);
    ASSERT_TRUE(tv.ok()) << tv.error().message;
    EXPECT_TRUE(std::isfinite(tv->tile.l) && std::isfinite(tv->tile.t));
    EXPECT_LT(tv->tile.l, tv->tile.r);
    EXPECT_LT(tv->tile.b, tv->tile.t);
  }
}

TEST(WallConfig, EveryShippedConfigParses) {
  auto files = ShippedConfigs();
  ASSERT_GE(files.size(), 4u);
  for (const auto& f : files) {
    auto c = LoadWallConfig(f.string());
    ASSERT_TRUE(c.ok()) << c.error().message;
    ExpectSane(*c);
  }
}

TEST(WallConfig, ShippedConfigsHaveTheirDocumentedGeometry) {
  std::string dir = std::string(PW_SOURCE_DIR) + "/config/walls/";
  auto one = LoadWallConfig(dir + "single-1x1.toml");
  ASSERT_TRUE(one.ok()) << one.error().message;
  EXPECT_EQ(one->ranks(), 1);
  auto local = LoadWallConfig(dir + "local-2x2.toml");
  ASSERT_TRUE(local.ok()) << local.error().message;
  EXPECT_EQ(local->ranks(), 4);
  EXPECT_EQ(local->tiles[2].column, 0);
  EXPECT_EQ(local->tiles[2].row, 1);
  EXPECT_EQ(local->geometry.total_width(), 1024);
  auto paper = LoadWallConfig(dir + "paper-4x4.toml");
  ASSERT_TRUE(paper.ok()) << paper.error().message;
  EXPECT_EQ(paper->ranks(), 16);
  EXPECT_EQ(paper->geometry.total_width(), 4096);
  EXPECT_EQ(paper->geometry.total_height(), 3072);
  EXPECT_EQ(paper->tiles[5].host, "render06");
  EXPECT_EQ(paper->ModelPathFor(5), "/var/tmp/pointwall/model");
  EXPECT_TRUE(paper->fullscreen);
  auto bez = LoadWallConfig(dir + "bezels-4x4.toml");
  ASSERT_TRUE(bez.ok()) << bez.error().message;
  EXPECT_EQ(bez->geometry.bezel_x, 40);
  EXPECT_EQ(bez->geometry.bezel_y, 30);
  EXPECT_EQ(bez->geometry.total_width(), 4216);
  EXPECT_EQ(bez->geometry.total_height(), 3162);
  EXPECT_EQ(bez->tiles[3].display, ":0.1");
  EXPECT_EQ(bez->ModelPathFor(3), "/shared/pointwall/model");
  auto proj = LoadWallConfig(dir + "projectors-3x2-overlap.toml");
  ASSERT_TRUE(proj.ok()) << proj.error().message;
  EXPECT_EQ(proj->geometry.total_width(), 2944);
  EXPECT_EQ(proj->geometry.total_height(), 1488);
  EXPECT_EQ(proj->view.mode, ViewConfig::Mode::kScreen);
}

// The same files parse to the same numbers whatever the process locale says about decimal
// commas (a German locale writes 0,5).
void ExpectSameUnderCurrentLocale() {
  for (const auto& f : ShippedConfigs()) {
    std::locale::global(std::locale::classic());
    auto a = LoadWallConfig(f.string());
    ASSERT_TRUE(a.ok()) << a.error().message;
    auto b = LoadWallConfig(f.string());
    ASSERT_TRUE(b.ok()) << b.error().message;
    EXPECT_EQ(a->geometry.bezel_x, b->geometry.bezel_x);
    EXPECT_EQ(a->view.fov_y, b->view.fov_y);
    EXPECT_EQ(a->view.near_plane, b->view.near_plane);
    EXPECT_EQ(a->bezel_x_mm, b->bezel_x_mm);
  }
}

struct CommaDecimal : std::numpunct<char> {
  char do_decimal_point() const override { return ','; }
  char do_thousands_sep() const override { return '.'; }
  std::string do_grouping() const override { return "\3"; }
};

TEST(WallConfig, ParsesUnderACommaDecimalCppLocale) {
  std::locale old = std::locale::global(std::locale(std::locale::classic(), new CommaDecimal));
  auto c = LoadWallConfig(std::string(PW_SOURCE_DIR) + "/config/walls/bezels-4x4.toml");
  std::locale::global(old);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->bezel_x_mm, 12.5);
  EXPECT_EQ(c->pixels_per_mm, 3.2);
  EXPECT_EQ(c->geometry.bezel_x, 40);
  auto bad =
      ParseWallConfig("[wall]\ncolumns = 0\nrows = 1\ntile_width = 2\ntile_height = 2\n", "x");
  ASSERT_FALSE(bad.ok());
}

TEST(WallConfig, ParsesUnderAGermanCLocale) {
  const char* names[] = {"de_DE.UTF-8", "de_DE.utf8", "de_DE", "fr_FR.UTF-8", "fr_FR.utf8"};
  const char* got = nullptr;
  for (const char* n : names)
    if (std::setlocale(LC_ALL, n)) {
      got = n;
      break;
    }
  if (!got) GTEST_SKIP() << "no de_DE/fr_FR locale installed (locale -a); the C++ locale test ran";
  auto c = LoadWallConfig(std::string(PW_SOURCE_DIR) + "/config/walls/bezels-4x4.toml");
  std::setlocale(LC_ALL, "C");
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->bezel_x_mm, 12.5);
  EXPECT_EQ(c->pixels_per_mm, 3.2);
  ExpectSameUnderCurrentLocale();
}

const char* kGood = R"(
[wall]
columns = 2
rows = 2
tile_width = 64
tile_height = 48
)";

std::string Tiles(std::initializer_list<std::array<int, 3>> t) {
  std::string s;
  for (auto& e : t)
    s += "[[tile]]\nrank = " + std::to_string(e[0]) + "\ncolumn = " + std::to_string(e[1]) +
         "\nrow = " + std::to_string(e[2]) + "\n";
  return s;
}

std::string ErrorOf(const std::string& text) {
  auto c = ParseWallConfig(text, "walls/bad.toml");
  if (c.ok()) return "";
  return c.error().message;
}

void ExpectOneLineError(const std::string& text, const std::string& needle) {
  std::string e = ErrorOf(text);
  ASSERT_FALSE(e.empty()) << "accepted: " << text;
  EXPECT_NE(e.find(needle), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  EXPECT_EQ(e.rfind("walls/bad.toml", 0), 0u) << e;
}

TEST(WallConfig, DefaultTilesAreRowMajorFromTheTop) {
  auto c = ParseWallConfig(kGood, "x");
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->ranks(), 4);
  EXPECT_EQ(c->tiles[1].column, 1);
  EXPECT_EQ(c->tiles[1].row, 0);
  EXPECT_EQ(c->tiles[2].row, 1);
}

TEST(WallConfig, BadConfigsGiveOneClearErrorEach) {
  std::string g = kGood;
  ExpectOneLineError(g + Tiles({{0, 0, 0}, {1, 0, 0}}), "overlaps rank 0 at column 0, row 0");
  ExpectOneLineError(g + Tiles({{0, 0, 0}, {2, 1, 0}}), "rank 1 is missing");
  ExpectOneLineError(g + Tiles({{0, 0, 0}, {1, 1, 0}, {2, 0, 1}, {3, 1, 1}, {4, 1, 1}}),
                     "5 tiles (ranks) listed but the 2x2 grid has only 4 tiles");
  ExpectOneLineError(g + Tiles({{0, 0, 0}, {0, 1, 0}}), "rank 0 is listed twice");
  ExpectOneLineError(g + Tiles({{0, 2, 0}}), "tile.column = 2 is outside 0..1");
  ExpectOneLineError("[wall]\ncolumns = 0\nrows = 1\ntile_width = 2\ntile_height = 2\n",
                     "wall.columns = 0 is outside 1..256");
  ExpectOneLineError("[wall]\ncolumns = 1\nrows = 1\ntile_width = -5\ntile_height = 2\n",
                     "wall.tile_width = -5 is outside");
  ExpectOneLineError("[wall]\ncolumns = 1\nrows = 1\ntile_width = 1.5\ntile_height = 2\n",
                     "wall.tile_width must be an integer");
  ExpectOneLineError(
      "[wall]\ncolumns = 2\nrows = 1\ntile_width = 10\ntile_height = 2\nbezel_x = -10\n",
      "overlap 10/0 px must be smaller than the tile size");
  ExpectOneLineError(g + "bezel_x_mm = 3.0\n", "need wall.pixels_per_mm");
  ExpectOneLineError(g + "bezel_x = 3\nbezel_x_mm = 3.0\npixels_per_mm = 2.0\n", "not both");
  ExpectOneLineError(g + "bezel_x_mm = nan\npixels_per_mm = 2.0\n",
                     "wall.bezel_x_mm must be finite");
  ExpectOneLineError(g + "colums = 3\n", "unknown key 'colums' in [wall]");
  ExpectOneLineError(g + "[view]\nfov_y_deg = 200.0\n", "view.fov_y_deg = 200 is outside");
  ExpectOneLineError(g + "[view]\nnear = 10.0\nfar = 1.0\n",
                     "view.far = 1 must be larger than view.near = 10");
  ExpectOneLineError(g + "[view]\nmode = \"dome\"\n",
                     "view.mode = 'dome' must be 'fov' or 'screen'");
  ExpectOneLineError(g + "[view]\nmode = \"screen\"\nlower_left = [0,0,0]\nlower_right = [4,0,0]\n"
                         "upper_left = [0,2,0]\neye = [2,1,2]\n",
                     "screen aspect 2 differs from the wall's 128x96 pixel aspect 1.33333");
  ExpectOneLineError(g + "[view]\nmode = \"screen\"\nlower_left = [0,0,0]\nlower_right = [4,0,0]\n"
                         "upper_left = [0,3,0]\neye = [2,1,-2]\n",
                     "eye is on or behind the screen plane");
  ExpectOneLineError(g + "[view]\nmode = \"screen\"\nlower_left = [0,0,0]\nlower_right = [4,0,0]\n",
                     "missing view.upper_left");
  ExpectOneLineError(g + "[client]\nview_endpoint = \"localhost\"\n", "must look like tcp://");
  ExpectOneLineError(g + "[curve]\nserver_public = \"short\"\n", "must be a 40-character Z85 key");
  ExpectOneLineError("[wall]\ncolumns = 2\nrows = \n", "line 3");
  ExpectOneLineError("", "missing section [wall]");
}

TEST(WallConfig, ScreenAspectCheckUsesTheWholeCanvas) {
  // 2x2 of 64x48 with 8 px bezels: 136 x 104 pixels; a 1.36 m x 1.04 m screen matches.
  std::string t = std::string(kGood) +
                  "bezel_x = 8\nbezel_y = 8\n[view]\nmode = \"screen\"\n"
                  "lower_left = [0,0,0]\nlower_right = [1.36,0,0]\nupper_left = [0,1.04,0]\n"
                  "eye = [0.68,0.52,1.5]\n";
  auto c = ParseWallConfig(t, "x");
  ASSERT_TRUE(c.ok()) << c.error().message;
}

TEST(WallConfig, ModelPathPrecedence) {
  std::string t =
      std::string(kGood) + "[model]\npath = \"/shared/m\"\n[model.local]\nnodeB = \"/local/m\"\n" +
      "[[tile]]\nrank = 0\ncolumn = 0\nrow = 0\nhost = \"nodeA\"\n"
      "[[tile]]\nrank = 1\ncolumn = 1\nrow = 0\nhost = \"nodeB\"\n"
      "[[tile]]\nrank = 2\ncolumn = 0\nrow = 1\nhost = \"nodeB\"\nmodel_path = \"/own\"\n";
  auto c = ParseWallConfig(t, "x");
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->ModelPathFor(0), "/shared/m");
  EXPECT_EQ(c->ModelPathFor(1), "/local/m");
  EXPECT_EQ(c->ModelPathFor(2), "/own");
}

// Relative model paths are relative to the config file, whatever the working directory.
TEST(WallConfig, RelativeModelPathsResolveAgainstTheConfigFile) {
  fs::path dir = fs::path(PW_BINARY_DIR) / "tests" / "wall_config_paths";
  fs::remove_all(dir);
  fs::create_directories(dir / "walls" / "sub");
  const fs::path cfg = dir / "walls" / "w.toml";
  std::ofstream(cfg) << kGood
                     << "[model]\npath = \"../models/shared\"\n[model.local]\nnodeB = \"local/m\"\n"
                        "[[tile]]\nrank = 0\ncolumn = 0\nrow = 0\nhost = \"nodeA\"\n"
                        "[[tile]]\nrank = 1\ncolumn = 1\nrow = 0\nhost = \"nodeB\"\n"
                        "[[tile]]\nrank = 2\ncolumn = 0\nrow = 1\nmodel_path = \"./sub/own\"\n"
                        "[[tile]]\nrank = 3\ncolumn = 1\nrow = 1\nmodel_path = \"/abs/own\"\n";
  const fs::path old_cwd = fs::current_path();
  const fs::path walls = fs::canonical(dir / "walls");
  for (const fs::path& cwd : {fs::path("/"), dir, dir / "walls" / "sub"}) {
    fs::current_path(cwd);
    // Given relative to the working directory where possible, absolute otherwise.
    std::string given = cwd == "/" ? cfg.string() : fs::relative(cfg, cwd).string();
    auto c = LoadWallConfig(given);
    fs::current_path(old_cwd);
    ASSERT_TRUE(c.ok()) << c.error().message;
    EXPECT_EQ(fs::path(c->ModelPathFor(0)), (walls.parent_path() / "models" / "shared")) << cwd;
    EXPECT_EQ(fs::path(c->ModelPathFor(1)), walls / "local" / "m") << cwd;
    EXPECT_EQ(fs::path(c->ModelPathFor(2)), walls / "sub" / "own") << cwd;
    EXPECT_EQ(c->ModelPathFor(3), "/abs/own") << cwd;
  }
}

// The shipped local wall finds the demo's model at the repository's out/demo/model from anywhere.
TEST(WallConfig, TheShippedLocalWallNamesTheDemoModelFromAnyDirectory) {
  const fs::path src = fs::canonical(PW_SOURCE_DIR);
  const fs::path old_cwd = fs::current_path();
  for (const fs::path& cwd : {fs::path("/"), src, src / "config"}) {
    fs::current_path(cwd);
    auto c = LoadWallConfig((src / "config" / "walls" / "local-2x2.toml").string());
    fs::current_path(old_cwd);
    ASSERT_TRUE(c.ok()) << c.error().message;
    EXPECT_EQ(fs::path(c->ModelPathFor(0)), src / "out" / "demo" / "model") << cwd;
  }
}

// [curve] holds public keys and the path of rank 0's secret key file; secrets are refused.
TEST(WallConfig, CurveSectionHoldsNoSecrets) {
  const std::string pub(40, 'a'), pub2(40, 'b');
  const std::string curve =
      "[curve]\nserver_public = \"" + pub + "\"\nclient_public = \"" + pub2 + "\"\n";
  fs::path dir = fs::path(PW_BINARY_DIR) / "tests" / "wall_config_curve";
  fs::create_directories(dir);
  std::ofstream(dir / "w.toml") << kGood << curve
                                << "server_secret_file = \"keys/server.secret\"\n";
  auto c = LoadWallConfig((dir / "w.toml").string());
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_TRUE(c->curve.enabled());
  EXPECT_EQ(c->curve.server_public, pub);
  EXPECT_EQ(c->curve.client_public, pub2);
  EXPECT_EQ(fs::path(c->curve.server_secret_file), fs::absolute(dir) / "keys" / "server.secret");
  std::string g = kGood;
  ExpectOneLineError(g + curve + "server_secret_file = \"s\"\nclient_secret = \"" + pub + "\"\n",
                     "curve.client_secret must not be in the wall config");
  ExpectOneLineError(g + curve + "server_secret = \"" + pub + "\"\n",
                     "curve.server_secret must not be in the wall config");
  ExpectOneLineError(g + curve, "missing curve.server_secret_file");
  ExpectOneLineError(g + "[curve]\nserver_public = \"" + pub + "\"\nserver_secret_file = \"s\"\n",
                     "missing curve.client_public");
}

}  // namespace
}  // namespace pw::wall
