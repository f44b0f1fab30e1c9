// Sort-first tile geometry of a display wall (docs/algorithms.md section 6): the canvas size with
// bezels, each tile's pixel origin and its off-axis part of the global frustum.
#pragma once

#include "core/camera.h"
#include "core/result.h"

namespace pw::wall {

// Columns C x rows R of w x h pixel tiles with bezel (mullion) gaps m_x, m_y in pixels between
// neighbours; negative gaps are projector overlap.
struct WallGeometry {
  int columns = 1, rows = 1;
  int tile_width = 1024, tile_height = 768;
  int bezel_x = 0, bezel_y = 0;
  // W = C*w + (C-1)*m_x and H = R*h + (R-1)*m_y: the canvas including the bezel gaps.
  int total_width() const { return columns * tile_width + (columns - 1) * bezel_x; }
  int total_height() const { return rows * tile_height + (rows - 1) * bezel_y; }
  double aspect() const { return double(total_width()) / double(total_height()); }
};

// Checks the numbers (positive counts and sizes, overlap smaller than a tile).
core::Status ValidateGeometry(const WallGeometry& g);

// Tile (i, j) with column i from the left and j counted from the BOTTOM row (OpenGL): its
// lower-left pixel in the global canvas, x0 = i(w + m_x), y0 = j(h + m_y).
struct TileOrigin {
  int x0 = 0, y0 = 0;
};
TileOrigin TileOriginBottomUp(const WallGeometry& g, int i, int j);

// The same tile's top-left pixel in a top-down image of the whole canvas (image::Image rows):
// the crop rectangle to compare a tile render against.
struct CropRect {
  int x = 0, y = 0, width = 0, height = 0;
};
CropRect TileCropTopDown(const WallGeometry& g, int i, int j);

// l_i = l + (r-l) x0/W, r_i = l + (r-l)(x0+w)/W, b_j, t_j likewise; n and f unchanged.
core::Frustum TileFrustum(const core::Frustum& global, const WallGeometry& g, int i, int j);

// The equivalent clip-space form: P_tile = T * P_global with S_x = W/w, T_x = (W - 2x0 - w)/w
// (x'_c = S_x x_c + T_x w_c), the same for y. Used to cross-check TileFrustum.
core::Mat4d TileClipTransform(const WallGeometry& g, int i, int j);

// The global frustum of a symmetric view whose aspect comes from the whole canvas.
core::Frustum GlobalFrustumFromFov(const WallGeometry& g, double fov_y_radians, double n, double f);

// Physical screen (the whole canvas including bezels) given by three corners and the eye, in
// one metric frame (generalised perspective projection, Kooima 2008). Gives the off-axis frustum
// in the screen's own frame and the rotation from that frame's axes (right, up, normal) to the
// corners' frame.
struct ScreenFrustum {
  core::Frustum frustum;
  core::Quat screen_to_frame;  // camera axes x/y/z -> screen right/up/normal
};
core::Result<ScreenFrustum> FrustumFromScreen(const core::Vec3d& lower_left,
                                              const core::Vec3d& lower_right,
                                              const core::Vec3d& upper_left, const core::Vec3d& eye,
                                              double n, double f);

}  // namespace pw::wall
