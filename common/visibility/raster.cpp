#include "visibility/raster.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace pw::visibility {

Projector::Projector(const core::View& view, const core::Frustum& frustum, int width, int height)
    : eye_(view.position), fr_(frustum), w_(width), h_(height) {
  core::Mat4d m = core::ViewRotationOnly(view);
  r_ = {m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]};
  // ndc_x = (2n/(r-l)) x/d + ((r+l)/(r-l)) z/d with z = -d  ->  s x/d - o.
  sx_ = 2 * fr_.n / (fr_.r - fr_.l);
  ox_ = (fr_.r + fr_.l) / (fr_.r - fr_.l);
  sy_ = 2 * fr_.n / (fr_.t - fr_.b);
  oy_ = (fr_.t + fr_.b) / (fr_.t - fr_.b);
}

bool Projector::Project(const core::Vec3d& cam, int* px, int* py, float* depth) const {
  double d = -cam.z;
  if (!(d >= fr_.n && d <= fr_.f)) return false;
  double nx = sx_ * cam.x / d - ox_, ny = sy_ * cam.y / d - oy_;
  double fx = (nx + 1) * 0.5 * w_, fy = (1 - ny) * 0.5 * h_;
  if (!(fx >= 0 && fx < w_ && fy >= 0 && fy < h_)) return false;
  *px = int(fx);
  *py = int(fy);
  *depth = float(d);
  return true;
}

bool Projector::ProjectWindow(const core::Vec3d& cam, double* xw, double* yw, float* depth) const {
  double d = -cam.z;
  if (!(d >= fr_.n && d <= fr_.f)) return false;
  double nx = sx_ * cam.x / d - ox_, ny = sy_ * cam.y / d - oy_;
  *xw = (nx + 1) * 0.5 * w_;
  *yw = (ny + 1) * 0.5 * h_;
  *depth = float(d);
  return true;
}

Projector::Rect Projector::BoxRect(const core::Box3d& box, int margin) const {
  Rect r;
  if (box.empty()) return r;
  double dmin = std::numeric_limits<double>::infinity();
  double xmin = dmin, ymin = dmin, xmax = -dmin, ymax = -dmin;
  bool behind = false;
  for (int c = 0; c < 8; ++c) {
    core::Vec3d p{(c & 1) ? box.max.x : box.min.x, (c & 2) ? box.max.y : box.min.y,
                  (c & 4) ? box.max.z : box.min.z};
    core::Vec3d q = ToCamera(p);
    double d = -q.z;
    dmin = std::min(dmin, d);
    if (!(d > 1e-12)) {
      behind = true;
      continue;
    }
    double fx = (sx_ * q.x / d - ox_ + 1) * 0.5 * w_;
    double fy = (1 - (sy_ * q.y / d - oy_)) * 0.5 * h_;
    xmin = std::min(xmin, fx);
    xmax = std::max(xmax, fx);
    ymin = std::min(ymin, fy);
    ymax = std::max(ymax, fy);
  }
  if (dmin > fr_.f) return r;
  if (behind) {
    r = {0, 0, w_ - 1, h_ - 1, 0.0f};
    return r;
  }
  auto clampi = [](double v, int lo, int hi) {
    if (!(v > lo)) return lo;
    if (!(v < hi)) return hi;
    return int(std::floor(v));
  };
  r.x0 = clampi(std::floor(xmin) - margin, 0, w_);
  r.x1 = clampi(std::floor(xmax) + margin, -1, w_ - 1);
  r.y0 = clampi(std::floor(ymin) - margin, 0, h_);
  r.y1 = clampi(std::floor(ymax) + margin, -1, h_ - 1);
  if (xmax + margin < 0 || ymax + margin < 0 || xmin - margin >= w_ || ymin - margin >= h_) {
    r.x1 = r.x0 - 1;
    return r;
  }
  float fd = float(dmin);
  if (double(fd) > dmin) fd = std::nextafter(fd, 0.0f);
  r.depth = std::max(0.0f, fd);
  return r;
}

void DepthIdBuffer::Resize(int w, int h) {
  width = w;
  height = h;
  depth.assign(size_t(w) * size_t(h), std::numeric_limits<float>::infinity());
  id.assign(size_t(w) * size_t(h), 0);
}

void DepthIdBuffer::Clear() {
  std::fill(depth.begin(), depth.end(), std::numeric_limits<float>::infinity());
  std::fill(id.begin(), id.end(), 0u);
}

image::Image DepthIdBuffer::ToImage() const {
  image::Image img(width, height);
  for (size_t i = 0; i < id.size(); ++i) {
    if (id[i] == 0) continue;  // background stays (0, 0, 0, 0)
    EncodeId(id[i], &img.rgba[i * 4]);
  }
  return img;
}

void SplatPoints(const Projector& proj, const octree::NodePoints& pts, size_t count,
                 uint32_t node_id, DepthIdBuffer& buf) {
  count = std::min(count, pts.local.size());
  const core::Vec3d off = proj.ToCamera(pts.origin);
  for (size_t i = 0; i < count; ++i) {
    const core::Vec3f& l = pts.local[i];
    core::Vec3d cam = off + proj.Rotate({double(l.x), double(l.y), double(l.z)});
    int x, y;
    float d;
    if (proj.Project(cam, &x, &y, &d)) buf.Put(x, y, d, node_id);
  }
}

namespace {
// First column (row) of an n-pixel splat centred on window coordinate v (render/batch.h).
int SplatStart(double v, int n) {
  if (n & 1) return int(std::floor(v)) - (n - 1) / 2;
  return int(std::floor(v + 0.5)) - n / 2;
}
}  // namespace

void SplatPoints(const Projector& proj, const octree::NodePoints& pts, size_t count,
                 uint32_t node_id, DepthIdBuffer& buf, const Splat& splat) {
  const bool adaptive = splat.spacing > 0;
  const int fixed = std::clamp(splat.size, 1, 64), max_size = std::clamp(splat.max_size, 1, 64);
  if (!adaptive && fixed == 1) return SplatPoints(proj, pts, count, node_id, buf);
  count = std::min(count, pts.local.size());
  const core::Vec3d off = proj.ToCamera(pts.origin);
  const double k = splat.spacing * proj.focal_px();
  const int w = buf.width, h = buf.height;
  for (size_t i = 0; i < count; ++i) {
    const core::Vec3f& l = pts.local[i];
    core::Vec3d cam = off + proj.Rotate({double(l.x), double(l.y), double(l.z)});
    double xw, yw;
    float d;
    if (!proj.ProjectWindow(cam, &xw, &yw, &d)) continue;
    int n = fixed;
    if (adaptive) {
      const double s = k / double(d);
      n = !(s >= 1) ? 1 : (s >= max_size ? max_size : int(s + 0.5));
    }
    const int x0 = SplatStart(xw, n), y0 = SplatStart(yw, n);
    if (x0 >= w || y0 >= h || x0 + n <= 0 || y0 + n <= 0) continue;
    for (int j = std::max(0, -y0); j < n && y0 + j < h; ++j) {
      const int row = h - 1 - (y0 + j);  // window rows count up, image rows down
      for (int a = std::max(0, -x0); a < n && x0 + a < w; ++a) {
        if (splat.round) {
          const int u = 2 * a - n + 1, v = 2 * j - n + 1;
          if (u * u + v * v > n * n) continue;
        }
        buf.Put(x0 + a, row, d, node_id);
      }
    }
  }
}

TileMask::TileMask(int width, int height)
    : tiles_x((width + kTile - 1) / kTile),
      tiles_y((height + kTile - 1) / kTile),
      active(size_t(tiles_x) * size_t(tiles_y), 1) {}

int TileMask::active_count() const { return int(std::count(active.begin(), active.end(), 1)); }

void DrawBoxIds(const Projector& proj, std::span<const core::Box3d> boxes, int margin,
                const DepthIdBuffer& depth, const TileMask& tiles, image::Image& ids) {
  const int w = proj.width(), h = proj.height();
  if (ids.width != w || ids.height != h) ids = image::Image(w, h);
  const int T = TileMask::kTile;
  for (int ty = 0; ty < tiles.tiles_y; ++ty)
    for (int tx = 0; tx < tiles.tiles_x; ++tx) {
      if (!tiles.active[size_t(ty) * size_t(tiles.tiles_x) + size_t(tx)]) continue;
      for (int y = ty * T; y < std::min(h, (ty + 1) * T); ++y)
        std::fill_n(ids.at(tx * T, y), size_t(std::min(w, (tx + 1) * T) - tx * T) * 4, uint8_t(0));
    }
  // Farthest depth per 8x8 block: a box nearer than nothing in a block cannot pass there.
  constexpr int B = 8;
  const int bw = (w + B - 1) / B, bh = (h + B - 1) / B;
  std::vector<float> block_max(size_t(bw) * size_t(bh), 0.0f);
  for (int y = 0; y < h; ++y) {
    const float* drow = &depth.depth[size_t(y) * size_t(w)];
    float* brow = &block_max[size_t(y / B) * size_t(bw)];
    for (int x = 0; x < w; ++x) brow[x / B] = std::max(brow[x / B], drow[x]);
  }
  // Farthest boxes first, so the nearest box at a pixel keeps its ID (no depth writes).
  const size_t n = std::min<size_t>(boxes.size(), kMaxId);
  std::vector<Projector::Rect> rects(n);
  std::vector<uint32_t> order(n);
  for (size_t j = 0; j < n; ++j) {
    rects[j] = proj.BoxRect(boxes[j], margin);
    order[j] = uint32_t(j);
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t a, uint32_t b) { return rects[a].depth > rects[b].depth; });
  for (uint32_t j : order) {
    const Projector::Rect& r = rects[j];
    if (!r.valid()) continue;
    uint8_t code[4];
    EncodeId(j + 1, code);
    for (int by = r.y0 / B; by <= r.y1 / B; ++by)
      for (int bx = r.x0 / B; bx <= r.x1 / B; ++bx) {
        if (!tiles.active[size_t(by * B / T) * size_t(tiles.tiles_x) + size_t(bx * B / T)])
          continue;
        if (r.depth > block_max[size_t(by) * size_t(bw) + size_t(bx)]) continue;
        int y0 = std::max(r.y0, by * B), y1 = std::min(r.y1, by * B + B - 1);
        int x0 = std::max(r.x0, bx * B), x1 = std::min(r.x1, bx * B + B - 1);
        for (int y = y0; y <= y1; ++y) {
          const float* drow = &depth.depth[size_t(y) * size_t(w)];
          for (int x = x0; x <= x1; ++x)
            if (r.depth <= drow[x]) std::copy_n(code, 4, ids.at(x, y));
        }
      }
  }
  (void)bh;
}

void DepthMax::Build(const DepthIdBuffer& depth) {
  depth_ = &depth;
  const int w = depth.width, h = depth.height;
  bw_ = (w + kBlock - 1) / kBlock;
  bh_ = (h + kBlock - 1) / kBlock;
  tw_ = (w + kTile - 1) / kTile;
  th_ = (h + kTile - 1) / kTile;
  block_.assign(size_t(bw_) * size_t(bh_), 0.0f);
  tile_.assign(size_t(tw_) * size_t(th_), 0.0f);
  for (int y = 0; y < h; ++y) {
    const float* row = &depth.depth[size_t(y) * size_t(w)];
    float* brow = &block_[size_t(y / kBlock) * size_t(bw_)];
    for (int x = 0; x < w; ++x) brow[x / kBlock] = std::max(brow[x / kBlock], row[x]);
  }
  constexpr int k = kTile / kBlock;
  for (int by = 0; by < bh_; ++by)
    for (int bx = 0; bx < bw_; ++bx) {
      float& t = tile_[size_t(by / k) * size_t(tw_) + size_t(bx / k)];
      t = std::max(t, block_[size_t(by) * size_t(bw_) + size_t(bx)]);
    }
}

bool DepthMax::RectVisible(const Projector::Rect& r) const {
  if (!r.valid() || !depth_) return false;
  const int w = depth_->width;
  constexpr int k = kTile / kBlock;
  for (int ty = r.y0 / kTile; ty <= r.y1 / kTile; ++ty)
    for (int tx = r.x0 / kTile; tx <= r.x1 / kTile; ++tx) {
      if (r.depth > tile_[size_t(ty) * size_t(tw_) + size_t(tx)]) continue;
      const int by0 = std::max(r.y0 / kBlock, ty * k),
                by1 = std::min(r.y1 / kBlock, ty * k + k - 1);
      const int bx0 = std::max(r.x0 / kBlock, tx * k),
                bx1 = std::min(r.x1 / kBlock, tx * k + k - 1);
      for (int by = by0; by <= by1; ++by)
        for (int bx = bx0; bx <= bx1; ++bx) {
          if (r.depth > block_[size_t(by) * size_t(bw_) + size_t(bx)]) continue;
          const int y0 = std::max(r.y0, by * kBlock), y1 = std::min(r.y1, by * kBlock + kBlock - 1);
          const int x0 = std::max(r.x0, bx * kBlock), x1 = std::min(r.x1, bx * kBlock + kBlock - 1);
          // Inside the rectangle and clipped by the image only: the block's maximum is a pixel
          // of the rectangle.
          const bool whole = y0 == by * kBlock && x0 == bx * kBlock &&
                             (y1 == by * kBlock + kBlock - 1 || y1 == depth_->height - 1) &&
                             (x1 == bx * kBlock + kBlock - 1 || x1 == w - 1);
          if (whole) return true;
          for (int y = y0; y <= y1; ++y) {
            const float* row = &depth_->depth[size_t(y) * size_t(w)];
            for (int x = x0; x <= x1; ++x)
              if (r.depth <= row[x]) return true;
          }
        }
    }
  return false;
}

std::vector<uint32_t> ReadBackIds(const image::Image& ids, TileMask& tiles) {
  std::vector<uint32_t> seen;
  const int T = TileMask::kTile;
  for (int ty = 0; ty < tiles.tiles_y; ++ty)
    for (int tx = 0; tx < tiles.tiles_x; ++tx) {
      uint8_t& act = tiles.active[size_t(ty) * size_t(tiles.tiles_x) + size_t(tx)];
      if (!act) continue;
      bool any = false;
      uint32_t last = 0;
      for (int y = ty * T; y < std::min(ids.height, (ty + 1) * T); ++y)
        for (int x = tx * T; x < std::min(ids.width, (tx + 1) * T); ++x) {
          uint32_t id = DecodeId(ids.at(x, y));
          if (id == 0) continue;
          any = true;
          if (id != last) {
            seen.push_back(id);
            last = id;
          }
        }
      if (!any) act = 0;
    }
  std::sort(seen.begin(), seen.end());
  seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
  return seen;
}

Accuracy CompareIds(std::span<const uint32_t> a, std::span<const uint32_t> b) {
  Accuracy acc;
  size_t n = std::max(a.size(), b.size());
  acc.pixels = n;
  for (size_t i = 0; i < n; ++i) {
    bool in_a = i < a.size(), in_b = i < b.size();
    uint32_t va = in_a ? a[i] : 0, vb = in_b ? b[i] : 0;
    bool match = in_a && in_b && va == vb;
    if (va != 0 || vb != 0 || !match) ++acc.foreground_pixels;
    if (!match) ++acc.wrong;
  }
  acc.all = n ? double(n - acc.wrong) / double(n) : 1.0;
  acc.foreground = acc.foreground_pixels
                       ? double(acc.foreground_pixels - acc.wrong) / double(acc.foreground_pixels)
                       : 1.0;
  return acc;
}

core::Result<Accuracy> CompareIdImages(const image::Image& a, const image::Image& b) {
  if (a.width != b.width || a.height != b.height)
    return core::Fail("accuracy: image sizes differ: ", std::to_string(a.width), "x",
                      std::to_string(a.height), " against ", std::to_string(b.width), "x",
                      std::to_string(b.height));
  std::vector<uint32_t> ia(size_t(a.width) * size_t(a.height)), ib(ia.size());
  for (size_t i = 0; i < ia.size(); ++i) {
    ia[i] = DecodeId(&a.rgba[i * 4]);
    ib[i] = DecodeId(&b.rgba[i * 4]);
  }
  return CompareIds(ia, ib);
}

Accuracy SurfaceAccuracies(std::span<const uint32_t> ids, std::span<const float> depth,
                           std::span<const uint32_t> exact_ids, std::span<const float> exact_depth,
                           const std::vector<octree::Node>& nodes) {
  Accuracy acc;
  const size_t n = std::min({ids.size(), depth.size(), exact_ids.size(), exact_depth.size()});
  acc.pixels = n;
  if (n == 0) return acc;
  for (size_t i = 0; i < n; ++i) {
    const bool a = ids[i] != 0, b = exact_ids[i] != 0;
    if (!a && !b) continue;
    ++acc.foreground_pixels;
    bool good = false;
    if (a && b) {
      const size_t mine = size_t(ids[i] - 1), exact = size_t(exact_ids[i] - 1);
      const double spacing = std::max(mine < nodes.size() ? nodes[mine].spacing : 0.0,
                                      exact < nodes.size() ? nodes[exact].spacing : 0.0);
      const double tol = std::max(2 * spacing, 0.005 * double(exact_depth[i]));
      good = std::fabs(double(depth[i]) - double(exact_depth[i])) <= tol;
    }
    acc.wrong += !good;
  }
  acc.all = double(n - acc.wrong) / double(n);
  acc.foreground = acc.foreground_pixels
                       ? double(acc.foreground_pixels - acc.wrong) / double(acc.foreground_pixels)
                       : 1.0;
  return acc;
}

double SurfaceAccuracy(std::span<const uint32_t> ids, std::span<const float> depth,
                       std::span<const uint32_t> exact_ids, std::span<const float> exact_depth,
                       const std::vector<octree::Node>& nodes) {
  return SurfaceAccuracies(ids, depth, exact_ids, exact_depth, nodes).all;
}

double ColorPsnr(const image::Image& frame, const image::Image& exact) {
  if (frame.width != exact.width || frame.height != exact.height ||
      frame.rgba.size() != exact.rgba.size())
    return -1;
  double se = 0;
  size_t samples = 0;
  for (size_t i = 0; i + 3 < frame.rgba.size(); i += 4)
    for (size_t c = 0; c < 3; ++c) {
      const double d = double(frame.rgba[i + c]) - double(exact.rgba[i + c]);
      se += d * d;
      ++samples;
    }
  if (samples == 0 || se == 0) return 100.0;
  return std::min(100.0, 10.0 * std::log10(255.0 * 255.0 * double(samples) / se));
}

}  // namespace pw::visibility
