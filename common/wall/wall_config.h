// Wall configuration (TOML, docs/formats/wall-config.md): the grid, bezels or overlap, which
// rank drives which tile on which host and display, the view, the model location, the client
// endpoints and optional ZeroMQ CURVE keys. Geometry lives here, never in code.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/camera.h"
#include "core/result.h"
#include "wall/geometry.h"

namespace pw::wall {

struct TileConfig {
  int rank = 0;
  int column = 0;  // from the left
  int row = 0;     // from the TOP (row 0 is the top row of the wall)
  std::string host = "localhost";
  std::string display;             // X display of the projector (":0.1"), empty = inherit
  int monitor = 0;                 // monitor index for fullscreen windows
  int window_x = 0, window_y = 0;  // window position in windowed mode
  std::string model_path;          // per-tile override of the model location (empty = none)
  int line = 0;                    // line in the config file, for messages
  // Column and row in the docs/algorithms.md section 6 convention (j counted from the bottom).
  int i() const { return column; }
  int j(int rows) const { return rows - 1 - row; }
};

struct ViewConfig {
  enum class Mode { kFov, kScreen };
  Mode mode = Mode::kFov;
  std::optional<double> fov_y;                  // radians; empty = take the client's
  std::optional<double> near_plane, far_plane;  // empty = take the client's
  // kScreen: corners of the whole canvas (bezels included) and the eye, metres, wall frame.
  core::Vec3d lower_left, lower_right, upper_left, eye;
};

// [curve]: the public keys (Z85 text, 40 characters each) and the file with rank 0's secret key.
// The client's secret is never here: it stays with pw-client (--curve-secret FILE).
struct CurveKeys {
  std::string server_public, client_public;
  std::string server_secret_file;  // docs/formats/curve-secret.md; relative to the config file
  bool enabled() const { return !server_public.empty(); }
};

struct WallConfig {
  std::string source;  // file name for messages
  std::string name;
  WallGeometry geometry;
  double bezel_x_mm = 0, bezel_y_mm = 0, pixels_per_mm = 0;  // when given in millimetres
  bool fullscreen = false;
  ViewConfig view;
  std::string model_path;                               // shared location
  std::map<std::string, std::string> local_paths;       // host -> local copy
  std::string view_endpoint = "tcp://127.0.0.1:5560";   // client binds, rank 0 connects
  std::string stats_endpoint = "tcp://127.0.0.1:5561";  // client binds, rank 0 connects
  CurveKeys curve;
  std::vector<TileConfig> tiles;  // index == rank

  int ranks() const { return int(tiles.size()); }
  // Model location of a rank: the tile's own path, else its host's local path, else shared.
  std::string ModelPathFor(int rank) const;
};

core::Result<WallConfig> ParseWallConfig(std::string_view text, const std::string& source);
core::Result<WallConfig> LoadWallConfig(const std::string& path);

// A 1x1 wall of w x h pixels (one rank), for standalone use and references.
WallConfig SingleTileWall(int width, int height);

// What one rank renders for the client's view: the eye and orientation (with the screen's
// rotation applied in screen mode), and its tile's off-axis frustum.
struct TileView {
  core::View view;
  core::Frustum global;  // the whole canvas
  core::Frustum tile;    // this rank's part
};
core::Result<TileView> ResolveTileView(const WallConfig& cfg, const core::View& client, int rank);

}  // namespace pw::wall
