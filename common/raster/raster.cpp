// The CPU triangle rasteriser (raster.h).
#include "raster/raster.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace pw::raster {

using core::Vec3d;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A vertex of the clipped polygon: camera point and its barycentrics in the original triangle.
struct ClipVertex {
  Vec3d p;
  Vec3d bary;
};

bool LexLess(const Vec3d& a, const Vec3d& b) {
  if (a.x != b.x) return a.x < b.x;
  if (a.y != b.y) return a.y < b.y;
  return a.z < b.z;
}

// The point of segment (p, q) at camera z = near, computed from the lexicographically smaller
// end so that two triangles sharing the edge get bit-identical vertices.
ClipVertex NearIntersection(const ClipVertex& p, const ClipVertex& q, double near_z) {
  const ClipVertex& lo = LexLess(p.p, q.p) ? p : q;
  const ClipVertex& hi = LexLess(p.p, q.p) ? q : p;
  const double s = (near_z - lo.p.z) / (hi.p.z - lo.p.z);
  ClipVertex r;
  r.p = lo.p + (hi.p - lo.p) * s;
  r.p.z = near_z;
  r.bary = lo.bary + (hi.bary - lo.bary) * s;
  return r;
}

// Sutherland-Hodgman against z >= near (at most 4 vertices out of a triangle).
int ClipNear(const ClipVertex in[3], double near_z, ClipVertex out[4]) {
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    const ClipVertex& cur = in[i];
    const ClipVertex& nxt = in[(i + 1) % 3];
    const bool cin = cur.p.z >= near_z, nin = nxt.p.z >= near_z;
    if (cin) out[n++] = cur;
    if (cin != nin) out[n++] = NearIntersection(cur, nxt, near_z);
  }
  return n;
}

struct ScreenVertex {
  double u = 0, v = 0;  // image coordinates
  double w = 0;         // 1 / camera z
  Vec3d bary;           // barycentrics in the original triangle
};

bool ScreenLess(const ScreenVertex& a, const ScreenVertex& b) {
  if (a.u != b.u) return a.u < b.u;
  return a.v < b.v;
}

// Edge function of the directed edge (p, q) at (x, y), evaluated from the canonical (smaller)
// end: the edge (q, p) gives exactly the negated value, bit for bit.
struct Edge {
  double pu = 0, pv = 0, du = 0, dv = 0;  // canonical start and direction
  double sign = 1;
  void Set(const ScreenVertex& p, const ScreenVertex& q) {
    const bool swap = ScreenLess(q, p);
    const ScreenVertex& a = swap ? q : p;
    const ScreenVertex& b = swap ? p : q;
    pu = a.u;
    pv = a.v;
    du = b.u - a.u;
    dv = b.v - a.v;
    sign = swap ? -1 : 1;
  }
  double operator()(double x, double y) const { return sign * (du * (y - pv) - dv * (x - pu)); }
  // Gradient of the edge function (times `orient`): owns a tie when the point moved by
  // (e^2, e) falls inside.
  bool OwnsTie(double orient) const {
    const double gu = -sign * dv * orient, gv = sign * du * orient;
    return gv > 0 || (gv == 0 && gu > 0);
  }
};

// Rasterises one screen-space triangle; returns the number of fragments (-1: zero area).
long RasterizeScreen(const Camera& cam, const ScreenVertex& s0, const ScreenVertex& s1,
                     const ScreenVertex& s2, const FragmentFn& fn, bool& in_image) {
  Edge e0, e1, e2;
  e0.Set(s1, s2);
  e1.Set(s2, s0);
  e2.Set(s0, s1);
  const double area = e0(s0.u, s0.v);  // twice the signed area
  if (!(area != 0) || !std::isfinite(area)) return -1;
  const double orient = area > 0 ? 1 : -1;
  const bool t0 = e0.OwnsTie(orient), t1 = e1.OwnsTie(orient), t2 = e2.OwnsTie(orient);
  const double umin = std::min({s0.u, s1.u, s2.u}), umax = std::max({s0.u, s1.u, s2.u});
  const double vmin = std::min({s0.v, s1.v, s2.v}), vmax = std::max({s0.v, s1.v, s2.v});
  const double x0d = std::max(0.0, std::ceil(umin)),
               x1d = std::min(cam.width - 1.0, std::floor(umax));
  const double y0d = std::max(0.0, std::ceil(vmin)),
               y1d = std::min(cam.height - 1.0, std::floor(vmax));
  if (umax >= -0.5 && umin < cam.width - 0.5 && vmax >= -0.5 && vmin < cam.height - 0.5)
    in_image = true;
  if (x0d > x1d || y0d > y1d) return 0;
  const int x0 = int(x0d), x1 = int(x1d), y0 = int(y0d), y1 = int(y1d);
  const double inv_area = 1 / (area * orient);
  long count = 0;
  Fragment f;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const double a0 = e0(x, y) * orient, a1 = e1(x, y) * orient, a2 = e2(x, y) * orient;
      if (a0 < 0 || a1 < 0 || a2 < 0) continue;
      if ((a0 == 0 && !t0) || (a1 == 0 && !t1) || (a2 == 0 && !t2)) continue;
      const double l1 = a1 * inv_area, l2 = a2 * inv_area;
      // 1/z is affine in the image: exact for equal depths in this form.
      const double w = s0.w + l1 * (s1.w - s0.w) + l2 * (s2.w - s0.w);
      if (!(w > 0)) continue;
      const double z = 1 / w;
      const double q0 = (1 - l1 - l2) * s0.w * z, q1 = l1 * s1.w * z, q2 = l2 * s2.w * z;
      f.x = x;
      f.y = y;
      f.z = z;
      const Vec3d b = s0.bary * q0 + s1.bary * q1 + s2.bary * q2;
      f.b[0] = b.x;
      f.b[1] = b.y;
      f.b[2] = b.z;
      fn(f);
      ++count;
    }
  }
  return count;
}

bool InImage(const Camera& cam, double u, double v) {
  return u >= -0.5 && u < cam.width - 0.5 && v >= -0.5 && v < cam.height - 0.5;
}

bool Degenerate3d(const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const Vec3d ab = b - a, ac = c - a;
  const double n = core::Norm(core::Cross(ab, ac));
  return !(n > 1e-14 * core::Norm(ab) * core::Norm(ac));
}

// Near-clipped polygon of the triangle in screen space; returns its vertex count (0: behind).
int ScreenPolygon(const Camera& cam, const Vec3d& a, const Vec3d& b, const Vec3d& c,
                  ScreenVertex out[4]) {
  const ClipVertex in[3] = {
      {ToCamera(cam, a), {1, 0, 0}}, {ToCamera(cam, b), {0, 1, 0}}, {ToCamera(cam, c), {0, 0, 1}}};
  ClipVertex clipped[4];
  const int n = ClipNear(in, cam.near_plane, clipped);
  for (int i = 0; i < n; ++i) {
    const Vec3d& p = clipped[i].p;
    out[i].w = 1 / p.z;
    out[i].u = cam.fx * p.x * out[i].w + cam.cx;
    out[i].v = cam.fy * p.y * out[i].w + cam.cy;
    out[i].bary = clipped[i].bary;
  }
  return n;
}

}  // namespace

core::Status Validate(const Camera& cam) {
  auto bad = [](const std::string& what) { return core::Fail("camera: ", what); };
  if (cam.width <= 0 || cam.height <= 0) return bad("image size must be positive");
  if (!(std::isfinite(cam.fx) && std::isfinite(cam.fy) && cam.fx > 0 && cam.fy > 0))
    return bad("focal lengths must be finite and positive");
  if (!std::isfinite(cam.cx) || !std::isfinite(cam.cy)) return bad("principal point not finite");
  for (double r : cam.R)
    if (!std::isfinite(r)) return bad("rotation not finite");
  if (!core::IsFinite(cam.t)) return bad("translation not finite");
  if (!(cam.near_plane > 0) || !std::isfinite(cam.near_plane))
    return bad("near plane must be finite and positive");
  const auto& R = cam.R;
  double err = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double d = 0;
      for (int k = 0; k < 3; ++k) d += R[3 * k + i] * R[3 * k + j];
      err = std::max(err, std::abs(d - (i == j ? 1.0 : 0.0)));
    }
  const double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                     R[2] * (R[3] * R[7] - R[4] * R[6]);
  if (err > 1e-6 || det < 0) return bad("R is not a rotation");
  return core::Ok();
}

Vec3d ToCamera(const Camera& cam, const Vec3d& p) {
  const auto& R = cam.R;
  return {R[0] * p.x + R[1] * p.y + R[2] * p.z + cam.t.x,
          R[3] * p.x + R[4] * p.y + R[5] * p.z + cam.t.y,
          R[6] * p.x + R[7] * p.y + R[8] * p.z + cam.t.z};
}

Vec3d ToWorld(const Camera& cam, const Vec3d& pc) {
  const auto& R = cam.R;
  const Vec3d q = pc - cam.t;
  return {R[0] * q.x + R[3] * q.y + R[6] * q.z, R[1] * q.x + R[4] * q.y + R[7] * q.z,
          R[2] * q.x + R[5] * q.y + R[8] * q.z};
}

Vec3d Centre(const Camera& cam) { return ToWorld(cam, {0, 0, 0}); }

bool Project(const Camera& cam, const Vec3d& world, double& u, double& v, double& z) {
  const Vec3d p = ToCamera(cam, world);
  if (!(p.z > cam.near_plane) || !core::IsFinite(p)) return false;
  u = cam.fx * p.x / p.z + cam.cx;
  v = cam.fy * p.y / p.z + cam.cy;
  z = p.z;
  return true;
}

Vec3d BackProjectCamera(const Camera& cam, double u, double v, double z) {
  return {(u - cam.cx) * z / cam.fx, (v - cam.cy) * z / cam.fy, z};
}

Vec3d BackProject(const Camera& cam, double u, double v, double z) {
  return ToWorld(cam, BackProjectCamera(cam, u, v, z));
}

Outcome RasterizeTriangle(const Camera& cam, const Vec3d& a, const Vec3d& b, const Vec3d& c,
                          const Options& options, const FragmentFn& fn) {
  if (!core::IsFinite(a) || !core::IsFinite(b) || !core::IsFinite(c)) return Outcome::kNonFinite;
  if (Degenerate3d(a, b, c)) return Outcome::kDegenerate;
  if (options.skip_border) {
    for (const Vec3d* p : {&a, &b, &c}) {
      double u, v, z;
      if (!Project(cam, *p, u, v, z) || !InImage(cam, u, v)) return Outcome::kBorderSkipped;
    }
  }
  ScreenVertex s[4];
  const int n = ScreenPolygon(cam, a, b, c, s);
  if (n < 3) return Outcome::kBehind;
  bool in_image = false, any_area = false;
  long fragments = 0;
  for (int k = 1; k + 1 < n; ++k) {
    const long r = RasterizeScreen(cam, s[0], s[k], s[k + 1], fn, in_image);
    if (r >= 0) {
      any_area = true;
      fragments += r;
    }
  }
  if (!any_area) return Outcome::kDegenerate;
  if (fragments > 0) return Outcome::kDrawn;
  return in_image ? Outcome::kNoPixels : Outcome::kOutside;
}

double ProjectedArea(const Camera& cam, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  if (!core::IsFinite(a) || !core::IsFinite(b) || !core::IsFinite(c)) return 0;
  if (Degenerate3d(a, b, c)) return 0;
  ScreenVertex s[4];
  const int n = ScreenPolygon(cam, a, b, c, s);
  if (n < 3) return 0;
  // Clip the polygon to the image rectangle, one side at a time.
  std::vector<std::array<double, 2>> poly, next;
  for (int i = 0; i < n; ++i) poly.push_back({s[i].u, s[i].v});
  const double lim[4] = {-0.5, cam.width - 0.5, -0.5, cam.height - 0.5};
  for (int side = 0; side < 4 && !poly.empty(); ++side) {
    const int axis = side / 2;
    const bool keep_above = side % 2 == 0;
    auto inside = [&](const std::array<double, 2>& p) {
      return keep_above ? p[axis] >= lim[side] : p[axis] <= lim[side];
    };
    next.clear();
    for (size_t i = 0; i < poly.size(); ++i) {
      const auto& p = poly[i];
      const auto& q = poly[(i + 1) % poly.size()];
      if (inside(p)) next.push_back(p);
      if (inside(p) != inside(q)) {
        const double tq = (lim[side] - p[axis]) / (q[axis] - p[axis]);
        std::array<double, 2> r{p[0] + (q[0] - p[0]) * tq, p[1] + (q[1] - p[1]) * tq};
        r[axis] = lim[side];
        next.push_back(r);
      }
    }
    poly.swap(next);
  }
  double area2 = 0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const auto& p = poly[i];
    const auto& q = poly[(i + 1) % poly.size()];
    area2 += p[0] * q[1] - q[0] * p[1];
  }
  return std::isfinite(area2) ? std::abs(area2) / 2 : 0;
}

void Stats::Count(Outcome o) {
  ++triangles;
  switch (o) {
    case Outcome::kDrawn:
      ++drawn;
      break;
    case Outcome::kNoPixels:
      ++no_pixels;
      break;
    case Outcome::kBehind:
      ++behind;
      break;
    case Outcome::kOutside:
      ++outside;
      break;
    case Outcome::kDegenerate:
      ++degenerate;
      break;
    case Outcome::kNonFinite:
      ++non_finite;
      break;
    case Outcome::kBorderSkipped:
      ++border_skipped;
      break;
  }
}

void DepthBuffer::Reset(int w, int h, bool with_color) {
  width = std::max(0, w);
  height = std::max(0, h);
  const size_t n = size_t(width) * size_t(height);
  z.assign(n, kInf);
  id.assign(n, -1);
  if (with_color)
    rgba.assign(n * 4, 0);
  else
    rgba.clear();
}

Stats RenderDepth(const Camera& cam, const std::vector<Vec3d>& vertices,
                  const std::vector<std::array<uint32_t, 3>>& faces, const Options& options,
                  DepthBuffer& buf) {
  buf.Reset(cam.width, cam.height);
  Stats st;
  int32_t current = 0;
  auto write = [&](const Fragment& f) {
    ++st.fragments;
    const size_t i = buf.index(f.x, f.y);
    if (f.z < buf.z[i]) {
      buf.z[i] = f.z;
      buf.id[i] = current;
      ++st.written;
    }
  };
  const FragmentFn fn = write;
  for (size_t k = 0; k < faces.size(); ++k) {
    const auto& fc = faces[k];
    if (fc[0] >= vertices.size() || fc[1] >= vertices.size() || fc[2] >= vertices.size()) {
      ++st.triangles;
      ++st.bad_index;
      continue;
    }
    current = int32_t(k);
    st.Count(
        RasterizeTriangle(cam, vertices[fc[0]], vertices[fc[1]], vertices[fc[2]], options, fn));
  }
  return st;
}

void SampleTexture(const Texture& tex, double s, double t, double rgba[4]) {
  for (int c = 0; c < 4; ++c) rgba[c] = 0;
  if (tex.width <= 0 || tex.height <= 0 || !tex.rgba || !std::isfinite(s) || !std::isfinite(t))
    return;
  auto texel = [&](int i, int j) {
    i = std::clamp(i, 0, tex.width - 1);
    j = std::clamp(j, 0, tex.height - 1);
    return tex.rgba + (size_t(j) * size_t(tex.width) + size_t(i)) * 4;
  };
  const double x = std::clamp(s, 0.0, 1.0) * tex.width - 0.5;
  const double y = std::clamp(t, 0.0, 1.0) * tex.height - 0.5;
  if (tex.filter == Texture::Filter::kNearest) {
    const uint8_t* p = texel(int(std::floor(x + 0.5)), int(std::floor(y + 0.5)));
    for (int c = 0; c < 4; ++c) rgba[c] = p[c];
    return;
  }
  const double fx0 = std::floor(x), fy0 = std::floor(y);
  const double ax = x - fx0, ay = y - fy0;
  const int i0 = int(fx0), j0 = int(fy0);
  const uint8_t *p00 = texel(i0, j0), *p10 = texel(i0 + 1, j0);
  const uint8_t *p01 = texel(i0, j0 + 1), *p11 = texel(i0 + 1, j0 + 1);
  for (int c = 0; c < 4; ++c)
    rgba[c] = (p00[c] * (1 - ax) + p10[c] * ax) * (1 - ay) + (p01[c] * (1 - ax) + p11[c] * ax) * ay;
}

Stats RenderTextured(const Camera& cam, const std::vector<TexturedTriangle>& triangles,
                     const std::vector<Texture>& textures, const Options& options,
                     DepthBuffer& buf) {
  buf.Reset(cam.width, cam.height, true);
  Stats st;
  int32_t current = 0;
  const TexturedTriangle* tri = nullptr;
  const Texture* tex = nullptr;
  auto write = [&](const Fragment& f) {
    ++st.fragments;
    const size_t i = buf.index(f.x, f.y);
    if (!(f.z < buf.z[i])) return;
    const double s = f.b[0] * tri->uv[0][0] + f.b[1] * tri->uv[1][0] + f.b[2] * tri->uv[2][0];
    const double t = f.b[0] * tri->uv[0][1] + f.b[1] * tri->uv[1][1] + f.b[2] * tri->uv[2][1];
    double c[4];
    SampleTexture(*tex, s, t, c);
    if (c[3] < tex->alpha_cutoff) {
      ++st.cut_out;
      return;
    }
    buf.z[i] = f.z;
    buf.id[i] = current;
    for (int k = 0; k < 4; ++k)
      buf.rgba[i * 4 + k] = uint8_t(std::lround(std::clamp(c[k], 0.0, 255.0)));
    ++st.written;
  };
  const FragmentFn fn = write;
  for (size_t k = 0; k < triangles.size(); ++k) {
    tri = &triangles[k];
    if (tri->texture < 0 || size_t(tri->texture) >= textures.size()) {
      ++st.triangles;
      ++st.bad_index;
      continue;
    }
    tex = &textures[size_t(tri->texture)];
    current = int32_t(k);
    st.Count(RasterizeTriangle(cam, tri->p[0], tri->p[1], tri->p[2], options, fn));
  }
  return st;
}

}  // namespace pw::raster
