#include "render/cpu_raster.h"

#include <algorithm>
#include <bit>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define PW_RENDER_X86 1
#endif

namespace pw::render::detail {

static_assert(sizeof(core::Vec3f) == 3 * sizeof(float), "Vec3f must be three packed floats");

namespace {

// Rule 1 and 2 for one point, the reference for the SIMD kernels: the same operations as
// Project() (raster.h) in the same order.
inline void ProjectOne(const float* m, const float* q, ProjectedBlock& o, size_t j) {
  const float x = q[0], y = q[1], z = q[2];
  const float cx = m[0] * x + m[4] * y + m[8] * z + m[12];
  const float cy = m[1] * x + m[5] * y + m[9] * z + m[13];
  const float cz = m[2] * x + m[6] * y + m[10] * z + m[14];
  const float cw = m[3] * x + m[7] * y + m[11] * z + m[15];
  const float inv = 1.0f / cw;
  o.xw[j] = cx * inv;
  o.yw[j] = cy * inv;
  o.inv[j] = inv;
  o.depth_bits[j] = std::bit_cast<uint32_t>(cw);
  o.keep[j] = (cw > 0.0f && cz >= -cw && cz <= cw) ? ~0u : 0u;
}

void ProjectScalar(const float* m, const float* pf, size_t j0, size_t n, ProjectedBlock& o) {
  for (size_t j = j0; j < n; ++j) ProjectOne(m, pf + 3 * j, o, j);
}

#ifdef PW_RENDER_X86
// Four packed points (12 floats) to x, y, z lanes.
inline void Deinterleave4(const float* q, __m128& x, __m128& y, __m128& z) {
  const __m128 a = _mm_loadu_ps(q), b = _mm_loadu_ps(q + 4), c = _mm_loadu_ps(q + 8);
  // a = x0 y0 z0 x1, b = y1 z1 x2 y2, c = z2 x3 y3 z3
  const __m128 u = _mm_shuffle_ps(b, c, _MM_SHUFFLE(1, 0, 3, 2));  // x2 y2 z2 x3
  x = _mm_shuffle_ps(a, u, _MM_SHUFFLE(3, 0, 3, 0));
  const __m128 v = _mm_shuffle_ps(a, b, _MM_SHUFFLE(0, 0, 1, 1));  // y0 y0 y1 y1
  const __m128 w = _mm_shuffle_ps(b, c, _MM_SHUFFLE(2, 2, 3, 3));  // y2 y2 y3 y3
  y = _mm_shuffle_ps(v, w, _MM_SHUFFLE(2, 0, 2, 0));
  const __m128 v2 = _mm_shuffle_ps(a, b, _MM_SHUFFLE(1, 1, 2, 2));  // z0 z0 z1 z1
  const __m128 w2 = _mm_shuffle_ps(c, c, _MM_SHUFFLE(3, 3, 0, 0));  // z2 z2 z3 z3
  z = _mm_shuffle_ps(v2, w2, _MM_SHUFFLE(2, 0, 2, 0));
}

void ProjectSse2(const float* m, const float* pf, size_t n, ProjectedBlock& o) {
  __m128 mm[16];
  for (int i = 0; i < 16; ++i) mm[i] = _mm_set1_ps(m[i]);
  const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f);
  const __m128 sign = _mm_castsi128_ps(_mm_set1_epi32(int(0x80000000u)));
  size_t j = 0;
  for (; j + 4 <= n; j += 4) {
    __m128 x, y, z;
    Deinterleave4(pf + 3 * j, x, y, z);
    // ((m0 x + m4 y) + m8 z) + m12, as the scalar expression parses.
    const __m128 cx = _mm_add_ps(
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(mm[0], x), _mm_mul_ps(mm[4], y)), _mm_mul_ps(mm[8], z)),
        mm[12]);
    const __m128 cy = _mm_add_ps(
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(mm[1], x), _mm_mul_ps(mm[5], y)), _mm_mul_ps(mm[9], z)),
        mm[13]);
    const __m128 cz = _mm_add_ps(
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(mm[2], x), _mm_mul_ps(mm[6], y)), _mm_mul_ps(mm[10], z)),
        mm[14]);
    const __m128 cw = _mm_add_ps(
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(mm[3], x), _mm_mul_ps(mm[7], y)), _mm_mul_ps(mm[11], z)),
        mm[15]);
    const __m128 inv = _mm_div_ps(one, cw);
    _mm_store_ps(o.xw + j, _mm_mul_ps(cx, inv));
    _mm_store_ps(o.yw + j, _mm_mul_ps(cy, inv));
    _mm_store_ps(o.inv + j, inv);
    _mm_store_si128(reinterpret_cast<__m128i*>(o.depth_bits + j), _mm_castps_si128(cw));
    const __m128 keep =
        _mm_and_ps(_mm_cmpgt_ps(cw, zero),
                   _mm_and_ps(_mm_cmpge_ps(cz, _mm_xor_ps(cw, sign)), _mm_cmple_ps(cz, cw)));
    _mm_store_si128(reinterpret_cast<__m128i*>(o.keep + j), _mm_castps_si128(keep));
  }
  ProjectScalar(m, pf, j, n, o);
}

__attribute__((target("avx2"))) void ProjectAvx2(const float* m, const float* pf, size_t n,
                                                 ProjectedBlock& o) {
  __m256 mm[16];
  for (int i = 0; i < 16; ++i) mm[i] = _mm256_set1_ps(m[i]);
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
  const __m256 sign = _mm256_castsi256_ps(_mm256_set1_epi32(int(0x80000000u)));
  size_t j = 0;
  for (; j + 8 <= n; j += 8) {
    __m128 x0, y0, z0, x1, y1, z1;
    Deinterleave4(pf + 3 * j, x0, y0, z0);
    Deinterleave4(pf + 3 * j + 12, x1, y1, z1);
    const __m256 x = _mm256_set_m128(x1, x0), y = _mm256_set_m128(y1, y0),
                 z = _mm256_set_m128(z1, z0);
    const __m256 cx =
        _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(mm[0], x), _mm256_mul_ps(mm[4], y)),
                                    _mm256_mul_ps(mm[8], z)),
                      mm[12]);
    const __m256 cy =
        _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(mm[1], x), _mm256_mul_ps(mm[5], y)),
                                    _mm256_mul_ps(mm[9], z)),
                      mm[13]);
    const __m256 cz =
        _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(mm[2], x), _mm256_mul_ps(mm[6], y)),
                                    _mm256_mul_ps(mm[10], z)),
                      mm[14]);
    const __m256 cw =
        _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(mm[3], x), _mm256_mul_ps(mm[7], y)),
                                    _mm256_mul_ps(mm[11], z)),
                      mm[15]);
    const __m256 inv = _mm256_div_ps(one, cw);
    _mm256_store_ps(o.xw + j, _mm256_mul_ps(cx, inv));
    _mm256_store_ps(o.yw + j, _mm256_mul_ps(cy, inv));
    _mm256_store_ps(o.inv + j, inv);
    _mm256_store_si256(reinterpret_cast<__m256i*>(o.depth_bits + j), _mm256_castps_si256(cw));
    // Ordered, non-signalling compares: false for NaN, as the scalar operators.
    const __m256 keep =
        _mm256_and_ps(_mm256_cmp_ps(cw, zero, _CMP_GT_OQ),
                      _mm256_and_ps(_mm256_cmp_ps(cz, _mm256_xor_ps(cw, sign), _CMP_GE_OQ),
                                    _mm256_cmp_ps(cz, cw, _CMP_LE_OQ)));
    _mm256_store_si256(reinterpret_cast<__m256i*>(o.keep + j), _mm256_castps_si256(keep));
  }
  ProjectScalar(m, pf, j, n, o);
}
#endif

}  // namespace

Simd BestSimd() {
#ifdef PW_RENDER_X86
  static const Simd best = __builtin_cpu_supports("avx2") ? Simd::kAvx2 : Simd::kSse2;
  return best;
#else
  return Simd::kScalar;
#endif
}

const char* ToString(Simd s) {
  switch (s) {
    case Simd::kScalar:
      return "scalar";
    case Simd::kSse2:
      return "sse2";
    case Simd::kAvx2:
      return "avx2";
  }
  return "?";
}

void ProjectBlock(const BatchTransform& t, const core::Vec3f* p, size_t n, Simd simd,
                  ProjectedBlock& out) {
  n = std::min(n, kProjectBlock);
  const float* m = t.m.data();
  // Vec3f is three packed floats (static_assert above): read them as one float array.
  const float* pf = reinterpret_cast<const float*>(p);
  simd = std::min(simd, BestSimd());
#ifdef PW_RENDER_X86
  if (simd == Simd::kAvx2) return ProjectAvx2(m, pf, n, out);
  if (simd == Simd::kSse2) return ProjectSse2(m, pf, n, out);
#endif
  ProjectScalar(m, pf, 0, n, out);
}

void TileBins::Reset(size_t tiles) {
  used_ = 0;
  lists_.resize(tiles);
  for (auto& l : lists_) l.clear();
  open_.assign(tiles, Open{});
}

void TileBins::NewChunk(size_t tile) {
  if (used_ == pool_.size()) pool_.push_back(std::make_unique<Chunk>());
  Chunk& c = *pool_[used_];
  lists_[tile].push_back(uint32_t(used_));
  ++used_;
  open_[tile] = Open{c.key, c.aux, 0};
}

TileGrid MakeTileGrid(int width, int height, int px0, int py0) {
  TileGrid g;
  g.width = width;
  g.height = height;
  g.px0 = px0;
  g.py0 = py0;
  g.tiles_x = (width + kTileW - 1) >> kTileShiftX;
  g.tiles_y = (height + kTileH - 1) >> kTileShiftY;
  return g;
}

namespace {

[[gnu::always_inline]] inline void BinPointsBody(const PointPass& pass, size_t i0, size_t i1,
                                                 const TileGrid& grid, Simd simd, TileBins& bins) {
  const int w = grid.width, h = grid.height, px0 = grid.px0, py0 = grid.py0;
  const float fx0 = float(px0), fy0 = float(py0), fw = float(px0 + w), fh = float(py0 + h);
  const size_t tx_count = size_t(grid.tiles_x);
  ProjectedBlock blk;
  const bool one_pixel = pass.splat == 1 && pass.scale == 0;
  for (size_t b0 = i0; b0 < i1; b0 += kProjectBlock) {
    const size_t nb = std::min(kProjectBlock, i1 - b0);
    ProjectBlock(*pass.transform, pass.local + b0, nb, simd, blk);
    const uint64_t first = pass.start + b0;
    if (one_pixel) {
      for (size_t j = 0; j < nb; ++j) {
        const float xw = blk.xw[j], yw = blk.yw[j];
        if (!(blk.keep[j] && xw >= fx0 && xw < fw && yw >= fy0 && yw < fh)) continue;
        // xw >= fx0 >= 0: truncation is floor (rule 3).
        const int x = int(xw) - px0, y = int(yw) - py0;
        const uint64_t key = (uint64_t(blk.depth_bits[j]) << 32) | (first + j);
        const size_t tile = size_t(y >> kTileShiftY) * tx_count + size_t(x >> kTileShiftX);
        bins.Add(tile, key, uint32_t(((y & (kTileH - 1)) << kTileShiftX) | (x & (kTileW - 1))));
      }
      continue;
    }
    for (size_t j = 0; j < nb; ++j) {
      if (!blk.keep[j]) continue;
      const float xw = blk.xw[j], yw = blk.yw[j];
      const int n =
          pass.scale > 0 ? AdaptiveSplatSize(pass.scale, blk.inv[j], pass.max_splat) : pass.splat;
      const float fn = float(n);
      if (!(xw > fx0 - fn && xw < fw + fn && yw > fy0 - fn && yw < fh + fn)) continue;
      const int x0 = SplatStart(xw, n) - px0, y0 = SplatStart(yw, n) - py0;
      const int xa = std::max(x0, 0), xb = std::min(x0 + n, w);
      const int ya = std::max(y0, 0), yb = std::min(y0 + n, h);
      if (xa >= xb || ya >= yb) continue;
      const uint64_t key = (uint64_t(blk.depth_bits[j]) << 32) | (first + j);
      for (int ty = ya >> kTileShiftY; ty <= (yb - 1) >> kTileShiftY; ++ty)
        for (int tx = xa >> kTileShiftX; tx <= (xb - 1) >> kTileShiftX; ++tx)
          bins.Add(size_t(ty) * tx_count + size_t(tx), key,
                   SplatAux(n, x0 - (tx << kTileShiftX), y0 - (ty << kTileShiftY)));
    }
  }
}

void BinPointsGeneric(const PointPass& pass, size_t i0, size_t i1, const TileGrid& grid, Simd simd,
                      TileBins& bins) {
  BinPointsBody(pass, i0, i1, grid, simd, bins);
}
#ifdef PW_RENDER_X86
__attribute__((target("avx2"))) void BinPointsAvx2(const PointPass& pass, size_t i0, size_t i1,
                                                   const TileGrid& grid, Simd simd,
                                                   TileBins& bins) {
  BinPointsBody(pass, i0, i1, grid, simd, bins);
}
#endif

// Minimum of two keys as signed integers (kEmptyKey): the same order as unsigned for keys.
[[gnu::always_inline]] inline void MinInto(int64_t& k, int64_t key) { k = std::min(k, key); }

[[gnu::always_inline]] inline void DrawTileBody(const std::vector<TileBins>& bins, size_t tile,
                                                const TileGrid& grid, bool round, uint64_t* ubuf) {
  int64_t* buf = reinterpret_cast<int64_t*>(ubuf);
  const int tx = int(tile % size_t(grid.tiles_x)), ty = int(tile / size_t(grid.tiles_x));
  const int tw = std::min(kTileW, grid.width - (tx << kTileShiftX));
  const int th = std::min(kTileH, grid.height - (ty << kTileShiftY));
  for (const TileBins& b : bins) {
    b.ForEach(tile, [&](const uint64_t* keys, const uint32_t* aux, uint32_t n) {
      for (uint32_t e = 0; e < n; ++e) {
        const uint32_t a = aux[e];
        const int64_t key = int64_t(keys[e]);
        if (a < 0x80000000u) {
          // Branch-free minimum: the entries' pixels are random within the tile.
          MinInto(buf[a], key);
          continue;
        }
        const int sn = int((a >> 24) & 127u);
        const int x0 = int((a >> 12) & 0xFFFu) - 2048, y0 = int(a & 0xFFFu) - 2048;
        const int xa = std::max(x0, 0), xb = std::min(x0 + sn, tw);
        const int ya = std::max(y0, 0), yb = std::min(y0 + sn, th);
        for (int y = ya; y < yb; ++y) {
          int64_t* row = buf + size_t(y) * size_t(kTileW);
          if (round) {
            for (int x = xa; x < xb; ++x)
              if (RoundSplatCovers(x - x0, y - y0, sn)) MinInto(row[x], key);
          } else {
            for (int x = xa; x < xb; ++x) MinInto(row[x], key);
          }
        }
      }
    });
  }
}

void DrawTileGeneric(const std::vector<TileBins>& bins, size_t tile, const TileGrid& grid,
                     bool round, uint64_t* buf) {
  DrawTileBody(bins, tile, grid, round, buf);
}
#ifdef PW_RENDER_X86
__attribute__((target("avx2"))) void DrawTileAvx2(const std::vector<TileBins>& bins, size_t tile,
                                                  const TileGrid& grid, bool round, uint64_t* buf) {
  DrawTileBody(bins, tile, grid, round, buf);
}
#endif

}  // namespace

void BinPoints(const PointPass& pass, size_t i0, size_t i1, const TileGrid& grid, Simd simd,
               TileBins& bins) {
#ifdef PW_RENDER_X86
  if (simd == Simd::kAvx2 && BestSimd() == Simd::kAvx2)
    return BinPointsAvx2(pass, i0, i1, grid, simd, bins);
#endif
  BinPointsGeneric(pass, i0, i1, grid, simd, bins);
}

void DrawTile(const std::vector<TileBins>& bins, size_t tile, const TileGrid& grid, bool round,
              Simd simd, uint64_t* buf) {
#ifdef PW_RENDER_X86
  if (simd == Simd::kAvx2 && BestSimd() == Simd::kAvx2)
    return DrawTileAvx2(bins, tile, grid, round, buf);
#endif
  DrawTileGeneric(bins, tile, grid, round, buf);
}

}  // namespace pw::render::detail
