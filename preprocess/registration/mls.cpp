#include "mls.h"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <string>
#include <thread>

#include "kdtree.h"

namespace pw::reg {

const char* ToString(MlsStatus s) {
  switch (s) {
    case MlsStatus::kDegree2:
      return "degree2";
    case MlsStatus::kDegree1:
      return "degree1";
    case MlsStatus::kPlane:
      return "plane";
    case MlsStatus::kUnsmoothed:
      return "unsmoothed";
    case MlsStatus::kInvalid:
      return "invalid";
  }
  return "invalid";
}

namespace {

struct Projected {
  Eigen::Vector3d p, n;
  MlsStatus status;
};

// Weighted LS fit of heights f over (x, y) with `terms` monomials (1, x, y, x^2, xy, y^2), in
// coordinates scaled by 1/h. Returns false when ill conditioned.
bool FitPolynomial(const std::vector<Eigen::Vector3d>& local, const std::vector<double>& w,
                   int terms, double max_cond, Eigen::VectorXd& coef) {
  const size_t n = local.size();
  size_t support = 0;
  for (double wi : w)
    if (wi > 1e-300) ++support;
  if (support < size_t(terms)) return false;
  // Weighted normal equations (A^T W A) c = A^T W f, coordinates already scaled by 1/h.
  Eigen::Matrix<double, 6, 6> AtA = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> Atf = Eigen::Matrix<double, 6, 1>::Zero();
  for (size_t i = 0; i < n; ++i) {
    const double x = local[i].x(), y = local[i].y();
    Eigen::Matrix<double, 6, 1> row;
    row << 1, x, y, x * x, x * y, y * y;
    AtA.noalias() += w[i] * row * row.transpose();
    Atf.noalias() += (w[i] * local[i].z()) * row;
  }
  const Eigen::MatrixXd A = AtA.topLeftCorner(terms, terms);
  const Eigen::VectorXd b = Atf.head(terms);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A, Eigen::EigenvaluesOnly);
  const double lmin = es.eigenvalues()(0), lmax = es.eigenvalues()(terms - 1);
  if (!(lmin > 0) || lmax / lmin > max_cond) return false;
  coef = A.ldlt().solve(b);
  return coef.allFinite();
}

Projected ProjectOne(const KdTree& tree, size_t index, const MlsOptions& o, double rs,
                     const Eigen::Vector3d& view, std::vector<Neighbor>& nb,
                     std::vector<Eigen::Vector3d>& local, std::vector<double>& w, uint16_t& used) {
  const auto& pts = tree.points();
  const core::Vec3d rv = pts[index];
  const Eigen::Vector3d r(rv.x, rv.y, rv.z);
  Projected out{r, Eigen::Vector3d::Zero(), MlsStatus::kUnsmoothed};
  tree.RadiusSearch(rv, rs, nb);
  used = uint16_t(std::min<size_t>(nb.size(), 65535));
  if (nb.size() < size_t(std::max(1, o.min_neighbors))) return out;
  const double inv_h2 = 1.0 / (o.h * o.h);
  // Centre on r (large coordinates): d_i = p_i - r.
  local.resize(nb.size());
  w.resize(nb.size());
  std::vector<Eigen::Vector3d> d(nb.size());
  for (size_t i = 0; i < nb.size(); ++i) {
    const core::Vec3d& p = pts[nb[i].index];
    d[i] = Eigen::Vector3d(p.x - rv.x, p.y - rv.y, p.z - rv.z);
  }
  // Reference plane, iterated: q = r at the start (qd = q - r = 0).
  Eigen::Vector3d qd = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero(), c;
  bool have_plane = false;
  for (int it = 0; it < std::max(1, o.max_plane_iterations); ++it) {
    double ws = 0;
    c.setZero();
    for (size_t i = 0; i < d.size(); ++i) {
      w[i] = std::exp(-(d[i] - qd).squaredNorm() * inv_h2);
      ws += w[i];
      c += w[i] * d[i];
    }
    if (!(ws > 0)) return out;
    c /= ws;
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < d.size(); ++i) {
      const Eigen::Vector3d e = d[i] - c;
      C += w[i] * e * e.transpose();
    }
    C /= ws;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    const Eigen::Vector3d ev = es.eigenvalues();  // ascending
    const double scale = ev(2);
    // Coincident (no spread at all) or collinear (normal undefined): invalid.
    if (!(scale > 1e-24 * o.h * o.h) || ev(1) <= 1e-10 * scale) {
      out.status = MlsStatus::kInvalid;
      return out;
    }
    Eigen::Vector3d nn = es.eigenvectors().col(0);
    if (have_plane && nn.dot(n) < 0) nn = -nn;
    n = nn;
    have_plane = true;
    const Eigen::Vector3d q_new = -((-c).dot(n)) * n;  // r - ((r - c).n) n, relative to r
    const double move = (q_new - qd).norm();
    qd = q_new;
    if (move < o.plane_tolerance * o.h) break;
  }
  // Local frame (u, v, n) at q; heights relative to q; scaled by 1/h for conditioning.
  Eigen::Vector3d u = n.unitOrthogonal();
  Eigen::Vector3d v = n.cross(u);
  for (size_t i = 0; i < d.size(); ++i) {
    const Eigen::Vector3d e = d[i] - qd;
    w[i] = std::exp(-e.squaredNorm() * inv_h2);
    local[i] = Eigen::Vector3d(e.dot(u) / o.h, e.dot(v) / o.h, e.dot(n) / o.h);
  }
  Eigen::VectorXd coef;
  int degree = std::clamp(o.degree, 0, 2);
  MlsStatus st = MlsStatus::kPlane;
  double c0 = 0, cu = 0, cv = 0;
  for (; degree >= 1; --degree) {
    const int terms = degree == 2 ? 6 : 3;
    if (FitPolynomial(local, w, terms, o.max_condition, coef)) {
      c0 = coef(0) * o.h;
      cu = coef(1);  // dimensionless slopes (heights and coordinates share the 1/h scale)
      cv = coef(2);
      st = degree == 2 ? MlsStatus::kDegree2 : MlsStatus::kDegree1;
      break;
    }
  }
  Eigen::Vector3d normal = (n - cu * u - cv * v).normalized();
  const Eigen::Vector3d P = r + qd + c0 * n;
  if ((P - view).dot(normal) > 0) normal = -normal;
  out.p = P;
  out.n = normal;
  out.status = st;
  return out;
}

}  // namespace

core::Result<MlsResult> MlsProject(const std::vector<core::Vec3d>& points, const MlsOptions& o,
                                   const std::vector<core::Vec3d>& viewpoints,
                                   const std::vector<uint16_t>& viewpoint_index,
                                   const core::ProgressFn& progress) {
  if (!(o.h > 0) || !std::isfinite(o.h)) return core::Fail("mls: h must be positive and finite");
  const double rs = o.support_radius > 0 ? o.support_radius : 3 * o.h;
  if (!std::isfinite(rs)) return core::Fail("mls: support radius is not finite");
  if (o.degree < 0 || o.degree > 2) return core::Fail("mls: degree must be 0, 1 or 2");
  if (!viewpoint_index.empty() && viewpoint_index.size() != points.size())
    return core::Fail("mls: viewpoint index count ", std::to_string(viewpoint_index.size()),
                      " differs from point count ", std::to_string(points.size()));
  for (size_t i = 0; i < points.size(); ++i)
    if (!core::IsFinite(points[i]))
      return core::Fail("mls: point ", std::to_string(i), ": non-finite coordinate");
  std::vector<core::Vec3d> views = viewpoints;
  if (views.empty()) views.push_back({0, 0, 0});
  for (size_t i = 0; i < viewpoint_index.size(); ++i)
    if (viewpoint_index[i] >= views.size())
      return core::Fail("mls: point ", std::to_string(i), ": viewpoint index ",
                        std::to_string(viewpoint_index[i]), " out of range");

  const auto t0 = std::chrono::steady_clock::now();
  MlsResult res;
  const size_t n = points.size();
  res.position.resize(n);
  res.normal.resize(n);
  res.status.resize(n);
  res.neighbors.resize(n);
  if (progress) progress({"building kd-tree", 0, n});
  KdTree tree(points);
  int threads = o.threads > 0 ? o.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  threads = int(std::min<size_t>(size_t(threads), std::max<size_t>(1, n / 256)));
  std::atomic<size_t> next{0}, done{0};
  std::mutex progress_mutex;
  const size_t block = 512;
  auto worker = [&](bool reporter) {
    std::vector<Neighbor> nb;
    std::vector<Eigen::Vector3d> local;
    std::vector<double> w;
    for (;;) {
      const size_t b = next.fetch_add(block);
      if (b >= n) break;
      const size_t e = std::min(n, b + block);
      for (size_t i = b; i < e; ++i) {
        const core::Vec3d& vp = views[viewpoint_index.empty() ? 0 : viewpoint_index[i]];
        uint16_t used = 0;
        const Projected pr =
            ProjectOne(tree, i, o, rs, Eigen::Vector3d(vp.x, vp.y, vp.z), nb, local, w, used);
        res.position[i] = {pr.p.x(), pr.p.y(), pr.p.z()};
        res.normal[i] = {pr.n.x(), pr.n.y(), pr.n.z()};
        res.status[i] = pr.status;
        res.neighbors[i] = used;
      }
      const size_t d = done.fetch_add(e - b) + (e - b);
      if (reporter && progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        progress({"mls projection", d, n});
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker, false);
  worker(true);
  for (auto& th : pool) th.join();
  for (size_t i = 0; i < n; ++i) res.count[int(res.status[i])]++;
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (progress) progress({"mls projection", n, n});
  return res;
}

}  // namespace pw::reg
