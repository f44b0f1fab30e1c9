#include "wall/wall_config.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <toml++/toml.h>

namespace pw::wall {

using core::Fail;

namespace {

constexpr double kDegToRad = M_PI / 180.0;

std::string Num(double v) {
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s << v;
  return s.str();
}

class Parser {
 public:
  explicit Parser(std::string source) : src_(std::move(source)) {}

  core::Error At(const toml::node* n, const std::string& what) const {
    if (n && n->source().begin.line > 0)
      return Fail(src_, ": line ", std::to_string(n->source().begin.line), ": ", what);
    return Fail(src_, ": ", what);
  }

  core::Status CheckKeys(const toml::table& t, const std::string& section,
                         std::initializer_list<const char*> known) const {
    for (auto&& [k, v] : t) {
      bool ok = false;
      for (const char* name : known) ok = ok || k.str() == name;
      if (!ok) return At(&v, "unknown key '" + std::string(k.str()) + "' in " + section);
    }
    return core::Ok();
  }

  core::Result<const toml::table*> Table(const toml::table& t, const char* key, bool required,
                                         const std::string& where) const {
    const toml::node* n = t.get(key);
    if (!n) {
      if (required) return At(&t, "missing section [" + std::string(key) + "]" + where);
      return static_cast<const toml::table*>(nullptr);
    }
    if (!n->is_table()) return At(n, "'" + std::string(key) + "' must be a table");
    return n->as_table();
  }

  core::Result<std::optional<int64_t>> Int(const toml::table& t, const char* key,
                                           const std::string& section, int64_t lo,
                                           int64_t hi) const {
    const toml::node* n = t.get(key);
    if (!n) return std::optional<int64_t>{};
    if (!n->is_integer()) return At(n, section + "." + key + " must be an integer");
    int64_t v = n->as_integer()->get();
    if (v < lo || v > hi)
      return At(n, section + "." + key + " = " + std::to_string(v) + " is outside " +
                       std::to_string(lo) + ".." + std::to_string(hi));
    return std::optional<int64_t>{v};
  }

  core::Result<int64_t> IntRequired(const toml::table& t, const char* key,
                                    const std::string& section, int64_t lo, int64_t hi) const {
    PW_TRY_ASSIGN(auto v, Int(t, key, section, lo, hi));
    if (!v) return At(&t, "missing " + section + "." + key);
    return *v;
  }

  core::Result<std::optional<double>> Real(const toml::table& t, const char* key,
                                           const std::string& section, double lo, double hi) const {
    const toml::node* n = t.get(key);
    if (!n) return std::optional<double>{};
    double v;
    if (n->is_integer())
      v = double(n->as_integer()->get());
    else if (n->is_floating_point())
      v = n->as_floating_point()->get();
    else
      return At(n, section + "." + key + " must be a number");
    if (!std::isfinite(v)) return At(n, section + "." + key + " must be finite");
    if (v < lo || v > hi)
      return At(n,
                section + "." + key + " = " + Num(v) + " is outside " + Num(lo) + ".." + Num(hi));
    return std::optional<double>{v};
  }

  core::Result<std::optional<std::string>> Str(const toml::table& t, const char* key,
                                               const std::string& section) const {
    const toml::node* n = t.get(key);
    if (!n) return std::optional<std::string>{};
    if (!n->is_string()) return At(n, section + "." + key + " must be a string");
    return std::optional<std::string>{n->as_string()->get()};
  }

  core::Result<std::optional<bool>> Bool(const toml::table& t, const char* key,
                                         const std::string& section) const {
    const toml::node* n = t.get(key);
    if (!n) return std::optional<bool>{};
    if (!n->is_boolean()) return At(n, section + "." + key + " must be true or false");
    return std::optional<bool>{n->as_boolean()->get()};
  }

  core::Result<core::Vec3d> Vec(const toml::table& t, const char* key,
                                const std::string& section) const {
    const toml::node* n = t.get(key);
    if (!n) return At(&t, "missing " + section + "." + key + " (an array of 3 numbers)");
    const toml::array* a = n->as_array();
    if (!a || a->size() != 3) return At(n, section + "." + key + " must be an array of 3 numbers");
    core::Vec3d v;
    for (int k = 0; k < 3; ++k) {
      const toml::node& e = *a->get(size_t(k));
      if (e.is_integer())
        v[k] = double(e.as_integer()->get());
      else if (e.is_floating_point())
        v[k] = e.as_floating_point()->get();
      else
        return At(n, section + "." + key + " must be an array of 3 numbers");
      if (!std::isfinite(v[k])) return At(n, section + "." + key + " must be finite");
    }
    return v;
  }

  core::Result<WallConfig> Parse(std::string_view text);

 private:
  std::string src_;
};

core::Result<WallConfig> Parser::Parse(std::string_view text) {
  toml::table root;
  try {
    root = toml::parse(text, src_);
  } catch (const toml::parse_error& e) {
    return Fail(src_, ": line ", std::to_string(e.source().begin.line), ": ",
                std::string(e.description()));
  }
  PW_TRY(CheckKeys(root, "the file", {"wall", "view", "model", "client", "curve", "tile"}));
  WallConfig c;
  c.source = src_;

  // [wall]
  PW_TRY_ASSIGN(const toml::table* w, Table(root, "wall", true, ""));
  PW_TRY(CheckKeys(*w, "[wall]",
                   {"name", "columns", "rows", "tile_width", "tile_height", "bezel_x", "bezel_y",
                    "bezel_x_mm", "bezel_y_mm", "pixels_per_mm", "fullscreen"}));
  PW_TRY_ASSIGN(auto name, Str(*w, "name", "wall"));
  c.name = name.value_or("");
  WallGeometry& g = c.geometry;
  PW_TRY_ASSIGN(int64_t cols, IntRequired(*w, "columns", "wall", 1, 256));
  PW_TRY_ASSIGN(int64_t rows, IntRequired(*w, "rows", "wall", 1, 256));
  PW_TRY_ASSIGN(int64_t tw, IntRequired(*w, "tile_width", "wall", 1, 65536));
  PW_TRY_ASSIGN(int64_t th, IntRequired(*w, "tile_height", "wall", 1, 65536));
  g.columns = int(cols);
  g.rows = int(rows);
  g.tile_width = int(tw);
  g.tile_height = int(th);
  PW_TRY_ASSIGN(auto bx, Int(*w, "bezel_x", "wall", -65536, 65536));
  PW_TRY_ASSIGN(auto by, Int(*w, "bezel_y", "wall", -65536, 65536));
  PW_TRY_ASSIGN(auto bxmm, Real(*w, "bezel_x_mm", "wall", -1e4, 1e4));
  PW_TRY_ASSIGN(auto bymm, Real(*w, "bezel_y_mm", "wall", -1e4, 1e4));
  PW_TRY_ASSIGN(auto ppmm, Real(*w, "pixels_per_mm", "wall", 1e-3, 1e3));
  if ((bx || by) && (bxmm || bymm))
    return At(w,
              "give the bezels either in pixels (bezel_x/bezel_y) or in millimetres "
              "(bezel_x_mm/bezel_y_mm), not both");
  if (bxmm || bymm) {
    if (!ppmm) return At(w, "bezel_x_mm/bezel_y_mm need wall.pixels_per_mm");
    c.bezel_x_mm = bxmm.value_or(0);
    c.bezel_y_mm = bymm.value_or(0);
    c.pixels_per_mm = *ppmm;
    // Whole pixels, so that tile pixels map exactly onto canvas pixels.
    g.bezel_x = int(std::lround(c.bezel_x_mm * c.pixels_per_mm));
    g.bezel_y = int(std::lround(c.bezel_y_mm * c.pixels_per_mm));
  } else {
    if (ppmm) c.pixels_per_mm = *ppmm;
    g.bezel_x = int(bx.value_or(0));
    g.bezel_y = int(by.value_or(0));
  }
  if (auto st = ValidateGeometry(g); !st.ok()) return At(w, "[wall]: " + st.error().message);
  PW_TRY_ASSIGN(auto fs, Bool(*w, "fullscreen", "wall"));
  c.fullscreen = fs.value_or(false);

  // [view]
  PW_TRY_ASSIGN(const toml::table* v, Table(root, "view", false, ""));
  if (v) {
    PW_TRY(CheckKeys(
        *v, "[view]",
        {"mode", "fov_y_deg", "near", "far", "lower_left", "lower_right", "upper_left", "eye"}));
    PW_TRY_ASSIGN(auto mode, Str(*v, "mode", "view"));
    std::string m = mode.value_or("fov");
    if (m == "fov")
      c.view.mode = ViewConfig::Mode::kFov;
    else if (m == "screen")
      c.view.mode = ViewConfig::Mode::kScreen;
    else
      return At(v->get("mode"), "view.mode = '" + m + "' must be 'fov' or 'screen'");
    PW_TRY_ASSIGN(auto fov, Real(*v, "fov_y_deg", "view", 1e-3, 179));
    if (fov) c.view.fov_y = *fov * kDegToRad;
    PW_TRY_ASSIGN(auto n, Real(*v, "near", "view", 1e-9, 1e12));
    PW_TRY_ASSIGN(auto f, Real(*v, "far", "view", 1e-9, 1e15));
    c.view.near_plane = n;
    c.view.far_plane = f;
    if (n && f && !(*f > *n))
      return At(v->get("far"),
                "view.far = " + Num(*f) + " must be larger than view.near = " + Num(*n));
    if (c.view.mode == ViewConfig::Mode::kScreen) {
      if (fov) return At(v->get("fov_y_deg"), "view.fov_y_deg is not used with mode = 'screen'");
      PW_TRY_ASSIGN(c.view.lower_left, Vec(*v, "lower_left", "view"));
      PW_TRY_ASSIGN(c.view.lower_right, Vec(*v, "lower_right", "view"));
      PW_TRY_ASSIGN(c.view.upper_left, Vec(*v, "upper_left", "view"));
      PW_TRY_ASSIGN(c.view.eye, Vec(*v, "eye", "view"));
      auto sf = FrustumFromScreen(c.view.lower_left, c.view.lower_right, c.view.upper_left,
                                  c.view.eye, 1.0, 2.0);
      if (!sf.ok()) return At(v, "[view]: " + sf.error().message);
      double phys = core::Norm(c.view.lower_right - c.view.lower_left) /
                    core::Norm(c.view.upper_left - c.view.lower_left);
      if (std::abs(phys / g.aspect() - 1) > 0.01)
        return At(v, "[view]: screen aspect " + Num(phys) + " differs from the wall's " +
                         std::to_string(g.total_width()) + "x" + std::to_string(g.total_height()) +
                         " pixel aspect " + Num(g.aspect()) + " by more than 1%");
    } else {
      for (const char* k : {"lower_left", "lower_right", "upper_left", "eye"})
        if (v->get(k)) return At(v->get(k), std::string("view.") + k + " needs mode = 'screen'");
    }
  }

  // [model]
  PW_TRY_ASSIGN(const toml::table* m, Table(root, "model", false, ""));
  if (m) {
    PW_TRY(CheckKeys(*m, "[model]", {"path", "local"}));
    PW_TRY_ASSIGN(auto p, Str(*m, "path", "model"));
    c.model_path = p.value_or("");
    PW_TRY_ASSIGN(const toml::table* loc, Table(*m, "local", false, ""));
    if (loc)
      for (auto&& [k, val] : *loc) {
        if (!val.is_string())
          return At(&val, "model.local." + std::string(k.str()) + " must be a path string");
        c.local_paths[std::string(k.str())] = val.as_string()->get();
      }
  }

  // [client]
  PW_TRY_ASSIGN(const toml::table* cl, Table(root, "client", false, ""));
  if (cl) {
    PW_TRY(CheckKeys(*cl, "[client]", {"view_endpoint", "stats_endpoint"}));
    PW_TRY_ASSIGN(auto ve, Str(*cl, "view_endpoint", "client"));
    PW_TRY_ASSIGN(auto se, Str(*cl, "stats_endpoint", "client"));
    if (ve) c.view_endpoint = *ve;
    if (se) c.stats_endpoint = *se;
    for (const std::string* e : {&c.view_endpoint, &c.stats_endpoint})
      if (e->find("://") == std::string::npos)
        return At(cl, "endpoint '" + *e + "' must look like tcp://host:port or ipc://path");
    if (c.view_endpoint == c.stats_endpoint)
      return At(cl, "client.view_endpoint and client.stats_endpoint must differ");
  }

  // [curve]: public keys and where rank 0 finds its secret; never a secret itself (every render
  // host reads this file, and the client's secret would let any of them impersonate the client).
  PW_TRY_ASSIGN(const toml::table* cu, Table(root, "curve", false, ""));
  if (cu) {
    if (cu->get("client_secret"))
      return At(cu->get("client_secret"),
                "curve.client_secret must not be in the wall config (every render host reads "
                "it): keep it in the client's key file, pw-client --curve-secret FILE");
    if (cu->get("server_secret"))
      return At(cu->get("server_secret"),
                "curve.server_secret must not be in the wall config (the client reads it too): "
                "put it in a key file named by curve.server_secret_file");
    PW_TRY(CheckKeys(*cu, "[curve]", {"server_public", "client_public", "server_secret_file"}));
    std::string* dst[] = {&c.curve.server_public, &c.curve.client_public};
    const char* keys[] = {"server_public", "client_public"};
    for (int k = 0; k < 2; ++k) {
      PW_TRY_ASSIGN(auto s, Str(*cu, keys[k], "curve"));
      if (!s) return At(cu, std::string("missing curve.") + keys[k]);
      if (s->size() != 40)
        return At(cu->get(keys[k]), std::string("curve.") + keys[k] +
                                        " must be a 40-character Z85 key (zmq_curve_keypair)");
      *dst[k] = *s;
    }
    PW_TRY_ASSIGN(auto f, Str(*cu, "server_secret_file", "curve"));
    if (!f || f->empty())
      return At(cu, "missing curve.server_secret_file (rank 0's secret key file)");
    c.curve.server_secret_file = *f;
  }

  // [[tile]]
  const int cells = g.columns * g.rows;
  const toml::node* tn = root.get("tile");
  if (!tn) {
    for (int r = 0; r < cells; ++r) {  // default: rank = row * columns + column, row from top
      TileConfig t;
      t.rank = r;
      t.column = r % g.columns;
      t.row = r / g.columns;
      c.tiles.push_back(t);
    }
  } else {
    const toml::array* arr = tn->as_array();
    if (!arr || !arr->is_array_of_tables())
      return At(tn, "'tile' must be an array of tables [[tile]]");
    if (int(arr->size()) > cells)
      return At(tn, std::to_string(arr->size()) + " tiles (ranks) listed but the " +
                        std::to_string(g.columns) + "x" + std::to_string(g.rows) +
                        " grid has only " + std::to_string(cells) + " tiles");
    std::map<int, TileConfig> by_rank;
    std::map<std::pair<int, int>, int> by_cell;
    for (const toml::node& e : *arr) {
      const toml::table& t = *e.as_table();
      PW_TRY(CheckKeys(t, "[[tile]]",
                       {"rank", "column", "row", "host", "display", "monitor", "window_x",
                        "window_y", "model_path"}));
      TileConfig tc;
      tc.line = int(t.source().begin.line);
      PW_TRY_ASSIGN(int64_t rank, IntRequired(t, "rank", "tile", 0, 65535));
      PW_TRY_ASSIGN(int64_t col, IntRequired(t, "column", "tile", 0, g.columns - 1));
      PW_TRY_ASSIGN(int64_t row, IntRequired(t, "row", "tile", 0, g.rows - 1));
      tc.rank = int(rank);
      tc.column = int(col);
      tc.row = int(row);
      PW_TRY_ASSIGN(auto host, Str(t, "host", "tile"));
      PW_TRY_ASSIGN(auto disp, Str(t, "display", "tile"));
      PW_TRY_ASSIGN(auto mon, Int(t, "monitor", "tile", 0, 64));
      PW_TRY_ASSIGN(auto wx, Int(t, "window_x", "tile", -65536, 65536));
      PW_TRY_ASSIGN(auto wy, Int(t, "window_y", "tile", -65536, 65536));
      PW_TRY_ASSIGN(auto mp, Str(t, "model_path", "tile"));
      tc.host = host.value_or("localhost");
      if (tc.host.empty()) return At(&t, "tile.host must not be empty");
      tc.display = disp.value_or("");
      tc.monitor = int(mon.value_or(0));
      tc.window_x = int(wx.value_or(0));
      tc.window_y = int(wy.value_or(0));
      tc.model_path = mp.value_or("");
      if (by_rank.count(tc.rank))
        return At(&t, "rank " + std::to_string(tc.rank) + " is listed twice (also at line " +
                          std::to_string(by_rank[tc.rank].line) + ")");
      auto cell = std::make_pair(tc.column, tc.row);
      if (by_cell.count(cell))
        return At(&t, "tile of rank " + std::to_string(tc.rank) + " overlaps rank " +
                          std::to_string(by_cell[cell]) + " at column " +
                          std::to_string(tc.column) + ", row " + std::to_string(tc.row));
      by_cell[cell] = tc.rank;
      by_rank[tc.rank] = tc;
    }
    int n = int(by_rank.size());
    for (int r = 0; r < n; ++r)
      if (!by_rank.count(r))
        return At(tn, "rank " + std::to_string(r) + " is missing: " + std::to_string(n) +
                          " tiles need ranks 0.." + std::to_string(n - 1) +
                          " (highest given: " + std::to_string(by_rank.rbegin()->first) + ")");
    for (auto& [r, t] : by_rank) c.tiles.push_back(t);
  }
  if (c.tiles.empty()) return At(tn, "the wall has no tiles");
  return c;
}

}  // namespace

std::string WallConfig::ModelPathFor(int rank) const {
  const TileConfig& t = tiles.at(size_t(rank));
  if (!t.model_path.empty()) return t.model_path;
  if (auto it = local_paths.find(t.host); it != local_paths.end()) return it->second;
  return model_path;
}

core::Result<WallConfig> ParseWallConfig(std::string_view text, const std::string& source) {
  try {
    return Parser(source).Parse(text);
  } catch (const std::exception& e) {  // toml++ or the standard library: never across modules
    return Fail(source, ": ", e.what());
  }
}

core::Result<WallConfig> LoadWallConfig(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Fail(path, ": cannot open the wall configuration");
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Fail(path, ": read error");
  PW_TRY_ASSIGN(WallConfig c, ParseWallConfig(ss.str(), path));
  // Relative paths in the file are relative to the file, not to the working directory.
  std::error_code ec;
  std::filesystem::path base = std::filesystem::absolute(path, ec).parent_path();
  if (ec)
    return Fail(path, ": cannot resolve the directory of the wall configuration: ", ec.message());
  auto resolve = [&](std::string& p) {
    if (!p.empty() && std::filesystem::path(p).is_relative())
      p = (base / p).lexically_normal().string();
  };
  resolve(c.model_path);
  for (auto& [host, p] : c.local_paths) resolve(p);
  for (TileConfig& t : c.tiles) resolve(t.model_path);
  resolve(c.curve.server_secret_file);
  return c;
}

WallConfig SingleTileWall(int width, int height) {
  WallConfig c;
  c.name = "single tile";
  c.geometry.tile_width = width;
  c.geometry.tile_height = height;
  c.tiles.push_back(TileConfig{});
  return c;
}

core::Result<TileView> ResolveTileView(const WallConfig& cfg, const core::View& client, int rank) {
  if (rank < 0 || rank >= cfg.ranks())
    return Fail(cfg.source, ": rank ", std::to_string(rank), " has no tile (the wall has ",
                std::to_string(cfg.ranks()), ")");
  const TileConfig& t = cfg.tiles[size_t(rank)];
  const WallGeometry& g = cfg.geometry;
  TileView tv;
  tv.view = client;
  double n = cfg.view.near_plane.value_or(client.near_plane);
  double f = cfg.view.far_plane.value_or(client.far_plane);
  if (!(n > 0) || !(f > n))
    return Fail(cfg.source, ": near ", Num(n), " and far ", Num(f),
                " planes are not 0 < near < far");
  tv.view.near_plane = n;
  tv.view.far_plane = f;
  tv.view.aspect = g.aspect();  // bezels included, whatever the client thought
  if (cfg.view.mode == ViewConfig::Mode::kFov) {
    tv.view.fov_y = cfg.view.fov_y.value_or(client.fov_y);
    tv.global = GlobalFrustumFromFov(g, tv.view.fov_y, n, f);
  } else {
    PW_TRY_ASSIGN(ScreenFrustum sf, FrustumFromScreen(cfg.view.lower_left, cfg.view.lower_right,
                                                      cfg.view.upper_left, cfg.view.eye, n, f));
    // The client's pose places the wall frame in the world; the eye sits in the wall frame.
    tv.view.position = client.position + core::Rotate(client.orientation, cfg.view.eye);
    tv.view.orientation = core::Normalized(core::Multiply(client.orientation, sf.screen_to_frame));
    tv.view.fov_y = 2 * std::atan2(std::max(std::abs(sf.frustum.t), std::abs(sf.frustum.b)), n);
    tv.global = sf.frustum;
  }
  tv.tile = TileFrustum(tv.global, g, t.i(), t.j(g.rows));
  return tv;
}

}  // namespace pw::wall
