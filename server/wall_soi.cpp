#include "server/wall_soi.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>

#include "soi/cut_cache.h"
#include "soi/reconstruct.h"
#include "soi/soi_file.h"
#include "soi/sources.h"

namespace pw::server {

namespace {

// A frustum is centred with square pixels on a w x h grid when it is symmetric and its
// width-to-height ratio is the grid's: then the canvas is the centred window of the
// standalone walkthrough, whose horizontal field of view follows the vertical one and the
// aspect ratio exactly as there.
bool CentredSquare(const core::Frustum& f, int w, int h) {
  const double aspect = double(w) / double(h);
  return f.l == -f.r && f.b == -f.t && f.t > 0 && std::abs(f.r / f.t - aspect) <= 1e-9 * aspect;
}

void SetWindow(soi::OutputView& ov, const core::Frustum& f, const core::View& view, int w, int h) {
  if (CentredSquare(f, w, h)) {
    ov.hfov = 2 * std::atan(std::tan(0.5 * view.fov_y) * double(w) / double(h));
  } else {
    ov.tan_left = f.l / f.n;
    ov.tan_right = f.r / f.n;
    ov.tan_bottom = f.b / f.n;
    ov.tan_top = f.t / f.n;
  }
}

}  // namespace

struct WallSoiRenderer::Impl {
  std::unique_ptr<soi::SoiReader> reader;  // before the cache, which refers to it
  std::unique_ptr<soi::CutCache> cache;
  int width = 0, height = 0;
  viewer::CanvasPlacement canvas;
  double time = 0;
  bool has_time = false, has_last = false;
  double last_time = 0;
  core::Vec3d last_eye;
  image::Image image;
  WallSoiFrame frame;
  uint64_t frames = 0;
  int threads = 1;
};

WallSoiRenderer::WallSoiRenderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
WallSoiRenderer::~WallSoiRenderer() = default;

core::Result<std::unique_ptr<WallSoiRenderer>> WallSoiRenderer::Create(const std::string& soi,
                                                                       int width, int height,
                                                                       uint64_t cache_bytes,
                                                                       int threads) {
  auto impl = std::make_unique<Impl>();
  PW_TRY_ASSIGN(impl->reader, soi::SoiReader::Open(soi));
  soi::CutCacheOptions co;
  co.capacity_bytes = cache_bytes;
  PW_TRY_ASSIGN(impl->cache, soi::CutCache::Create(*impl->reader, co));
  impl->width = width;
  impl->height = height;
  impl->threads = std::max(1, threads);
  impl->image = image::Image(width, height);
  return std::unique_ptr<WallSoiRenderer>(new WallSoiRenderer(std::move(impl)));
}

void WallSoiRenderer::SetTime(double seconds) {
  impl_->time = seconds;
  impl_->has_time = true;
}

void WallSoiRenderer::SetCanvas(const viewer::CanvasPlacement& canvas) { impl_->canvas = canvas; }

const WallSoiFrame& WallSoiRenderer::last_frame() const { return impl_->frame; }

core::Result<viewer::FrameStats> WallSoiRenderer::Render(const core::View& view,
                                                         const core::Frustum& tile) {
  Impl& m = *impl_;
  const auto t0 = std::chrono::steady_clock::now();
  // The cut cache steps once per frame from the broadcast view and frame time alone, so that
  // every rank's cache takes the same decisions; before the first frame it loads for the first
  // eye until nothing more is worth fetching, as the standalone walkthrough does.
  const soi::Pose eye = soi::EyePose(view);
  const core::Vec3d forward = core::Rotate(view.orientation, {0, 0, -1});
  const double dt = m.has_last && m.has_time ? m.time - m.last_time : 0;
  m.cache->SetObserver(
      soi::PredictObserver(eye.position, forward, m.has_last ? m.last_eye : eye.position, dt));
  const bool first = !m.has_last;
  m.last_eye = eye.position;
  m.last_time = m.time;
  m.has_last = true;
  if (first) PW_TRY(m.cache->Fill());
  PW_TRY(m.cache->Update());
  const soi::EyeSources src = soi::SourcesAtEye(m.cache->Cut(), eye.position.x, eye.position.y);

  soi::OutputView ov;
  ov.width = m.width;
  ov.height = m.height;
  ov.pose = eye;
  if (m.canvas.width > 0) {
    ov.canvas_width = m.canvas.width;
    ov.canvas_height = m.canvas.height;
    ov.canvas_x = m.canvas.x;
    ov.canvas_y = m.canvas.height - m.canvas.y - m.height;  // bottom-up origin -> top-down
    SetWindow(ov, m.canvas.global, view, m.canvas.width, m.canvas.height);
  } else {
    SetWindow(ov, tile, view, m.width, m.height);
  }
  const soi::Pixels8 px = soi::Reconstruct(m.reader->index().header.camera, m.reader->proxy(), ov,
                                           src.sources, {.threads = m.threads});
  if (px.width != m.width || px.height != m.height)
    return core::Fail("soi: reconstruction of ", std::to_string(px.width), "x",
                      std::to_string(px.height), " pixels for a ", std::to_string(m.width), "x",
                      std::to_string(m.height), " tile");
  for (size_t i = 0; i < size_t(m.width) * size_t(m.height); ++i) {
    for (size_t c = 0; c < 3; ++c) m.image.rgba[i * 4 + c] = px.data[i * 3 + c];
    m.image.rgba[i * 4 + 3] = 255;
  }

  const soi::CutStats st = m.cache->Stats();
  WallSoiFrame& f = m.frame;
  f.quality_ratio = m.cache->QualityRatio(eye.position.x, eye.position.y);
  f.cut_nodes = src.cut.size();
  f.cache_bytes = st.bytes;
  f.fetched = st.fetched;
  f.evicted = st.evicted;
  f.images = src.location.count;
  f.clamped = src.location.clamped;
  f.nodes = src.nodes;
  f.sources_fingerprint = src.fingerprint;
  viewer::FrameStats fs;
  fs.frame = m.frames++;
  fs.cache_resident_bytes = st.bytes;
  fs.frame_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return fs;
}

core::Result<image::Image> WallSoiRenderer::ReadColor() { return impl_->image; }

}  // namespace pw::server
