#include "soi/reconstruct.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

namespace pw::soi {

bool OutputRay(const OutputView& view, int x, int y, core::Vec3d& dir) {
  core::Vec3d d;
  if (view.kind == OutputView::Kind::kOmni) {
    const auto u = Unproject(view.omni, {x + 0.5, y + 0.5});
    if (!u) return false;
    d = *u;
  } else {
    // The canvas and this pixel's place in it (the view itself when it is the whole canvas).
    const bool part = view.canvas_width > 0;
    const int cw = part ? view.canvas_width : view.width;
    const int ch = part ? view.canvas_height : view.height;
    const int cx = part ? view.canvas_x + x : x, cy = part ? view.canvas_y + y : y;
    if (view.kind == OutputView::Kind::kPlanar && view.off_axis()) {
      const double tx = view.tan_left + (cx + 0.5) / cw * (view.tan_right - view.tan_left);
      const double ty = view.tan_top - (cy + 0.5) / ch * (view.tan_top - view.tan_bottom);
      d = core::Normalized(core::Vec3d{1, -tx, ty});
    } else {
      const double f = 0.5 * cw / std::tan(0.5 * view.hfov);
      const double sx = cx + 0.5 - 0.5 * cw, sy = cy + 0.5 - 0.5 * ch;
      if (view.kind == OutputView::Kind::kPlanar) {
        d = core::Normalized(core::Vec3d{f, -sx, -sy});
      } else {
        const double az = -sx / cw * view.hfov;
        const double fa = cw / view.hfov;  // pixels per radian at the horizon
        d = core::Normalized(core::Vec3d{std::cos(az), std::sin(az), -sy / fa});
      }
    }
  }
  dir = CameraToWorld(view.pose.heading, d);
  return true;
}

namespace {

constexpr int kMaxFastSources = 4;

double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

struct SourceXf {
  core::Vec3d position;
  double cos_h = 1, sin_h = 0;  // of the source's heading: world -> camera rotates by -heading
  const Pixels8* image = nullptr;
  double weight = 0;
  double rim2 = 0;  // catadioptric: squared radius one pixel inside the image disc
};

// Where one output pixel lands in each source.
struct Mapped {
  bool ray = false;
  int64_t face = -1;   // proxy face hit, -1 where the ray misses it (or in unwarped mode)
  unsigned seen = 0;   // bit per source: the point projects into its image
  unsigned inner = 0;  // bit per source: and at least a pixel inside a catadioptric disc's rim
  double u[kMaxFastSources] = {}, v[kMaxFastSources] = {};
};

class Mapper {
 public:
  Mapper(const OmniCamera& cam, const Proxy& proxy, const OutputView& view,
         const std::vector<Source>& sources, WarpMode mode)
      : cam_(cam), proj_(cam), proxy_(proxy), view_(view), mode_(mode) {
    const double big_r = 0.5 * std::min(cam.width, cam.height);
    for (const Source& s : sources) {
      if (!s.image || !(s.weight > 0)) continue;
      SourceXf x;
      x.position = s.pose.position;
      x.cos_h = std::cos(s.pose.heading);
      x.sin_h = std::sin(s.pose.heading);
      x.image = s.image;
      x.weight = s.weight;
      x.rim2 = (big_r - 1) * (big_r - 1);
      src_.push_back(x);
    }
  }
  size_t count() const { return src_.size(); }
  const SourceXf& source(size_t i) const { return src_[i]; }
  const OmniCamera& camera() const { return cam_; }

  // The exact mapping of pixel (x, y); only the first kMaxFastSources sources are stored.
  Mapped Map(int x, int y) const {
    Mapped m;
    core::Vec3d d;
    if (!OutputRay(view_, x, y, d)) return m;
    m.ray = true;
    core::Vec3d hit;
    bool at_infinity = mode_ == WarpMode::kUnwarped;
    if (!at_infinity) {
      const auto h = proxy_.IntersectFace(view_.pose.position, d);
      if (h) {
        hit = view_.pose.position + d * h->t;
        m.face = int64_t(h->face);
      } else {
        at_infinity = true;
      }
    }
    const double cx = 0.5 * cam_.width, cy = 0.5 * cam_.height;
    for (size_t i = 0; i < src_.size() && i < size_t(kMaxFastSources); ++i) {
      const SourceXf& s = src_[i];
      const core::Vec3d w = at_infinity ? d : hit - s.position;
      const core::Vec3d c{s.cos_h * w.x + s.sin_h * w.y, -s.sin_h * w.x + s.cos_h * w.y, w.z};
      Pixel px;
      if (!proj_(c, px)) continue;
      m.seen |= 1u << i;
      m.u[i] = px.u;
      m.v[i] = px.v;
      const bool inner = cam_.model != OmniModel::kCatadioptric ||
                         (px.u - cx) * (px.u - cx) + (px.v - cy) * (px.v - cy) <= s.rim2;
      if (inner) m.inner |= 1u << i;
    }
    return m;
  }

 private:
  OmniCamera cam_;
  Projector proj_;
  const Proxy& proxy_;
  const OutputView& view_;
  WarpMode mode_;
  std::vector<SourceXf> src_;
};

void Store(uint8_t* o, const double acc[3], double wsum) {
  if (!(wsum > 0)) return;
  for (int c = 0; c < 3; ++c) o[c] = uint8_t(std::clamp(std::lround(acc[c] / wsum), 0L, 255L));
}

void BlendMapped(const Mapper& mp, const Mapped& m, uint8_t* o) {
  if (!m.ray) return;
  double acc[3] = {0, 0, 0}, wsum = 0;
  for (size_t i = 0; i < mp.count(); ++i) {
    if (!(m.seen >> i & 1u)) continue;
    double rgb[3];
    Sample(mp.camera(), *mp.source(i).image, m.u[i], m.v[i], rgb);
    const double w = mp.source(i).weight;
    for (int c = 0; c < 3; ++c) acc[c] += w * rgb[c];
    wsum += w;
  }
  Store(o, acc, wsum);
}

bool SamePlane(const Proxy& proxy, int64_t a, int64_t b) {
  if (a < 0 || b < 0) return a == b;
  return proxy.Coplanar(uint32_t(a), uint32_t(b));
}

// Whether the cell can be interpolated, and which sources it blends.
bool Interpolable(const Mapper& mp, const Proxy& proxy, const Mapped* corner, const Mapped& centre,
                  double ax, double ay, double tolerance, unsigned& use) {
  const Mapped* all[5] = {&corner[0], &corner[1], &corner[2], &corner[3], &centre};
  for (const Mapped* m : all)
    if (!m->ray || !SamePlane(proxy, m->face, corner[0].face)) return false;
  use = 0;
  const double half_w = 0.5 * mp.camera().width;
  const bool wraps = mp.camera().model == OmniModel::kEquirectangular;
  for (size_t i = 0; i < mp.count(); ++i) {
    const unsigned bit = 1u << i;
    int inner = 0, seen = 0;
    for (const Mapped* m : all) {
      inner += (m->inner & bit) != 0;
      seen += (m->seen & bit) != 0;
    }
    if (seen == 0) continue;
    if (inner != 5) return false;
    if (wraps) {  // the cell must not straddle the panorama's seam
      const double lo = std::min({corner[0].u[i], corner[1].u[i], corner[2].u[i], corner[3].u[i]});
      const double hi = std::max({corner[0].u[i], corner[1].u[i], corner[2].u[i], corner[3].u[i]});
      if (hi - lo > half_w) return false;
    }
    const double u = (1 - ay) * ((1 - ax) * corner[0].u[i] + ax * corner[1].u[i]) +
                     ay * ((1 - ax) * corner[2].u[i] + ax * corner[3].u[i]);
    const double v = (1 - ay) * ((1 - ax) * corner[0].v[i] + ax * corner[1].v[i]) +
                     ay * ((1 - ax) * corner[2].v[i] + ax * corner[3].v[i]);
    if (std::abs(u - centre.u[i]) > tolerance || std::abs(v - centre.v[i]) > tolerance)
      return false;
    use |= bit;
  }
  return true;
}

// Fills the pixels [x0, x1) x [y0, y1) of an interpolable cell whose corner pixels are
// (cx0, cy0)..(cx1, cy1).
void FillCell(const Mapper& mp, const Mapped* corner, unsigned use, int cx0, int cy0, int cx1,
              int cy1, int x0, int x1, int y0, int y1, Pixels8& out) {
  const double sx = cx1 > cx0 ? 1.0 / (cx1 - cx0) : 0, sy = cy1 > cy0 ? 1.0 / (cy1 - cy0) : 0;
  double wsum = 0;
  for (size_t i = 0; i < mp.count(); ++i)
    if (use >> i & 1u) wsum += mp.source(i).weight;
  if (!(wsum > 0)) return;
  for (int y = y0; y < y1; ++y) {
    const double ay = (y - cy0) * sy;
    double ul[kMaxFastSources], vl[kMaxFastSources], du[kMaxFastSources], dv[kMaxFastSources];
    for (size_t i = 0; i < mp.count(); ++i) {
      if (!(use >> i & 1u)) continue;
      ul[i] = (1 - ay) * corner[0].u[i] + ay * corner[2].u[i];
      vl[i] = (1 - ay) * corner[0].v[i] + ay * corner[2].v[i];
      du[i] = ((1 - ay) * corner[1].u[i] + ay * corner[3].u[i] - ul[i]) * sx;
      dv[i] = ((1 - ay) * corner[1].v[i] + ay * corner[3].v[i] - vl[i]) * sx;
    }
    uint8_t* row = &out.data[(size_t(y) * size_t(out.width)) * 3];
    for (int x = x0; x < x1; ++x) {
      const double ax = x - cx0;
      double acc[3] = {0, 0, 0};
      for (size_t i = 0; i < mp.count(); ++i) {
        if (!(use >> i & 1u)) continue;
        double rgb[3];
        Sample(mp.camera(), *mp.source(i).image, ul[i] + du[i] * ax, vl[i] + dv[i] * ax, rgb);
        const double w = mp.source(i).weight;
        for (int c = 0; c < 3; ++c) acc[c] += w * rgb[c];
      }
      Store(row + size_t(x) * 3, acc, wsum);
    }
  }
}

// Grid lines along one axis of a view that is the pixels [offset, offset + n) of a canvas of
// `canvas` pixels: every multiple of `cell` and the canvas's last pixel, in the view's
// coordinates, from the last line at or before the view's first pixel to the first at or after
// its last. Lines outside the view are mapped too, so a tile's cells are the canvas's cells and
// tiles stitch to the canvas bit for bit. Cell i fills the view's pixels [fill[i].first,
// fill[i].second): its left line up to its right line, which only the canvas's last cell owns.
struct GridAxis {
  std::vector<int> line;
  std::vector<std::pair<int, int>> fill;
};

GridAxis GridLines(int offset, int n, int canvas, int cell) {
  GridAxis g;
  const int last = canvas - 1;
  for (int c = offset / cell * cell;; c += cell) {  // from the last multiple at or before offset
    if (c >= last) {
      g.line.push_back(last);
      break;
    }
    g.line.push_back(c);
    if (g.line.size() >= 2 && c >= offset + n - 1) break;
  }
  if (g.line.size() == 1) g.line.push_back(last);  // a one-pixel canvas: one degenerate cell
  for (size_t i = 0; i + 1 < g.line.size(); ++i) {
    const int a = std::max(g.line[i], offset);
    const int b = std::min(g.line[i + 1] == last ? last + 1 : g.line[i + 1], offset + n);
    g.fill.push_back({a - offset, b - offset});
  }
  for (int& l : g.line) l -= offset;
  return g;
}

// Cell rows [row0, row1) of the grid: vertices at multiples of `cell`, plus the last pixel.
void RenderBand(const Mapper& mp, const Proxy& proxy, const GridAxis& ax_x, const GridAxis& ax_y,
                size_t row0, size_t row1, double tolerance, Pixels8& out, ReconstructStats& stats) {
  using Clock = std::chrono::steady_clock;
  const std::vector<int>& gx = ax_x.line;
  const std::vector<int>& gy = ax_y.line;
  std::vector<Mapped> top(gx.size()), bottom(gx.size());
  auto t0 = Clock::now();
  for (size_t i = 0; i < gx.size(); ++i) top[i] = mp.Map(gx[i], gy[row0]);
  for (size_t r = row0; r < row1; ++r) {
    const int y0 = gy[r], y1 = gy[r + 1];
    for (size_t i = 0; i < gx.size(); ++i) bottom[i] = mp.Map(gx[i], y1);
    const auto [ya, ye] = ax_y.fill[r];
    for (size_t c = 0; c + 1 < gx.size(); ++c) {
      const int x0 = gx[c], x1 = gx[c + 1];
      const auto [xa, xe] = ax_x.fill[c];
      if (xa >= xe || ya >= ye) continue;
      const Mapped corner[4] = {top[c], top[c + 1], bottom[c], bottom[c + 1]};
      // Offsets from the cell's corner, the same in a tile as in its canvas.
      const int mx = x0 + (x1 - x0) / 2, my = y0 + (y1 - y0) / 2;
      unsigned use = 0;
      bool fast = mp.count() <= size_t(kMaxFastSources) && x1 - x0 >= 2 && y1 - y0 >= 2;
      if (fast) {
        const Mapped centre = mp.Map(mx, my);
        fast = Interpolable(mp, proxy, corner, centre, double(mx - x0) / (x1 - x0),
                            double(my - y0) / (y1 - y0), tolerance, use);
      }
      const auto t1 = Clock::now();
      stats.grid_seconds += Seconds(t0, t1);
      ++stats.cells;
      if (fast) {
        FillCell(mp, corner, use, x0, y0, x1, y1, xa, xe, ya, ye, out);
        ++stats.interpolated_cells;
        t0 = Clock::now();
        stats.interpolated_seconds += Seconds(t1, t0);
        continue;
      }
      stats.exact_pixels += uint64_t(xe - xa) * uint64_t(ye - ya);
      for (int y = ya; y < ye; ++y)
        for (int x = xa; x < xe; ++x)
          BlendMapped(mp, mp.Map(x, y), &out.data[(size_t(y) * size_t(out.width) + size_t(x)) * 3]);
      t0 = Clock::now();
      stats.exact_seconds += Seconds(t1, t0);
    }
    std::swap(top, bottom);
  }
}

// Every pixel mapped exactly (cell 1, or more sources than a cell stores).
void RenderExact(const OmniCamera& cam, const Proxy& proxy, const OutputView& view,
                 const std::vector<Source>& sources, WarpMode mode, int y0, int y1, Pixels8& out) {
  const Projector proj(cam);
  for (int y = y0; y < y1; ++y)
    for (int x = 0; x < out.width; ++x) {
      core::Vec3d d;
      if (!OutputRay(view, x, y, d)) continue;
      core::Vec3d hit;
      bool at_infinity = mode == WarpMode::kUnwarped;
      if (!at_infinity) {
        const auto t = proxy.Intersect(view.pose.position, d);
        if (t)
          hit = view.pose.position + d * *t;
        else
          at_infinity = true;
      }
      double acc[3] = {0, 0, 0}, wsum = 0;
      for (const Source& s : sources) {
        if (!s.image || !(s.weight > 0)) continue;
        const core::Vec3d dir = at_infinity ? d : hit - s.pose.position;
        Pixel px;
        if (!proj(WorldToCamera(s.pose.heading, dir), px)) continue;
        double rgb[3];
        Sample(cam, *s.image, px.u, px.v, rgb);
        for (int c = 0; c < 3; ++c) acc[c] += s.weight * rgb[c];
        wsum += s.weight;
      }
      Store(&out.data[(size_t(y) * size_t(out.width) + size_t(x)) * 3], acc, wsum);
    }
}

}  // namespace

Pixels8 Reconstruct(const OmniCamera& cam, const Proxy& proxy, const OutputView& view,
                    const std::vector<Source>& sources, const ReconstructOptions& options,
                    ReconstructStats* stats) {
  const int w = view.kind == OutputView::Kind::kOmni ? view.omni.width : view.width;
  const int h = view.kind == OutputView::Kind::kOmni ? view.omni.height : view.height;
  Pixels8 out;
  out.width = w;
  out.height = h;
  out.channels = 3;
  out.data.assign(size_t(std::max(w, 0)) * size_t(std::max(h, 0)) * 3, 0);
  if (w <= 0 || h <= 0) return out;
  const int threads = std::clamp(options.threads, 1, 64);
  const Mapper mapper(cam, proxy, view, sources, options.mode);
  std::vector<std::thread> pool;
  std::vector<ReconstructStats> part(static_cast<size_t>(threads));
  if (options.cell <= 1 || mapper.count() > size_t(kMaxFastSources)) {
    auto band = [&](int t) {
      const auto t0 = std::chrono::steady_clock::now();
      RenderExact(cam, proxy, view, sources, options.mode, h * t / threads, h * (t + 1) / threads,
                  out);
      part[size_t(t)].exact_seconds = Seconds(t0, std::chrono::steady_clock::now());
      part[size_t(t)].exact_pixels =
          uint64_t(w) * uint64_t(h * (t + 1) / threads - h * t / threads);
    };
    for (int t = 1; t < threads; ++t) pool.emplace_back(band, t);
    band(0);
    for (auto& t : pool) t.join();
  } else {
    const int cell = options.cell;
    // A wall tile's grid is its canvas's (OutputView::canvas_*), so that tiles stitch exactly.
    const bool in_canvas = view.kind != OutputView::Kind::kOmni && view.canvas_width > 0 &&
                           view.canvas_height > 0 && view.canvas_x >= 0 && view.canvas_y >= 0 &&
                           view.canvas_x + w <= view.canvas_width &&
                           view.canvas_y + h <= view.canvas_height;
    const GridAxis gx =
        in_canvas ? GridLines(view.canvas_x, w, view.canvas_width, cell) : GridLines(0, w, w, cell);
    const GridAxis gy = in_canvas ? GridLines(view.canvas_y, h, view.canvas_height, cell)
                                  : GridLines(0, h, h, cell);
    const size_t rows = gy.line.size() - 1;
    auto band = [&](int t) {
      const size_t r0 = rows * size_t(t) / size_t(threads),
                   r1 = rows * size_t(t + 1) / size_t(threads);
      if (r0 < r1)
        RenderBand(mapper, proxy, gx, gy, r0, r1, options.tolerance, out, part[size_t(t)]);
    };
    for (int t = 1; t < threads; ++t) pool.emplace_back(band, t);
    band(0);
    for (auto& t : pool) t.join();  // before the grid the threads read goes out of scope
  }
  if (stats) {
    *stats = {};
    for (const ReconstructStats& p : part) {
      stats->cells += p.cells;
      stats->interpolated_cells += p.interpolated_cells;
      stats->exact_pixels += p.exact_pixels;
      stats->grid_seconds += p.grid_seconds;
      stats->interpolated_seconds += p.interpolated_seconds;
      stats->exact_seconds += p.exact_seconds;
    }
  }
  return out;
}

}  // namespace pw::soi
