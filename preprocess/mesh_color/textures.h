// Texture generation from the coloured surface samples (paper 003's texture option,
// docs/tools/mesh-color.md "Textures"): every face is assigned to the view that sees it whole
// with the largest projected area times cos(theta); each used view's texture holds, at every
// pixel its assigned faces cover, the colour of the nearest coloured sample to that pixel's
// surface point (in world coordinates). Faces of one view that overlap in its image go into
// separate textures (layers) of that view. The result is written as OBJ + MTL + PNG.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/result.h"
#include "image/image.h"
#include "io/mesh.h"
#include "io/point_chunk.h"
#include "mesh_color/views.h"

namespace pw::mesh_color {

struct TextureOptions {
  int gutter = 2;                 // texels of colour grown around every patch (bilinear lookups)
  double near_plane = 1e-3;       // metres
  double depth_tolerance = 0.01;  // a face is seen when its centroid passes this depth test
};

struct TexturePatch {
  int view = 0;        // index into the views
  int x0 = 0, y0 = 0;  // the crop of the view's image that this texture holds
  image::Image image;  // RGBA8; alpha 0 where no face of the patch lands (after the gutter)
  uint64_t faces = 0, texels = 0;  // assigned faces; texels with colour (gutter excluded)
};

struct TextureSet {
  std::vector<TexturePatch> patches;  // one per layer of each view with assigned faces
  // Per face: the patch index (-1: no view sees the face whole; it gets no texture) and its
  // texture coordinates (s, t per corner) in the image convention of raster::Texture
  // (t grows downwards).
  std::vector<int> face_patch;
  std::vector<std::array<double, 6>> face_uv;
  uint64_t textured_faces = 0, untextured_faces = 0;
};

// `samples` holds positions and colours (io::kColor); only those with colored[i] != 0 are used.
core::Result<TextureSet> GenerateTextures(const io::Mesh& mesh, const std::vector<View>& views,
                                          const io::PointChunk& samples,
                                          const std::vector<uint8_t>& colored,
                                          const TextureOptions& options);

// Writes OBJ_PATH, its .mtl beside it and one PNG per patch into `texture_dir` (file names
// relative to the OBJ's folder in the MTL). OBJ texture coordinates follow the OBJ convention
// (t grows upwards: t_obj = 1 - t). Untextured faces use a material without a texture map.
// Every file goes to a temporary name first; the OBJ is renamed into place last.
core::Status WriteTexturedObj(const std::string& obj_path, const std::string& texture_dir,
                              const io::Mesh& mesh, const TextureSet& set);

}  // namespace pw::mesh_color
