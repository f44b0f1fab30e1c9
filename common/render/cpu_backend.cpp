// The cpu backend: a multi-threaded software rasteriser. Each thread draws a contiguous share of
// the frame's points (by draw index) into its own buffer of 64-bit keys (depth bits << 32 |
// draw index), so no atomics are shared; the buffers are then merged by minimum per pixel and the
// winning point's colour is computed per pixel (work per pixel, not per point).
#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "gfx/context.h"
#include "render/backend.h"
#include "render/gl_display.h"
#include "render/quads.h"
#include "render/raster.h"

namespace pw::render {
namespace {

using Clock = std::chrono::steady_clock;
constexpr uint64_t kEmpty = std::numeric_limits<uint64_t>::max();

template <class F>
void RunParallel(int n, F&& f) {
  if (n <= 1) {
    f(0);
    return;
  }
  std::vector<std::thread> pool;
  pool.reserve(size_t(n - 1));
  for (int i = 1; i < n; ++i) pool.emplace_back([&f, i]() { f(i); });
  f(0);
  for (auto& t : pool) t.join();
}

struct Record {
  DrawBatch batch;
  detail::BatchTransform transform;
  detail::ElevationAB elevation;
  int splat = 1;    // fixed splat side (scale == 0)
  float scale = 0;  // adaptive splats: side = AdaptiveSplatSize(scale, 1/w, max_splat)
  int max_splat = 1;
  bool round = false;
  uint64_t start = 0;  // draw index of the batch's first point
};

static_assert(sizeof(core::Vec3f) == 3 * sizeof(float), "Vec3f must be three packed floats");

// (px0, py0): the framebuffer's window pixel offset in the canvas (0, 0 without a canvas).
void RasterRange(const Record& r, size_t i0, size_t i1, int w, int h, int px0, int py0,
                 uint64_t* buf) {
  const detail::BatchTransform& t = r.transform;
  const core::Vec3f* p = r.batch.local.data();
  const float fx0 = float(px0), fy0 = float(py0), fw = float(px0 + w), fh = float(py0 + h);
  const uint64_t start = r.start;
  if (r.splat == 1 && r.scale == 0) {
    // Blocks of kBlock points: a branch-free projection loop the compiler vectorises, then the
    // depth test. Points outside the view go to the spare slot buf[w * h].
    constexpr size_t kBlock = 256;
    alignas(64) int32_t ox[kBlock];
    alignas(64) int32_t oy[kBlock];
    alignas(64) uint32_t depth[kBlock];
    const size_t spare = size_t(w) * size_t(h);
    const float* m = t.m.data();
    const float m0 = m[0], m1 = m[1], m2 = m[2], m3 = m[3], m4 = m[4], m5 = m[5], m6 = m[6],
                m7 = m[7], m8 = m[8], m9 = m[9], m10 = m[10], m11 = m[11], m12 = m[12], m13 = m[13],
                m14 = m[14], m15 = m[15];
    for (size_t b0 = i0; b0 < i1; b0 += kBlock) {
      const size_t nb = std::min(kBlock, i1 - b0);
      // Vec3f is three packed floats (static_assert above): read them as one float array.
      const float* pf = reinterpret_cast<const float*>(p + b0);
      for (size_t j = 0; j < nb; ++j) {
        // The same operations in the same order as detail::Project(); no branches and no
        // 32-bit vector multiply (SSE2 has none), so that it vectorises.
        const float x = pf[3 * j], y = pf[3 * j + 1], z = pf[3 * j + 2];
        const float cx = m0 * x + m4 * y + m8 * z + m12;
        const float cy = m1 * x + m5 * y + m9 * z + m13;
        const float cz = m2 * x + m6 * y + m10 * z + m14;
        const float cw = m3 * x + m7 * y + m11 * z + m15;
        const float inv = 1.0f / cw;
        const float xw = cx * inv, yw = cy * inv;
        const int keep = (cw > 0.0f) & (cz >= -cw) & (cz <= cw) & (xw >= fx0) & (xw < fw) &
                         (yw >= fy0) & (yw < fh);
        ox[j] = int32_t(keep ? xw : fx0 - 1.0f) - px0;  // -1: not kept
        oy[j] = int32_t(keep ? yw : fy0) - py0;
        depth[j] = std::bit_cast<uint32_t>(cw);
      }
      const uint64_t first = start + b0;
      for (size_t j = 0; j < nb; ++j) {
        const uint64_t key = (uint64_t(depth[j]) << 32) | (first + j);
        const size_t slot = ox[j] >= 0 ? size_t(oy[j]) * size_t(w) + size_t(ox[j]) : spare;
        uint64_t& k = buf[slot];
        // Branch-free minimum: a mispredicted compare after a cache miss would serialise the
        // loop's independent random accesses.
        k = std::min(k, key);
      }
    }
    return;
  }
  for (size_t i = i0; i < i1; ++i) {
    detail::Projected q = detail::Project(t, p[i]);
    if (!q.keep) continue;
    const int n = r.scale > 0 ? detail::AdaptiveSplatSize(r.scale, q.inv, r.max_splat) : r.splat;
    const float fn = float(n);
    if (!(q.xw > fx0 - fn && q.xw < fw + fn && q.yw > fy0 - fn && q.yw < fh + fn)) continue;
    int x0 = detail::SplatStart(q.xw, n) - px0, y0 = detail::SplatStart(q.yw, n) - py0;
    int xa = std::max(x0, 0), xb = std::min(x0 + n, w);
    int ya = std::max(y0, 0), yb = std::min(y0 + n, h);
    uint64_t key = (uint64_t(q.depth_bits) << 32) | (start + i);
    for (int y = ya; y < yb; ++y) {
      uint64_t* row = buf + size_t(y) * size_t(w);
      for (int x = xa; x < xb; ++x) {
        if (r.round && !detail::RoundSplatCovers(x - x0, y - y0, n)) continue;
        if (key < row[x]) row[x] = key;
      }
    }
  }
}

class CpuBackend final : public Backend {
 public:
  explicit CpuBackend(const BackendOptions& o) : options_(o) {
    threads_ = o.threads > 0 ? o.threads : int(std::max(1u, std::thread::hardware_concurrency()));
    threads_ = std::min(threads_, 64);
  }
  const char* name() const override { return "cpu"; }
  std::string description() const override {
    return "cpu (" + std::to_string(threads_) + " threads)";
  }

  core::Status Begin(const FrameParams& f) override {
    if (f.width <= 0 || f.height <= 0 || f.width > 16384 || f.height > 16384)
      return core::Fail("cpu: framebuffer size ", std::to_string(f.width), "x",
                        std::to_string(f.height), " is outside 1..16384");
    frame_ = f;
    in_frame_ = true;
    start_ = Clock::now();
    records_.clear();
    total_ = 0;
    counters_ = {};
    color_params_ = detail::MakeColorParams(f);
    quads_.Begin(f);
    size_t px = size_t(f.width) * size_t(f.height);
    if (keys_.size() != size_t(threads_)) keys_.assign(size_t(threads_), {});
    for (auto& k : keys_) k.resize(px + 1);  // + the spare slot; cleared in parallel by End()
    color_.resize(px);
    ids_.resize(px);
    depth_.resize(px);
    return core::Ok();
  }

  core::Status Draw(const DrawBatch& b) override {
    if (!in_frame_) return core::Fail("cpu: Draw() outside Begin()/End()");
    PW_TRY(detail::ValidateBatch(b, "cpu"));
    if (total_ + b.count > 0xFFFFFFFFull)
      return core::Fail("cpu: batch ", std::to_string(b.id), ": the frame would hold more than ",
                        "4294967295 points");
    counters_.batches++;
    counters_.points += b.count;
    if (b.count == 0) return core::Ok();
    Record r;
    r.batch = b;
    r.transform = detail::MakeBatchTransform(frame_, b.origin);
    r.elevation = detail::MakeElevation(frame_, b.origin);
    r.splat = detail::SplatSize(b.point_size, frame_.settings.point_size);
    if (b.spacing > 0) r.scale = detail::AdaptiveSplatScale(frame_, b.spacing);
    r.max_splat = detail::MaxAdaptiveSplat(frame_.settings);
    r.round = frame_.settings.splat_shape == SplatShape::kRound;
    r.start = total_;
    total_ += b.count;
    records_.push_back(r);
    return core::Ok();
  }

  core::Status DrawQuads(const QuadBatch& b) override {
    if (!in_frame_) return core::Fail("cpu: DrawQuads() outside Begin()/End()");
    PW_TRY(detail::ValidateQuads(b, "cpu"));
    if (quads_.quads() + b.quads.size() > 0xFFFFFFFFull)
      return core::Fail("cpu: quad batch ", std::to_string(b.id),
                        ": the frame would hold more than 4294967295 quads");
    counters_.quads += b.quads.size();
    quads_.Add(b);
    return core::Ok();
  }

  core::Result<FrameCounters> End() override {
    if (!in_frame_) return core::Fail("cpu: End() without Begin()");
    in_frame_ = false;
    const int w = frame_.width, h = frame_.height;
    const bool canvas = frame_.canvas_width > 0 && frame_.canvas_height > 0;
    const int cvx = canvas ? frame_.canvas_x : 0, cvy = canvas ? frame_.canvas_y : 0;
    const size_t px = size_t(w) * size_t(h);
    const int nt = threads_;
    // 1. Each thread clears its buffer and draws its share of the draw indices.
    RunParallel(nt, [&](int k) {
      uint64_t* buf = keys_[size_t(k)].data();
      std::fill(buf, buf + px + 1, kEmpty);
      uint64_t lo = total_ * uint64_t(k) / uint64_t(nt),
               hi = total_ * uint64_t(k + 1) / uint64_t(nt);
      for (const Record& r : records_) {
        uint64_t a = std::max(lo, r.start), b = std::min(hi, r.start + r.batch.count);
        if (a >= b) continue;
        RasterRange(r, size_t(a - r.start), size_t(b - r.start), w, h, cvx, cvy, buf);
      }
    });
    // 2. Merge by minimum and resolve colour, id and depth per pixel (split by rows).
    std::vector<uint64_t> starts(records_.size());
    for (size_t i = 0; i < records_.size(); ++i) starts[i] = records_[i].start;
    const auto& bg = frame_.settings.background;
    const uint32_t background = detail::Pack(bg[0], bg[1], bg[2], bg[3]);
    const bool edl = frame_.settings.eye_dome_lighting;
    if (edl) log_depth_.resize(px);
    const ColorMode mode = frame_.settings.color_mode;
    RunParallel(nt, [&](int k) {
      size_t y0 = size_t(h) * size_t(k) / size_t(nt), y1 = size_t(h) * size_t(k + 1) / size_t(nt);
      // Blocks of pixels: first find each winner and prefetch its attributes (random reads
      // into the batches), then compute the colours, so that the reads overlap.
      constexpr size_t kBlock = 64;
      uint64_t keys[kBlock];
      uint32_t rec_of[kBlock];
      const size_t p_end = y1 * size_t(w);
      for (size_t p0 = y0 * size_t(w); p0 < p_end; p0 += kBlock) {
        const size_t nb = std::min(kBlock, p_end - p0);
        for (size_t j = 0; j < nb; ++j) {
          const size_t p = p0 + j;
          uint64_t key = keys_[0][p];
          for (int t = 1; t < nt; ++t) key = std::min(key, keys_[size_t(t)][p]);
          keys[j] = key;
          if (key == kEmpty) continue;
          const uint64_t index = key & 0xFFFFFFFFull;
          const size_t r =
              size_t(std::upper_bound(starts.begin(), starts.end(), index) - starts.begin()) - 1;
          rec_of[j] = uint32_t(r);
          const DrawBatch& bt = records_[r].batch;
          const size_t i = size_t(index - records_[r].start);
          if (!bt.rgb16.empty())
            __builtin_prefetch(&bt.rgb16[i]);
          else if (!bt.rgba8.empty())
            __builtin_prefetch(&bt.rgba8[i]);
          if (!bt.intensity.empty() && mode != ColorMode::kElevation)
            __builtin_prefetch(&bt.intensity[i]);
          if (mode == ColorMode::kElevation) __builtin_prefetch(&bt.local[i]);
          if (mode == ColorMode::kNormal && !bt.normal.empty()) __builtin_prefetch(&bt.normal[i]);
        }
        for (size_t j = 0; j < nb; ++j) {
          const size_t p = p0 + j;
          const uint64_t key = keys[j];
          if (key == kEmpty) {
            color_[p] = background;
            ids_[p] = 0;
            depth_[p] = 0;
            if (edl) log_depth_[p] = 0;
            continue;
          }
          const Record& rec = records_[rec_of[j]];
          color_[p] = detail::PointColor(color_params_, rec.elevation, rec.batch,
                                         size_t((key & 0xFFFFFFFFull) - rec.start));
          ids_[p] = rec.batch.id;
          const float d = std::bit_cast<float>(uint32_t(key >> 32));
          depth_[p] = d;
          if (edl) log_depth_[p] = std::log2(d);
        }
      }
    });
    // 3. Quads (rasterised on the CPU), where strictly nearer than the point.
    if (!quads_.empty()) {
      quads_.Run(nt);
      const auto& qk = quads_.keys();
      const auto& qc = quads_.colors();
      const auto& qi = quads_.ids();
      for (size_t p = 0; p < px; ++p) {
        if (qk[p] == detail::kNoQuad) continue;
        const float d = std::bit_cast<float>(uint32_t(qk[p] >> 32));
        if (depth_[p] > 0 && !(d < depth_[p])) continue;
        color_[p] = qc[p];
        ids_[p] = qi[p];
        depth_[p] = d;
        if (edl) log_depth_[p] = std::log2(d);
      }
    }
    // 4. Eye-dome lighting.
    if (edl) {
      edl_out_.resize(px);
      RunParallel(nt, [&](int k) {
        int y0 = int(int64_t(h) * k / nt), y1 = int(int64_t(h) * (k + 1) / nt);
        detail::EyeDomeLighting(color_.data(), depth_.data(), log_depth_.data(), w, h,
                                frame_.settings, edl_out_.data(), y0, y1);
      });
      color_.swap(edl_out_);
    }
    records_.clear();
    has_frame_ = true;
    counters_.draw_ms = std::chrono::duration<double, std::milli>(Clock::now() - start_).count();
    return counters_;
  }

  core::Result<image::Image> ReadColor() override {
    PW_TRY(CheckFrame());
    image::Image img(frame_.width, frame_.height);
    for (int y = 0; y < frame_.height; ++y)
      std::memcpy(img.at(0, frame_.height - 1 - y), &color_[size_t(y) * size_t(frame_.width)],
                  size_t(frame_.width) * 4);
    return img;
  }
  core::Result<IdImage> ReadIds() override {
    PW_TRY(CheckFrame());
    IdImage img{frame_.width, frame_.height, std::vector<uint32_t>(ids_.size())};
    for (int y = 0; y < frame_.height; ++y)
      std::memcpy(&img.ids[size_t(frame_.height - 1 - y) * size_t(frame_.width)],
                  &ids_[size_t(y) * size_t(frame_.width)], size_t(frame_.width) * 4);
    return img;
  }
  core::Result<image::FloatImage> ReadDepth() override {
    PW_TRY(CheckFrame());
    image::FloatImage img;
    img.width = frame_.width;
    img.height = frame_.height;
    img.channels = 1;
    img.data.resize(depth_.size());
    for (int y = 0; y < frame_.height; ++y)
      std::memcpy(&img.data[size_t(frame_.height - 1 - y) * size_t(frame_.width)],
                  &depth_[size_t(y) * size_t(frame_.width)], size_t(frame_.width) * 4);
    return img;
  }
  core::Status Display(gfx::Context& context) override {
    PW_TRY(CheckFrame());
    if (!display_) display_ = std::make_unique<detail::GlDisplay>();
    return display_->Show(color_.data(), frame_.width, frame_.height, context);
  }

  void Evict(uint32_t) override {}
  void EvictAll() override {}
  void SetCacheBudget(uint64_t) override {}
  uint64_t cached_bytes() const override { return 0; }
  bool IsCached(uint32_t) const override { return false; }

 private:
  core::Status CheckFrame() const {
    if (!has_frame_) return core::Fail("cpu: no frame has been rendered yet");
    if (in_frame_) return core::Fail("cpu: the frame is not finished (call End() first)");
    return core::Ok();
  }

  BackendOptions options_;
  int threads_ = 1;
  FrameParams frame_;
  bool in_frame_ = false, has_frame_ = false;
  Clock::time_point start_;
  std::vector<Record> records_;
  uint64_t total_ = 0;
  FrameCounters counters_;
  detail::ColorParams color_params_;
  detail::QuadRasterizer quads_;
  std::vector<std::vector<uint64_t>> keys_;
  std::vector<uint32_t> color_, ids_, edl_out_;  // rows bottom-up (window coordinates)
  std::vector<float> depth_, log_depth_;
  std::unique_ptr<detail::GlDisplay> display_;
};

}  // namespace

core::Result<std::unique_ptr<Backend>> CreateCpuBackend(const BackendOptions& options) {
  return std::unique_ptr<Backend>(std::make_unique<CpuBackend>(options));
}

}  // namespace pw::render
