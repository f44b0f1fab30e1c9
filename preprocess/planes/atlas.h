// Quad textures and their atlases (docs/algorithms.md section 7): inlier points splatted
// orthographically at texel pitch eps, transparent where no point lands; the textures of all
// nodes sharing a grandparent packed into one atlas by shelves with a gutter.
#pragma once

#include <cstdint>
#include <vector>

#include "core/result.h"
#include "image/image.h"
#include "planes/cluster.h"
#include "planes/ransac.h"

namespace pw::planes {

struct Size2 {
  uint32_t w = 0, h = 0;
};
struct Pos2 {
  uint32_t x = 0, y = 0;
};
struct Packing {
  uint32_t width = 0, height = 0;
  std::vector<Pos2> at;  // per input rectangle
};

// Shelf packing: rectangles sorted by decreasing height (stable), placed left to right on rows
// of the given width; a new row starts when the next rectangle does not fit. `gutter` empty
// texels separate neighbours in a row and consecutive rows. Every rectangle must be at most
// `width` wide.
Packing ShelfPack(const std::vector<Size2>& rects, uint32_t width, uint32_t gutter);
// A width for ShelfPack: the widest rectangle, and at least the side of the square holding all
// rectangles with their gutters.
uint32_t AtlasWidth(const std::vector<Size2>& rects, uint32_t gutter);

// The texture of one quad: each point of set[idx] lands on texel (floor(u / eps), floor(v / eps))
// measured from the quad's origin along a and b (clamped to the quad); a texel's colour is the
// weighted mean of its points, alpha 255; texels with no point are (0, 0, 0, 0).
image::Image SplatTexture(const Quad& q, const PointSet& set, const std::vector<uint32_t>& idx);
// Closes the one-texel gaps of a splatted texture (the texel pitch eps is about the sampling
// distance, so a plane's texture has empty texels among opaque ones): `passes` times, each
// transparent texel whose two opposite neighbours in its row, column or one of its diagonals
// are opaque takes the rounded mean colour of its opaque 8-neighbours, alpha 255 (decided on
// the texture as it was before the pass). The texture's outline is kept: a texel outside the
// opaque texels' row, column and diagonal spans is never filled.
void FillTextureGaps(image::Image& tex, int passes = 2);

// Copies `tex` into `atlas` with its top-left texel at `at`.
void Blit(const image::Image& tex, Pos2 at, image::Image& atlas);

}  // namespace pw::planes
