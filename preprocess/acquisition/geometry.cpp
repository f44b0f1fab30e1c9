#include "acquisition/geometry.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

namespace pw::prep::sim {

using core::Cross;
using core::Dot;
using core::Vec3d;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

double Frac(double x) { return x - std::floor(x); }

// Slab test of a ray against an axis-aligned box; narrows [t0, t1].
bool SlabTest(const Vec3d& o, const Vec3d& d, const Vec3d& lo, const Vec3d& hi, double& t0,
              double& t1) {
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0) {
      if (o[a] < lo[a] || o[a] > hi[a]) return false;
      continue;
    }
    double inv = 1.0 / d[a];
    double ta = (lo[a] - o[a]) * inv, tb = (hi[a] - o[a]) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

// Orthonormal basis (e1, e2) perpendicular to unit a.
void Basis(const Vec3d& a, Vec3d& e1, Vec3d& e2) {
  Vec3d h = std::abs(a.x) < 0.9 ? Vec3d{1, 0, 0} : Vec3d{0, 1, 0};
  e1 = core::Normalized(Cross(a, h));
  e2 = Cross(a, e1);
}

class Rect final : public Shape {
 public:
  Rect(Vec3d o, Vec3d u, Vec3d w)
      : o_(o), u_(u), w_(w), n_(core::Normalized(Cross(u, w))), uu_(Dot(u, u)), ww_(Dot(w, w)) {}
  bool Intersect(const Ray& r, double tmin, double tmax, Hit& h) const override {
    double den = Dot(n_, r.dir);
    if (den == 0) return false;
    Vec3d rel = o_ - r.origin;  // centred before anything else
    double t = Dot(n_, rel) / den;
    if (!(t > tmin && t < tmax)) return false;
    Vec3d p = r.dir * t - rel;  // hit point relative to o_
    double s = Dot(p, u_) / uu_, v = Dot(p, w_) / ww_;
    if (s < 0 || s > 1 || v < 0 || v > 1) return false;
    h.t = t;
    h.s = s;
    h.v = v;
    h.face = 0;
    return true;
  }
  double Distance(const Vec3d& p) const override {
    Vec3d q = p - o_;
    double s = std::clamp(Dot(q, u_) / uu_, 0.0, 1.0), v = std::clamp(Dot(q, w_) / ww_, 0.0, 1.0);
    return core::Norm(q - u_ * s - w_ * v);
  }
  core::Box3d Bounds() const override {
    core::Box3d b;
    for (Vec3d p : {o_, o_ + u_, o_ + w_, o_ + u_ + w_}) b.extend(p);
    return b;
  }
  std::vector<Triangle> Tessellate(int) const override {
    return {{o_, o_ + u_, o_ + u_ + w_}, {o_, o_ + u_ + w_, o_ + w_}};
  }

 private:
  Vec3d o_, u_, w_, n_;
  double uu_, ww_;
};

class Box final : public Shape {
 public:
  Box(Vec3d lo, Vec3d hi, double yaw)
      : c_((lo + hi) * 0.5), h_((hi - lo) * 0.5), cy_(std::cos(yaw)), sy_(std::sin(yaw)) {}
  Vec3d ToLocal(const Vec3d& v) const {
    return {cy_ * v.x + sy_ * v.y, -sy_ * v.x + cy_ * v.y, v.z};
  }
  Vec3d ToWorld(const Vec3d& v) const {
    return {cy_ * v.x - sy_ * v.y, sy_ * v.x + cy_ * v.y, v.z};
  }
  bool Intersect(const Ray& r, double tmin, double tmax, Hit& h) const override {
    Vec3d o = ToLocal(r.origin - c_), d = ToLocal(r.dir);
    double tn = -kInf, tf = kInf;
    int an = -1, af = -1;
    for (int a = 0; a < 3; ++a) {
      if (d[a] == 0) {
        if (o[a] < -h_[a] || o[a] > h_[a]) return false;
        continue;
      }
      double t1 = (-h_[a] - o[a]) / d[a], t2 = (h_[a] - o[a]) / d[a];
      if (t1 > t2) std::swap(t1, t2);
      if (t1 > tn) {
        tn = t1;
        an = a;
      }
      if (t2 < tf) {
        tf = t2;
        af = a;
      }
    }
    if (tn > tf) return false;
    double t;
    int axis;
    if (tn > tmin && tn < tmax && an >= 0) {
      t = tn;
      axis = an;
    } else if (tf > tmin && tf < tmax && af >= 0) {
      t = tf;
      axis = af;
    } else
      return false;
    Vec3d p = o + d * t;
    int sign = p[axis] > 0 ? 1 : 0;
    int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    h.t = t;
    h.face = axis * 2 + sign;
    h.s = std::clamp((p[a1] + h_[a1]) / (2 * h_[a1]), 0.0, 1.0);
    h.v = std::clamp((p[a2] + h_[a2]) / (2 * h_[a2]), 0.0, 1.0);
    return true;
  }
  double Distance(const Vec3d& p) const override {
    Vec3d q = ToLocal(p - c_);
    Vec3d e{std::abs(q.x) - h_.x, std::abs(q.y) - h_.y, std::abs(q.z) - h_.z};
    Vec3d out{std::max(e.x, 0.0), std::max(e.y, 0.0), std::max(e.z, 0.0)};
    double inside = std::min(std::max({e.x, e.y, e.z}), 0.0);
    return std::abs(core::Norm(out) + inside);
  }
  core::Box3d Bounds() const override {
    core::Box3d b;
    for (int k = 0; k < 8; ++k)
      b.extend(c_ + ToWorld({k & 1 ? h_.x : -h_.x, k & 2 ? h_.y : -h_.y, k & 4 ? h_.z : -h_.z}));
    return b;
  }
  std::vector<Triangle> Tessellate(int) const override {
    auto corner = [&](int k) {
      return c_ + ToWorld({k & 1 ? h_.x : -h_.x, k & 2 ? h_.y : -h_.y, k & 4 ? h_.z : -h_.z});
    };
    // Faces as corner-index quads (bits: x = 1, y = 2, z = 4).
    static constexpr int kFaces[6][4] = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1},
                                         {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
    std::vector<Triangle> out;
    for (const auto& f : kFaces) {
      out.push_back({corner(f[0]), corner(f[1]), corner(f[2])});
      out.push_back({corner(f[0]), corner(f[2]), corner(f[3])});
    }
    return out;
  }

 private:
  Vec3d c_, h_;
  double cy_, sy_;
};

class Sphere final : public Shape {
 public:
  Sphere(Vec3d c, double r) : c_(c), r_(r) {}
  bool Intersect(const Ray& ray, double tmin, double tmax, Hit& h) const override {
    Vec3d oc = ray.origin - c_;
    double b = Dot(oc, ray.dir);
    double c = Dot(oc, oc) - r_ * r_;
    double disc = b * b - c;
    if (disc < 0) return false;
    double sq = std::sqrt(disc);
    double q = -(b + std::copysign(sq, b));  // stable roots: q and c / q
    double t0 = q, t1 = q != 0 ? c / q : -b;
    if (t0 > t1) std::swap(t0, t1);
    double t = t0 > tmin && t0 < tmax ? t0 : (t1 > tmin && t1 < tmax ? t1 : kInf);
    if (t == kInf) return false;
    // One Newton step on |o + t d - c| = r sharpens the root.
    Vec3d p = oc + ray.dir * t;
    double g = Dot(p, ray.dir);
    if (g != 0) {
      double tn = t - (Dot(p, p) - r_ * r_) / (2 * g);
      if (tn > tmin && tn < tmax) {
        t = tn;
        p = oc + ray.dir * t;
      }
    }
    h.t = t;
    h.face = 0;
    h.s = Frac(std::atan2(p.y, p.x) / (2 * kPi));
    h.v = std::clamp(0.5 + std::asin(std::clamp(p.z / r_, -1.0, 1.0)) / kPi, 0.0, 1.0);
    return true;
  }
  double Distance(const Vec3d& p) const override { return std::abs(core::Norm(p - c_) - r_); }
  core::Box3d Bounds() const override { return {c_ - Vec3d{r_, r_, r_}, c_ + Vec3d{r_, r_, r_}}; }
  std::vector<Triangle> Tessellate(int segments) const override {
    const int nu = std::max(segments, 3), nv = std::max(segments / 2, 2);
    auto at = [&](int i, int j) {
      double lon = 2 * kPi * i / nu, lat = -kPi / 2 + kPi * j / nv;
      return c_ +
             Vec3d{std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat)} *
                 r_;
    };
    std::vector<Triangle> out;
    for (int j = 0; j < nv; ++j)
      for (int i = 0; i < nu; ++i) {
        Vec3d a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
        if (j > 0) out.push_back({a, b, c});
        if (j < nv - 1) out.push_back({a, c, d});
      }
    return out;
  }

 private:
  Vec3d c_;
  double r_;
};

class Cylinder final : public Shape {
 public:
  Cylinder(Vec3d base, Vec3d axis, double r, double hgt) : b_(base), a_(axis), r_(r), h_(hgt) {
    Basis(a_, e1_, e2_);
  }
  Vec3d ToLocal(const Vec3d& v) const { return {Dot(v, e1_), Dot(v, e2_), Dot(v, a_)}; }
  bool Intersect(const Ray& ray, double tmin, double tmax, Hit& h) const override {
    Vec3d o = ToLocal(ray.origin - b_), d = ToLocal(ray.dir);
    double best = tmax;
    bool found = false;
    // Side: x^2 + y^2 = r^2, 0 <= z <= h.
    double A = d.x * d.x + d.y * d.y;
    if (A > 0) {
      double B = o.x * d.x + o.y * d.y, C = o.x * o.x + o.y * o.y - r_ * r_;
      double disc = B * B - A * C;
      if (disc >= 0) {
        double sq = std::sqrt(disc);
        double q = -(B + std::copysign(sq, B));
        double roots[2] = {q / A, q != 0 ? C / q : -B / A};
        for (double t : roots) {
          if (!(t > tmin && t < best)) continue;
          double z = o.z + d.z * t;
          if (z < 0 || z > h_) continue;
          Vec3d p = o + d * t;
          best = t;
          found = true;
          h.face = 0;
          h.s = Frac(std::atan2(p.y, p.x) / (2 * kPi));
          h.v = z / h_;
        }
      }
    }
    // Caps.
    if (d.z != 0)
      for (int cap = 0; cap < 2; ++cap) {
        double zc = cap ? h_ : 0.0;
        double t = (zc - o.z) / d.z;
        if (!(t > tmin && t < best)) continue;
        double x = o.x + d.x * t, y = o.y + d.y * t;
        if (x * x + y * y > r_ * r_) continue;
        best = t;
        found = true;
        h.face = 1 + cap;
        h.s = 0.5 + 0.5 * x / r_;
        h.v = 0.5 + 0.5 * y / r_;
      }
    if (found) h.t = best;
    return found;
  }
  double Distance(const Vec3d& p) const override {
    Vec3d q = ToLocal(p - b_);
    double rad = std::hypot(q.x, q.y);
    double dr = rad - r_;                  // > 0 outside the side
    double dz = std::max(-q.z, q.z - h_);  // > 0 beyond a cap
    if (dr <= 0 && dz <= 0) return std::min(-dr, -dz);
    return std::hypot(std::max(dr, 0.0), std::max(dz, 0.0));
  }
  core::Box3d Bounds() const override {
    core::Box3d b;
    for (int k = 0; k < 8; ++k) {
      double s1 = k & 1 ? r_ : -r_, s2 = k & 2 ? r_ : -r_, s3 = k & 4 ? h_ : 0;
      b.extend(b_ + e1_ * s1 + e2_ * s2 + a_ * s3);
    }
    return b;
  }
  std::vector<Triangle> Tessellate(int segments) const override {
    const int n = std::max(segments, 3);
    auto rim = [&](int i, double z) {
      double a = 2 * kPi * i / n;
      return b_ + e1_ * (r_ * std::cos(a)) + e2_ * (r_ * std::sin(a)) + a_ * z;
    };
    std::vector<Triangle> out;
    Vec3d top = b_ + a_ * h_;
    for (int i = 0; i < n; ++i) {
      Vec3d p0 = rim(i, 0), p1 = rim(i + 1, 0), q0 = rim(i, h_), q1 = rim(i + 1, h_);
      out.push_back({p0, p1, q1});
      out.push_back({p0, q1, q0});
      out.push_back({b_, p1, p0});
      out.push_back({top, q0, q1});
    }
    return out;
  }

 private:
  Vec3d b_, a_, e1_, e2_;
  double r_, h_;
};

class Mesh final : public Shape {
 public:
  Mesh(std::vector<Triangle> tris, std::vector<std::array<double, 6>> uv)
      : tris_(std::move(tris)), uv_(std::move(uv)) {
    order_.resize(tris_.size());
    std::iota(order_.begin(), order_.end(), 0u);
    if (!tris_.empty()) Build(0, uint32_t(tris_.size()));
  }
  bool Intersect(const Ray& r, double tmin, double tmax, Hit& h) const override {
    if (nodes_.empty()) return false;
    bool found = false;
    double best = tmax;
    uint32_t stack[64];
    int sp = 0;
    stack[sp++] = 0;
    while (sp) {
      const Node& n = nodes_[stack[--sp]];
      double t0 = tmin, t1 = best;
      if (!SlabTest(r.origin, r.dir, n.box.min, n.box.max, t0, t1)) continue;
      if (n.count) {
        for (uint32_t k = n.first; k < n.first + n.count; ++k) {
          uint32_t id = order_[k];
          double t, u, v;
          if (IntersectTri(tris_[id], r, t, u, v) && t > tmin && t < best) {
            best = t;
            found = true;
            h.face = int(id);
            if (uv_.empty()) {
              h.s = u;
              h.v = v;
            } else {
              const auto& q = uv_[id];
              double w = 1 - u - v;
              h.s = w * q[0] + u * q[2] + v * q[4];
              h.v = w * q[1] + u * q[3] + v * q[5];
            }
          }
        }
      } else if (sp + 2 <= 64) {
        stack[sp++] = n.left;
        stack[sp++] = n.right;
      }
    }
    if (found) h.t = best;
    return found;
  }
  double Distance(const Vec3d& p) const override {
    double d = kInf;
    for (const auto& t : tris_) d = std::min(d, PointTriangleDistance(p, t));
    return d;
  }
  core::Box3d Bounds() const override { return nodes_.empty() ? core::Box3d{} : nodes_[0].box; }
  std::vector<Triangle> Tessellate(int) const override { return tris_; }

 private:
  struct Node {
    core::Box3d box;
    uint32_t left = 0, right = 0, first = 0, count = 0;
  };
  static bool IntersectTri(const Triangle& tr, const Ray& r, double& t, double& u, double& v) {
    Vec3d e1 = tr.b - tr.a, e2 = tr.c - tr.a;
    Vec3d pv = Cross(r.dir, e2);
    double det = Dot(e1, pv);
    if (std::abs(det) <= 1e-14 * core::Norm(e1) * core::Norm(e2)) return false;
    Vec3d tv = r.origin - tr.a;
    u = Dot(tv, pv) / det;
    if (u < 0 || u > 1) return false;
    Vec3d q = Cross(tv, e1);
    v = Dot(r.dir, q) / det;
    if (v < 0 || u + v > 1) return false;
    t = Dot(e2, q) / det;
    return true;
  }
  uint32_t Build(uint32_t first, uint32_t count) {
    uint32_t id = uint32_t(nodes_.size());
    nodes_.push_back({});
    core::Box3d box, cbox;
    for (uint32_t k = first; k < first + count; ++k) {
      const Triangle& t = tris_[order_[k]];
      box.extend(t.a);
      box.extend(t.b);
      box.extend(t.c);
      cbox.extend((t.a + t.b + t.c) / 3.0);
    }
    Vec3d pad = Vec3d{1, 1, 1} * (1e-9 * std::max(box.max_extent(), 1e-3));
    box.min -= pad;
    box.max += pad;
    nodes_[id].box = box;
    if (count <= 4 || cbox.max_extent() <= 0) {
      nodes_[id].first = first;
      nodes_[id].count = count;
      return id;
    }
    Vec3d ext = cbox.size();
    int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
    uint32_t mid = first + count / 2;
    std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + first + count,
                     [&](uint32_t a, uint32_t b) {
                       const Triangle &ta = tris_[a], &tb = tris_[b];
                       return (ta.a[axis] + ta.b[axis] + ta.c[axis]) <
                              (tb.a[axis] + tb.b[axis] + tb.c[axis]);
                     });
    uint32_t l = Build(first, mid - first);
    uint32_t r = Build(mid, first + count - mid);
    nodes_[id].left = l;
    nodes_[id].right = r;
    return id;
  }
  std::vector<Triangle> tris_;
  std::vector<std::array<double, 6>> uv_;
  std::vector<uint32_t> order_;
  std::vector<Node> nodes_;
};

}  // namespace

int Luminance(Rgb8 c) {
  return std::clamp(int(std::lround(0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b)), 0, 255);
}

Rgb8 Material::ColorAt(const Hit& h) const {
  switch (pattern) {
    case Pattern::kSolid:
      return color;
    case Pattern::kChecker: {
      int a = std::min(int(h.s * cells_u), cells_u - 1),
          b = std::min(int(h.v * cells_v), cells_v - 1);
      return ((a + b) & 1) ? color2 : color;
    }
    case Pattern::kTexture: {
      if (!texture || texture->width <= 0) return color;
      int x = std::min(int(Frac(h.s * repeat_u) * texture->width), texture->width - 1);
      int y = std::min(int(Frac(h.v * repeat_v) * texture->height), texture->height - 1);
      const uint8_t* p = texture->at(x, texture->height - 1 - y);
      return {p[0], p[1], p[2]};
    }
    case Pattern::kRamp: {
      uint8_t g = uint8_t(IntensityAt(h));
      return {g, g, g};
    }
  }
  return color;
}

int Material::IntensityAt(const Hit& h) const {
  switch (pattern) {
    case Pattern::kSolid:
      return intensity >= 0 ? intensity : Luminance(color);
    case Pattern::kChecker: {
      int a = std::min(int(h.s * cells_u), cells_u - 1),
          b = std::min(int(h.v * cells_v), cells_v - 1);
      bool second = (a + b) & 1;
      int i = second ? intensity2 : intensity;
      return i >= 0 ? i : Luminance(second ? color2 : color);
    }
    case Pattern::kTexture:
      return intensity >= 0 ? intensity : Luminance(ColorAt(h));
    case Pattern::kRamp: {
      bool inside =
          h.s >= margin_u && h.s <= 1 - margin_u && h.v >= margin_v && h.v <= 1 - margin_v;
      if (!inside) return intensity >= 0 ? intensity : 250;
      double f = (h.s - margin_u) / (1 - 2 * margin_u);
      return std::clamp(int(std::lround(ramp_lo + (ramp_hi - ramp_lo) * f)), 0, 255);
    }
  }
  return 0;
}

std::unique_ptr<Shape> MakeRect(Vec3d origin, Vec3d u, Vec3d w) {
  return std::make_unique<Rect>(origin, u, w);
}
std::unique_ptr<Shape> MakeBox(Vec3d lo, Vec3d hi, double yaw) {
  return std::make_unique<Box>(lo, hi, yaw);
}
std::unique_ptr<Shape> MakeSphere(Vec3d center, double radius) {
  return std::make_unique<Sphere>(center, radius);
}
std::unique_ptr<Shape> MakeCylinder(Vec3d base, Vec3d axis, double radius, double height) {
  return std::make_unique<Cylinder>(base, core::Normalized(axis), radius, height);
}
std::unique_ptr<Shape> MakeMesh(std::vector<Triangle> tris, std::vector<std::array<double, 6>> uv) {
  return std::make_unique<Mesh>(std::move(tris), std::move(uv));
}

bool CastRay(const std::vector<Object>& objects, const Ray& r, double tmin, double tmax, Hit& h) {
  bool found = false;
  double best = tmax;
  for (size_t i = 0; i < objects.size(); ++i) {
    const Object& o = objects[i];
    double t0 = tmin, t1 = best;
    if (!SlabTest(r.origin, r.dir, o.bounds.min, o.bounds.max, t0, t1)) continue;
    Hit k;
    if (o.shape->Intersect(r, tmin, best, k)) {
      best = k.t;
      k.object = int(i);
      h = k;
      found = true;
    }
  }
  return found;
}

double PointTriangleDistance(const Vec3d& p, const Triangle& t) {
  // Closest point on a triangle (Ericson, Real-Time Collision Detection, 5.1.5).
  const Vec3d &a = t.a, &b = t.b, &c = t.c;
  Vec3d ab = b - a, ac = c - a, ap = p - a;
  double d1 = Dot(ab, ap), d2 = Dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return core::Norm(ap);
  Vec3d bp = p - b;
  double d3 = Dot(ab, bp), d4 = Dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return core::Norm(bp);
  double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return core::Norm(ap - ab * (d1 / (d1 - d3)));
  Vec3d cp = p - c;
  double d5 = Dot(ab, cp), d6 = Dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return core::Norm(cp);
  double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return core::Norm(ap - ac * (d2 / (d2 - d6)));
  double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return core::Norm(bp - (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))));
  double den = 1 / (va + vb + vc);
  double v = vb * den, w = vc * den;
  // Distance along the normal, computed centred on a for precision.
  return core::Norm(ap - ab * v - ac * w);
}

}  // namespace pw::prep::sim
