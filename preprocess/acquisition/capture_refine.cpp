#include "acquisition/capture_refine.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include "soi/omni_camera.h"

namespace pw::prep::sim {

using core::Vec3d;

namespace {

constexpr double kPi = 3.14159265358979323846;

double WrapAngle(double a) {
  double r = std::remainder(a, 2 * kPi);
  return r <= -kPi ? r + 2 * kPi : r;
}

struct Obs {
  Vec3d fiducial;
  soi::Pixel pixel;
};

// Residuals (u, v per observation) at pose (x, y, heading); nullopt where a fiducial does not
// project (behind the disc's rim from this pose).
std::optional<std::vector<double>> Residuals(const soi::OmniCamera& cam,
                                             const std::vector<Obs>& obs, double z,
                                             const double p[3]) {
  std::vector<double> r;
  r.reserve(2 * obs.size());
  const Vec3d c{p[0], p[1], z};
  for (const Obs& o : obs) {
    Vec3d d = o.fiducial - c;
    double n = core::Norm(d);
    if (!(n > 1e-12)) return std::nullopt;
    auto px = soi::Project(cam, soi::WorldToCamera(p[2], d / n));
    if (!px) return std::nullopt;
    r.push_back(px->u - o.pixel.u);
    r.push_back(px->v - o.pixel.v);
  }
  return r;
}

double SumSq(const std::vector<double>& r) {
  double s = 0;
  for (double x : r) s += x * x;
  return s;
}

// Solves the 3x3 system A x = b (Cramer); false when singular relative to its scale.
bool Solve3(const double A[3][3], const double b[3], double x[3]) {
  auto det3 = [](const double M[3][3]) {
    return M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) -
           M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
           M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
  };
  double d = det3(A);
  double scale = std::abs(A[0][0] * A[1][1] * A[2][2]);
  if (!(std::abs(d) > 1e-14 * scale) || !std::isfinite(d)) return false;
  for (int c = 0; c < 3; ++c) {
    double M[3][3];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) M[i][j] = j == c ? b[i] : A[i][j];
    x[c] = det3(M) / d;
  }
  return true;
}

// True when the unknowns are not all fixed: the determinant of J^T J scaled to unit diagonal
// (a correlation matrix, free of the units of metres and radians) is below 1e-8, or a diagonal
// entry vanishes.
bool IllConditioned(const double A[3][3]) {
  double s[3];
  for (int i = 0; i < 3; ++i) {
    if (!(A[i][i] > 0) || !std::isfinite(A[i][i])) return true;
    s[i] = 1 / std::sqrt(A[i][i]);
  }
  double C[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) C[i][j] = A[i][j] * s[i] * s[j];
  double det = C[0][0] * (C[1][1] * C[2][2] - C[1][2] * C[2][1]) -
               C[0][1] * (C[1][0] * C[2][2] - C[1][2] * C[2][0]) +
               C[0][2] * (C[1][0] * C[2][1] - C[1][1] * C[2][0]);
  return !(det > 1e-8);
}

// Levenberg-Marquardt with a central-difference Jacobian. Returns false when the normal
// equations are singular at the start (the observations do not fix the three unknowns).
bool RefineView(const soi::OmniCamera& cam, const std::vector<Obs>& obs, double z, double p[3],
                int max_iter, ViewRefinement& out) {
  auto r0 = Residuals(cam, obs, z, p);
  if (!r0) return false;
  double cost = SumSq(*r0);
  out.rms_before = std::sqrt(cost / double(obs.size()));
  double lambda = 1e-3;
  const double h[3] = {1e-6, 1e-6, 1e-6};
  std::vector<double> r = *r0;
  for (int it = 0; it < max_iter; ++it) {
    out.iterations = it + 1;
    // Jacobian columns by central differences.
    std::vector<double> J[3];
    bool ok = true;
    for (int k = 0; k < 3 && ok; ++k) {
      double a[3] = {p[0], p[1], p[2]}, b[3] = {p[0], p[1], p[2]};
      a[k] += h[k];
      b[k] -= h[k];
      auto ra = Residuals(cam, obs, z, a), rb = Residuals(cam, obs, z, b);
      if (!ra || !rb) {
        ok = false;
        break;
      }
      J[k].resize(r.size());
      for (size_t i = 0; i < r.size(); ++i) J[k][i] = ((*ra)[i] - (*rb)[i]) / (2 * h[k]);
    }
    if (!ok) break;
    double JtJ[3][3] = {}, Jtr[3] = {};
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b)
        for (size_t i = 0; i < r.size(); ++i) JtJ[a][b] += J[a][i] * J[b][i];
      for (size_t i = 0; i < r.size(); ++i) Jtr[a] += J[a][i] * r[i];
    }
    if (it == 0 && IllConditioned(JtJ)) return false;
    bool improved = false;
    for (int tries = 0; tries < 20 && !improved; ++tries) {
      double A[3][3];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) A[a][b] = JtJ[a][b] + (a == b ? lambda * JtJ[a][a] : 0);
      double neg[3] = {-Jtr[0], -Jtr[1], -Jtr[2]}, d[3];
      if (!Solve3(A, neg, d)) {
        lambda *= 10;
        continue;
      }
      double q[3] = {p[0] + d[0], p[1] + d[1], p[2] + d[2]};
      auto rq = Residuals(cam, obs, z, q);
      if (rq && SumSq(*rq) < cost) {
        double step = std::abs(d[0]) + std::abs(d[1]) + std::abs(d[2]);
        p[0] = q[0];
        p[1] = q[1];
        p[2] = q[2];
        double prev = cost;
        cost = SumSq(*rq);
        r = *rq;
        lambda = std::max(lambda / 10, 1e-12);
        improved = true;
        if (step < 1e-12 || prev - cost <= 1e-15 * prev) it = max_iter;  // converged
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  out.rms_after = std::sqrt(cost / double(obs.size()));
  return true;
}

}  // namespace

bool PoseErrors(const soi::Capture& capture, double& position_rms, double& heading_rms_deg) {
  double sp = 0, sh = 0;
  size_t n = 0;
  for (const auto& v : capture.views) {
    if (!v.has_truth) continue;
    double dx = v.position.x - v.true_position.x, dy = v.position.y - v.true_position.y;
    double dh = WrapAngle(v.heading - v.true_heading);
    sp += dx * dx + dy * dy;
    sh += dh * dh;
    ++n;
  }
  if (!n) return false;
  position_rms = std::sqrt(sp / double(n));
  heading_rms_deg = std::sqrt(sh / double(n)) * 180 / kPi;
  return true;
}

RefineReport RefineCapture(soi::Capture& capture, const RefineOptions& opt) {
  RefineReport rep;
  rep.has_truth = PoseErrors(capture, rep.position_rms_before, rep.heading_rms_before_deg);
  std::map<int, Vec3d> fid;
  std::map<int, int> seen;
  for (const auto& f : capture.fiducials) {
    fid[f.id] = f.position;
    seen[f.id] = 0;
  }
  for (auto& v : capture.views) {
    ViewRefinement vr{ViewRefinement::Outcome::kTooFewObservations};
    std::vector<Obs> obs;
    for (const auto& o : v.observations) {
      auto it = fid.find(o.fiducial);
      if (it == fid.end()) {
        ++rep.unknown_fiducial_observations;
        continue;
      }
      ++seen[o.fiducial];
      // A marker the camera model cannot see from the stored pose (beyond the catadioptric rim)
      // gives no residual to start from: it is left out of this view's refinement.
      const double start[3] = {v.position.x, v.position.y, v.heading};
      if (!Residuals(capture.camera, {Obs{it->second, o.pixel}}, v.position.z, start)) {
        ++rep.unprojectable_observations;
        continue;
      }
      obs.push_back({it->second, o.pixel});
    }
    vr.observations = int(obs.size());
    if (int(obs.size()) >= std::max(opt.min_observations, 2)) {
      double p[3] = {v.position.x, v.position.y, v.heading};
      if (RefineView(capture.camera, obs, v.position.z, p, opt.max_iterations, vr)) {
        vr.outcome = ViewRefinement::Outcome::kRefined;
        v.position.x = p[0];
        v.position.y = p[1];
        v.heading = p[2];
        ++rep.refined;
      } else {
        vr.outcome = ViewRefinement::Outcome::kIllConditioned;
        ++rep.ill_conditioned;
      }
    } else {
      ++rep.too_few;
    }
    rep.views.push_back(vr);
  }
  for (const auto& [id, n] : seen)
    if (n == 0) rep.unseen_fiducials.push_back(id);
  if (rep.has_truth) PoseErrors(capture, rep.position_rms_after, rep.heading_rms_after_deg);
  return rep;
}

}  // namespace pw::prep::sim
