#include "planes/ransac.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "acquisition/plane_fit.h"
#include "acquisition/rng.h"

namespace pw::planes {

using core::Vec3d;

int CandidateCount(double failure_prob, int k) {
  return int(std::ceil(std::log(1.0 / failure_prob) * double(k) * double(k)));
}

double CandidateCountExact(double failure_prob, int k, double n) {
  const double kd = k;
  const double ps = (n - kd) * (n - 2 * kd) / (kd * kd * (n - 1) * (n - 2));
  if (!(ps > 0)) return std::numeric_limits<double>::infinity();
  if (ps >= 1) return 1;
  return std::log(failure_prob) / std::log1p(-ps);
}

bool IsCompact(uint64_t texels, uint64_t inliers, double phi) {
  return inliers > 4 && double(texels) < phi * double(inliers - 4);
}

uint64_t Score(uint64_t texels, uint64_t inliers, double phi) {
  return IsCompact(texels, inliers, phi) ? inliers : 0;
}

std::array<Vec3d, 4> Quad::corner() const {
  const Vec3d da = a * (double(width) * eps), db = b * (double(height) * eps);
  return {origin, origin + da, origin + da + db, origin + db};
}

namespace {

// Any unit vector perpendicular to the unit vector n.
Vec3d Perpendicular(const Vec3d& n) {
  const Vec3d t = std::fabs(n.x) < 0.9 ? Vec3d{1, 0, 0} : Vec3d{0, 1, 0};
  return core::Normalized(core::Cross(n, t));
}

// Texels along an extent: ceil(len / eps), at least 1.
uint32_t Texels(double len, double eps) {
  const double t = std::ceil(len / eps);
  return t >= 1 ? uint32_t(std::min(t, 1e9)) : 1u;
}

}  // namespace

Quad FitQuad(const std::vector<Vec3d>& points, const std::vector<uint32_t>& idx,
             const Vec3d& normal, double d, double eps) {
  Quad q;
  q.normal = normal;
  q.d = d;
  q.eps = eps;
  const Vec3d e1 = Perpendicular(normal), e2 = core::Cross(normal, e1);
  // 2-D PCA of the projections (centred two-pass covariance).
  double mx = 0, my = 0;
  for (uint32_t i : idx) {
    mx += core::Dot(points[i], e1);
    my += core::Dot(points[i], e2);
  }
  const double cnt = idx.empty() ? 1.0 : double(idx.size());
  mx /= cnt;
  my /= cnt;
  double cxx = 0, cyy = 0, cxy = 0;
  for (uint32_t i : idx) {
    const double x = core::Dot(points[i], e1) - mx, y = core::Dot(points[i], e2) - my;
    cxx += x * x;
    cyy += y * y;
    cxy += x * y;
  }
  const double theta = 0.5 * std::atan2(2 * cxy, cxx - cyy);  // major axis angle
  // Candidate axes: the PCA axes, and the in-plane directions of the cube's axes. For nearly
  // isotropic projections (a square patch) the PCA angle is set by noise and its rectangle can
  // be rotated by up to 45 degrees against the patch, holding twice the texels; the rectangle
  // with the fewest texels is kept (PCA on ties).
  std::vector<Vec3d> axes = {e1 * std::cos(theta) + e2 * std::sin(theta)};
  for (const Vec3d& c : {Vec3d{1, 0, 0}, Vec3d{0, 1, 0}, Vec3d{0, 0, 1}}) {
    const Vec3d in_plane = c - normal * core::Dot(c, normal);
    if (core::Norm(in_plane) > 0.1) axes.push_back(core::Normalized(in_plane));
  }
  uint64_t best = std::numeric_limits<uint64_t>::max();
  for (const Vec3d& a : axes) {
    const Vec3d b = core::Cross(normal, a);
    double amin = std::numeric_limits<double>::infinity(), amax = -amin, bmin = amin, bmax = -amin;
    for (uint32_t i : idx) {
      const double u = core::Dot(points[i], a), v = core::Dot(points[i], b);
      amin = std::min(amin, u);
      amax = std::max(amax, u);
      bmin = std::min(bmin, v);
      bmax = std::max(bmax, v);
    }
    if (idx.empty()) amin = amax = bmin = bmax = 0;
    const uint32_t w = Texels(amax - amin, eps), h = Texels(bmax - bmin, eps);
    if (uint64_t(w) * h >= best) continue;
    best = uint64_t(w) * h;
    q.a = a;
    q.b = b;
    q.width = w;
    q.height = h;
    const double a0 = amin - (double(w) * eps - (amax - amin)) / 2;
    const double b0 = bmin - (double(h) * eps - (bmax - bmin)) / 2;
    q.origin = normal * d + a * a0 + b * b0;
  }
  return q;
}

namespace {

void Inliers(const std::vector<Vec3d>& pts, const std::vector<uint32_t>& live, const Vec3d& n,
             double d, double eps, std::vector<uint32_t>* out) {
  out->clear();
  for (uint32_t i : live)
    if (std::fabs(core::Dot(n, pts[i]) - d) <= eps) out->push_back(i);
}

struct Candidate {
  Vec3d n;
  double d = 0;
};

}  // namespace

Detection DetectPlanes(const std::vector<Vec3d>& pts, double eps, double size,
                       const RansacOptions& o) {
  Detection det;
  det.candidates = o.candidates > 0 ? o.candidates : CandidateCount(o.failure_prob, o.planes);
  std::vector<uint32_t> live(pts.size());
  std::iota(live.begin(), live.end(), 0u);
  prep::sim::Rng rng(o.seed);
  const double min_cross = 1e-12 * size * size;
  std::vector<uint32_t> inl, best_inl;
  for (;;) {
    const size_t n = live.size();
    if (n < 5) break;  // v <= 4 is never compact
    uint64_t best = 0;
    Candidate bc;
    // Fewer triples than candidates: try every triple once, in order.
    const double triples = double(n) * double(n - 1) * double(n - 2) / 6;
    const bool all = triples <= double(det.candidates);
    const size_t rounds = all ? size_t(triples) : size_t(det.candidates);
    size_t ti = 0, tj = 1, tk = 2;
    for (size_t r = 0; r < rounds; ++r) {
      size_t i, j, k;
      if (all) {
        i = ti, j = tj, k = tk;
        if (++tk == n) {
          if (++tj == n - 1) tj = ++ti + 1;
          tk = tj + 1;
        }
      } else {
        i = size_t(rng.Next() % n);
        do j = size_t(rng.Next() % n);
        while (j == i);
        do k = size_t(rng.Next() % n);
        while (k == i || k == j);
      }
      const Vec3d p1 = pts[live[i]], p2 = pts[live[j]], p3 = pts[live[k]];
      const Vec3d c = core::Cross(p2 - p1, p3 - p1);
      const double len = core::Norm(c);
      if (!(len >= min_cross)) continue;
      const Vec3d nrm = c / len;
      const double d = core::Dot(nrm, p1);
      Inliers(pts, live, nrm, d, eps, &inl);
      // c is v or 0, so only a larger v can beat the best score.
      if (inl.size() <= best) continue;
      const Quad q = FitQuad(pts, inl, nrm, d, eps);
      const uint64_t s = Score(q.texels(), inl.size(), o.phi);
      if (s > best) {
        best = s;
        bc = {nrm, d};
        best_inl = inl;
      }
    }
    if (best == 0) break;
    // Least-squares refit on the inliers; the refitted plane's own inliers replace the
    // candidate's when they still score (so that every replaced point is within eps of the quad).
    Plane pl;
    const prep::PlaneFit fit =
        prep::FitPlane(pts, std::vector<size_t>(best_inl.begin(), best_inl.end()));
    bool refit = false;
    if (fit.ok()) {
      Inliers(pts, live, fit.normal, core::Dot(fit.normal, fit.centroid), eps, &inl);
      const Quad q = FitQuad(pts, inl, fit.normal, core::Dot(fit.normal, fit.centroid), eps);
      if (inl.size() >= best_inl.size() && Score(q.texels(), inl.size(), o.phi) > 0) {
        pl.quad = q;
        pl.inliers = inl;
        refit = true;
      }
    }
    if (!refit) {
      pl.quad = FitQuad(pts, best_inl, bc.n, bc.d, eps);
      pl.inliers = best_inl;
    }
    // Remove the inliers (both lists are in increasing order).
    std::vector<uint32_t> rest;
    rest.reserve(live.size() - pl.inliers.size());
    std::set_difference(live.begin(), live.end(), pl.inliers.begin(), pl.inliers.end(),
                        std::back_inserter(rest));
    live.swap(rest);
    det.planes.push_back(std::move(pl));
  }
  det.remaining = std::move(live);
  return det;
}

}  // namespace pw::planes
