// The cpu backend: a multi-threaded software rasteriser (docs/architecture-render.md, "The cpu
// backend"). Worker threads take slices of the frame's points, project them in SIMD blocks and
// bin 64-bit keys (depth bits << 32 | draw index) into screen tiles in their own bins (no shared
// atomics but the work counters); then they take tiles, draw every bin's entries into a key
// buffer of one tile that stays in cache (minimum per pixel) and compute the winner's colour per
// pixel (work per pixel, not per point).
#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "gfx/context.h"
#include "render/backend.h"
#include "render/cpu_raster.h"
#include "render/gl_display.h"
#include "render/quads.h"
#include "render/raster.h"

namespace pw::render {
namespace {

using Clock = std::chrono::steady_clock;
constexpr uint64_t kEmpty = detail::kEmptyKey;

// Worker threads kept for the backend's lifetime. Run(f) calls f(k) on the calling thread
// (k = 0) and on every helper (k = 1..n-1) that wakes up while the job is posted, and returns
// when the calling thread's f and the helpers' that started have returned. The jobs share
// their work through atomic counters, so a helper that the machine's load keeps from running
// costs nothing: the others take its share, and Run does not wait for it to start.
class WorkerPool {
 public:
  explicit WorkerPool(int threads) {
    for (int i = 1; i < threads; ++i) helpers_.emplace_back([this, i]() { Loop(i); });
  }
  ~WorkerPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& t : helpers_) t.join();
  }
  template <class F>
  void Run(F&& f) {
    if (helpers_.empty()) {
      f(0);
      return;
    }
    std::function<void(int)> job(std::ref(f));
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job_ = &job;
      ++generation_;
    }
    wake_.notify_all();
    f(0);
    std::unique_lock<std::mutex> lock(mutex_);
    job_ = nullptr;  // helpers that wake from now on skip this job
    done_.wait(lock, [this]() { return active_ == 0; });
  }

 private:
  void Loop(int k) {
    uint64_t seen = 0;
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [&]() { return stop_ || (job_ && generation_ != seen); });
      if (stop_) return;
      seen = generation_;
      const std::function<void(int)>* job = job_;
      ++active_;
      lock.unlock();
      (*job)(k);
      lock.lock();
      if (--active_ == 0) done_.notify_all();
    }
  }

  std::vector<std::thread> helpers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(int)>* job_ = nullptr;
  uint64_t generation_ = 0;
  int active_ = 0;
  bool stop_ = false;
};

struct Record {
  DrawBatch batch;
  detail::BatchTransform transform;
  detail::ElevationAB elevation;
  int splat = 1;    // fixed splat side (scale == 0)
  float scale = 0;  // adaptive splats: side = AdaptiveSplatSize(scale, 1/w, max_splat)
  int max_splat = 1;
  uint64_t start = 0;  // draw index of the batch's first point
};

class CpuBackend final : public Backend {
 public:
  explicit CpuBackend(const BackendOptions& o) : options_(o) {
    threads_ = o.threads > 0 ? o.threads : int(std::max(1u, std::thread::hardware_concurrency()));
    threads_ = std::min(threads_, 64);
    pool_ = std::make_unique<WorkerPool>(threads_);
  }
  const char* name() const override { return "cpu"; }
  std::string description() const override {
    return "cpu (" + std::to_string(threads_) + (threads_ == 1 ? " thread, " : " threads, ") +
           detail::ToString(simd_) + ", " + std::to_string(detail::kTileW) + "x" +
           std::to_string(detail::kTileH) + " tiles)";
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
    // Points go in passes of at most kPassSlices slices, so that the bins hold at most about
    // kPassSlices * kSlice entries (12 bytes each; splats across tile borders add some) whatever
    // the frame's size. Each pass: 1. workers take slices of kSlice points, project them and bin
    // their keys into tiles; 2. workers take tiles and draw the bins into the tile's part of the
    // frame's key buffer (tile-major, so that one tile's keys are 32 KiB in a row and stay in
    // cache); after the last pass they resolve colour, id and depth per pixel of the tile.
    const detail::TileGrid grid = detail::MakeTileGrid(w, h, cvx, cvy);
    const size_t tiles = grid.tiles();
    constexpr size_t kTilePixels = size_t(detail::kTileW) * detail::kTileH;
    if (bins_.size() != size_t(nt)) bins_.resize(size_t(nt));
    tile_keys_.resize(tiles * kTilePixels);
    constexpr uint64_t kSlice = 1u << 15, kPassSlices = 32;
    std::vector<uint64_t> slice_start(records_.size() + 1, 0);  // first slice of each record
    for (size_t i = 0; i < records_.size(); ++i)
      slice_start[i + 1] = slice_start[i] + (records_[i].batch.count + kSlice - 1) / kSlice;
    const uint64_t slices = slice_start.back();
    const detail::Simd simd = simd_;
    std::vector<uint64_t> starts(records_.size());
    for (size_t i = 0; i < records_.size(); ++i) starts[i] = records_[i].start;
    const auto& bg = frame_.settings.background;
    const uint32_t background = detail::Pack(bg[0], bg[1], bg[2], bg[3]);
    const bool edl = frame_.settings.eye_dome_lighting;
    if (edl) log_depth_.resize(px);
    const ColorMode mode = frame_.settings.color_mode;
    const bool round = frame_.settings.splat_shape == SplatShape::kRound;
    uint64_t s0 = 0;
    do {
      const uint64_t s1 = std::min(slices, s0 + kPassSlices);
      const bool first = s0 == 0, last = s1 == slices;
      std::atomic<uint64_t> next_slice{s0};
      // Every worker's bins are emptied here: a helper that does not run this pass leaves its
      // bins empty for the tile pass.
      for (auto& b : bins_) b.Reset(tiles);
      pool_->Run([&](int k) {
        detail::TileBins& bins = bins_[size_t(k)];
        size_t r = 0;
        for (uint64_t s; (s = next_slice.fetch_add(1, std::memory_order_relaxed)) < s1;) {
          while (slice_start[r + 1] <= s) ++r;
          const Record& rec = records_[r];
          const uint64_t a = (s - slice_start[r]) * kSlice;
          const uint64_t b = std::min<uint64_t>(a + kSlice, rec.batch.count);
          detail::PointPass pass;
          pass.transform = &rec.transform;
          pass.local = rec.batch.local.data();
          pass.start = rec.start;
          pass.splat = rec.splat;
          pass.scale = rec.scale;
          pass.max_splat = rec.max_splat;
          detail::BinPoints(pass, size_t(a), size_t(b), grid, simd, bins);
        }
      });
      std::atomic<size_t> next_tile{0};
      pool_->Run([&](int) {
        uint32_t rec_of[detail::kTileW];
        for (size_t t; (t = next_tile.fetch_add(1, std::memory_order_relaxed)) < tiles;) {
          uint64_t* buf = tile_keys_.data() + t * kTilePixels;
          if (first) std::fill(buf, buf + kTilePixels, kEmpty);
          detail::DrawTile(bins_, t, grid, round, simd, buf);
          if (!last) continue;
          const int tx = int(t % size_t(grid.tiles_x)) * detail::kTileW;
          const int ty = int(t / size_t(grid.tiles_x)) * detail::kTileH;
          const int tw = std::min(detail::kTileW, w - tx), th = std::min(detail::kTileH, h - ty);
          for (int ly = 0; ly < th; ++ly) {
            // One tile row at a time: first find each winner and prefetch its attributes (random
            // reads into the batches), then compute the colours, so that the reads overlap.
            const uint64_t* keys = buf + size_t(ly) * size_t(detail::kTileW);
            for (int j = 0; j < tw; ++j) {
              const uint64_t key = keys[j];
              if (key == kEmpty) continue;
              const uint64_t index = key & 0xFFFFFFFFull;
              // The record holding draw index `index`: the last start <= index, by a branch-free
              // binary search (random winners make a branching one mispredict).
              size_t r = 0;
              for (size_t n = starts.size(); n > 1;) {
                const size_t half = n / 2;
                r = starts[r + half] <= index ? r + half : r;
                n -= half;
              }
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
              if (mode == ColorMode::kNormal && !bt.normal.empty())
                __builtin_prefetch(&bt.normal[i]);
            }
            const size_t p0 = size_t(ty + ly) * size_t(w) + size_t(tx);
            for (int j = 0; j < tw; ++j) {
              const size_t p = p0 + size_t(j);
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
        }
      });
      s0 = s1;
    } while (s0 < slices);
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
      constexpr int kRows = 16;
      std::atomic<int> next_row{0};
      pool_->Run([&](int) {
        for (int y0; (y0 = next_row.fetch_add(kRows, std::memory_order_relaxed)) < h;)
          detail::EyeDomeLighting(color_.data(), depth_.data(), log_depth_.data(), w, h,
                                  frame_.settings, edl_out_.data(), y0, std::min(h, y0 + kRows));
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
  std::unique_ptr<WorkerPool> pool_;
  detail::Simd simd_ = detail::BestSimd();
  std::vector<detail::TileBins> bins_;           // one per worker thread
  std::vector<uint64_t> tile_keys_;              // the frame's keys, tile after tile
  std::vector<uint32_t> color_, ids_, edl_out_;  // rows bottom-up (window coordinates)
  std::vector<float> depth_, log_depth_;
  std::unique_ptr<detail::GlDisplay> display_;
};

}  // namespace

core::Result<std::unique_ptr<Backend>> CreateCpuBackend(const BackendOptions& options) {
  return std::unique_ptr<Backend>(std::make_unique<CpuBackend>(options));
}

}  // namespace pw::render
