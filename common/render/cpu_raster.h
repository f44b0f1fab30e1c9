// Internal to pw::render: the cpu backend's point path (docs/architecture-render.md, "The cpu
// backend"). Points are projected in blocks (SIMD where the machine has it, a scalar loop
// otherwise; both compute rule 1 with the same float operations in the same order, so they give
// the same bits), then binned into screen tiles by the thread that projected them; each tile is
// then drawn and resolved on its own into a buffer that stays in cache. Every pixel keeps the
// minimum of the 64-bit keys (depth bits << 32 | draw index), so the image does not depend on
// how points or tiles are shared between threads.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "render/raster.h"

namespace pw::render::detail {

// Projection of a block of points (rule 1 and the clipping of rule 2, as Project()).
constexpr size_t kProjectBlock = 256;
struct ProjectedBlock {
  alignas(64) float xw[kProjectBlock];
  alignas(64) float yw[kProjectBlock];
  alignas(64) float inv[kProjectBlock];
  alignas(64) uint32_t depth_bits[kProjectBlock];
  alignas(64) uint32_t keep[kProjectBlock];  // 0 or ~0u
};

enum class Simd : uint8_t { kScalar, kSse2, kAvx2 };
// The widest kernel this machine runs (kScalar where neither is compiled in).
Simd BestSimd();
const char* ToString(Simd s);
// Projects points p[0..n) (n <= kProjectBlock) with the kernel `simd` (a level the machine does
// not have runs the best one it has).
void ProjectBlock(const BatchTransform& t, const core::Vec3f* p, size_t n, Simd simd,
                  ProjectedBlock& out);

// Screen tiles of kTileW x kTileH pixels; a tile's key buffer (32 KiB) stays in L1/L2.
constexpr int kTileShiftX = 6, kTileShiftY = 6;
constexpr int kTileW = 1 << kTileShiftX, kTileH = 1 << kTileShiftY;
// No point: above every key (depth bits of a kept point are those of a positive finite or
// infinite float, so keys are below 2^63 and compare alike as signed integers; 0x7FFFFFFF is a
// NaN's bits, never kept).
constexpr uint64_t kEmptyKey = 0x7FFFFFFFFFFFFFFFull;

// One bin entry: a key and where it goes in the tile. `aux` < 2^31: a one-pixel point at tile
// pixel aux (y * kTileW + x); otherwise a splat: bit 31 set, side N in bits 24..30, its first
// column and row relative to the tile's corner plus 2048 in bits 12..23 and 0..11.
inline uint32_t SplatAux(int n, int x0, int y0) {
  return 0x80000000u | (uint32_t(n) << 24) | (uint32_t(x0 + 2048) << 12) | uint32_t(y0 + 2048);
}

// The bins of one worker thread: per tile a list of fixed-size chunks from the worker's pool
// (kept between frames, so that a steady frame allocates nothing).
class TileBins {
 public:
  static constexpr uint32_t kChunk = 512;
  struct Chunk {
    uint64_t key[kChunk];
    uint32_t aux[kChunk];
  };
  // Empties every bin for a frame of `tiles` tiles.
  void Reset(size_t tiles);
  void Add(size_t tile, uint64_t key, uint32_t aux) {
    Open& o = open_[tile];
    if (o.n == kChunk) NewChunk(tile);
    o.key[o.n] = key;
    o.aux[o.n] = aux;
    ++o.n;
  }
  // Calls f(keys, auxes, n) for every chunk of `tile`, in the order they were filled.
  template <class F>
  void ForEach(size_t tile, F&& f) const {
    const std::vector<uint32_t>& list = lists_[tile];
    for (size_t c = 0; c < list.size(); ++c) {
      const Chunk& ch = *pool_[list[c]];
      f(ch.key, ch.aux, c + 1 == list.size() ? open_[tile].n : kChunk);
    }
  }
  size_t chunks_in_use() const { return used_; }

 private:
  struct Open {
    uint64_t* key = nullptr;
    uint32_t* aux = nullptr;
    uint32_t n = kChunk;  // full: the next Add takes a new chunk
  };
  void NewChunk(size_t tile);

  std::vector<std::unique_ptr<Chunk>> pool_;
  size_t used_ = 0;
  std::vector<std::vector<uint32_t>> lists_;
  std::vector<Open> open_;
};

// How one batch's points are drawn (the per-batch constants of rules 1 and 3).
struct PointPass {
  const BatchTransform* transform = nullptr;
  const core::Vec3f* local = nullptr;
  uint64_t start = 0;  // draw index of the batch's point 0
  int splat = 1;       // fixed splat side (scale == 0)
  float scale = 0;     // adaptive splats: side = AdaptiveSplatSize(scale, 1/w, max_splat)
  int max_splat = 1;
};
// The frame's geometry for binning: framebuffer size, its offset in the canvas, tile grid.
struct TileGrid {
  int width = 0, height = 0;
  int px0 = 0, py0 = 0;  // the framebuffer's window pixel offset in the canvas (0, 0 without)
  int tiles_x = 0, tiles_y = 0;
  size_t tiles() const { return size_t(tiles_x) * size_t(tiles_y); }
};
TileGrid MakeTileGrid(int width, int height, int px0, int py0);

// Projects points [i0, i1) of a batch and adds their keys to the bins of every tile they cover
// (`simd` also picks the instruction set of the binning code itself).
void BinPoints(const PointPass& pass, size_t i0, size_t i1, const TileGrid& grid, Simd simd,
               TileBins& bins);

// Draws the entries of tile `tile` from every worker's bins into `buf` (kTileW * kTileH keys,
// row stride kTileW, filled with kEmptyKey by the caller): per pixel the minimum key. Round
// splats keep the pixels RoundSplatCovers() keeps. kAvx2 runs the same code compiled for AVX2
// (splat rows as vectors of signed 64-bit minima).
void DrawTile(const std::vector<TileBins>& bins, size_t tile, const TileGrid& grid, bool round,
              Simd simd, uint64_t* buf);

}  // namespace pw::render::detail
