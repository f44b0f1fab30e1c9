#include "pose_graph.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <cmath>
#include <numeric>

namespace pw::reg {

namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Matrix3d Exp(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

double Rms(const std::vector<RigidPose>& x, const std::vector<PoseGraphEdge>& edges,
           std::vector<double>* per_edge) {
  double sum = 0, wsum = 0;
  if (per_edge) per_edge->assign(edges.size(), 0);
  for (size_t e = 0; e < edges.size(); ++e) {
    const auto& E = edges[e];
    double s = 0;
    for (size_t k = 0; k < E.p.size(); ++k)
      s += (x[E.i].Apply(E.p[k]) - x[E.j].Apply(E.q[k])).squaredNorm();
    if (per_edge && !E.p.empty()) (*per_edge)[e] = std::sqrt(s / double(E.p.size()));
    sum += E.weight * s;
    wsum += E.weight * double(E.p.size());
  }
  return wsum > 0 ? std::sqrt(sum / wsum) : 0;
}

}  // namespace

core::Result<PoseGraphResult> SolvePoseGraph(const std::vector<RigidPose>& initial,
                                             const std::vector<PoseGraphEdge>& edges,
                                             const PoseGraphOptions& o) {
  const size_t n = initial.size();
  if (n == 0) return core::Fail("pose graph: no scans");
  if (o.fixed >= n)
    return core::Fail("pose graph: fixed scan ", std::to_string(o.fixed), " out of range");
  for (size_t e = 0; e < edges.size(); ++e) {
    const auto& E = edges[e];
    if (E.i >= n || E.j >= n || E.i == E.j)
      return core::Fail("pose graph: edge ", std::to_string(e), " joins bad scans ",
                        std::to_string(E.i), "-", std::to_string(E.j));
    if (!E.nq.empty() && E.nq.size() != E.q.size())
      return core::Fail("pose graph: edge ", std::to_string(e),
                        ": normals differ in count from pairs");
    if (E.p.size() != E.q.size())
      return core::Fail("pose graph: edge ", std::to_string(e), ": pair lists differ in size");
    if (!E.w.empty() && E.w.size() != E.p.size())
      return core::Fail("pose graph: edge ", std::to_string(e),
                        ": weights differ in count from pairs");
    for (double wk : E.w)
      if (!(wk >= 0) || !std::isfinite(wk))
        return core::Fail("pose graph: edge ", std::to_string(e), ": bad pair weight");
    if (!(E.weight >= 0) || !std::isfinite(E.weight))
      return core::Fail("pose graph: edge ", std::to_string(e), ": bad weight");
  }
  // Every scan must be connected to the fixed one through edges with pairs.
  std::vector<size_t> parent(n);
  std::iota(parent.begin(), parent.end(), size_t(0));
  auto find = [&](size_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  for (const auto& E : edges)
    if (E.p.size() >= 3 && E.weight > 0) parent[find(E.i)] = find(E.j);
  for (size_t k = 0; k < n; ++k)
    if (find(k) != find(o.fixed))
      return core::Fail(
          "pose graph: ", k < o.names.size() ? o.names[k] : "scan " + std::to_string(k),
          " is not connected to the fixed scan ",
          o.fixed < o.names.size() ? o.names[o.fixed] : std::to_string(o.fixed),
          " by any overlapping pair");

  PoseGraphResult res;
  res.poses = initial;
  auto& x = res.poses;
  // Common centre and scale from the world positions of all pair points.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  size_t count = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  bool have_first = false;
  for (const auto& E : edges)
    for (const auto& p : E.p) {
      const Eigen::Vector3d y = x[E.i].Apply(p);
      if (!have_first) {
        first = y;
        have_first = true;
      }
      c += y - first;
      ++count;
    }
  if (count == 0) return core::Fail("pose graph: no point pairs");
  c = c / double(count) + first;
  double extent = 0;
  for (const auto& E : edges)
    for (const auto& p : E.p) extent = std::max(extent, (x[E.i].Apply(p) - c).norm());
  if (!(extent > 0)) extent = 1;
  res.rms_before = Rms(x, edges, nullptr);

  const size_t dim = 6 * n;
  for (int it = 0; it < o.max_iterations; ++it) {
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(dim, dim);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(dim);
    for (const auto& E : edges) {
      if (E.weight <= 0) continue;
      for (size_t k = 0; k < E.p.size(); ++k) {
        const Eigen::Vector3d yi = x[E.i].Apply(E.p[k]) - c;
        const Eigen::Vector3d yj = x[E.j].Apply(E.q[k]) - c;
        const Eigen::Vector3d r = yi - yj;
        // r(d) ~ r + Ji d_i + Jj d_j, with Ji = [-[y_i]x, I], Jj = [[y_j]x, -I].
        Eigen::Matrix<double, 3, 6> Ji, Jj;
        Ji << -Skew(yi), Eigen::Matrix3d::Identity();
        Jj << Skew(yj), -Eigen::Matrix3d::Identity();
        const size_t a = 6 * E.i, b = 6 * E.j;
        auto add = [&](const Eigen::Matrix<double, 1, 6>& ai, const Eigen::Matrix<double, 1, 6>& bj,
                       double rv, double w) {
          H.block<6, 6>(a, a) += w * ai.transpose() * ai;
          H.block<6, 6>(b, b) += w * bj.transpose() * bj;
          H.block<6, 6>(a, b) += w * ai.transpose() * bj;
          H.block<6, 6>(b, a) += w * bj.transpose() * ai;
          g.segment<6>(a) += w * ai.transpose() * rv;
          g.segment<6>(b) += w * bj.transpose() * rv;
        };
        const bool plane = !E.nq.empty();
        const double pw = plane ? E.point_weight : 1.0;
        const double we = E.weight * (E.w.empty() ? 1.0 : E.w[k]);
        if (we <= 0) continue;
        if (pw > 0)
          for (int m = 0; m < 3; ++m) add(Ji.row(m), Jj.row(m), r(m), we * pw);
        if (plane) {
          const Eigen::Vector3d nw = x[E.j].R * E.nq[k];
          add(nw.transpose() * Ji, nw.transpose() * Jj, nw.dot(r), we);
        }
      }
    }
    // Hold the fixed scan: identity rows, zero gradient.
    const size_t f = 6 * o.fixed;
    H.block(f, 0, 6, dim).setZero();
    H.block(0, f, dim, 6).setZero();
    H.block<6, 6>(f, f).setIdentity();
    g.segment<6>(f).setZero();
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(H);
    if (ldlt.info() != Eigen::Success)
      return core::Fail("pose graph: normal equations are singular");
    const Eigen::VectorXd d = -ldlt.solve(g);
    if (!d.allFinite()) return core::Fail("pose graph: the solve produced non-finite updates");
    double largest = 0;
    for (size_t k = 0; k < n; ++k) {
      if (k == o.fixed) continue;
      const Eigen::Vector3d w = d.segment<3>(6 * k), v = d.segment<3>(6 * k + 3);
      const Eigen::Matrix3d Rw = Exp(w);
      x[k].R = Rw * x[k].R;
      x[k].t = c + Rw * (x[k].t - c) + v;
      largest = std::max({largest, w.norm(), v.norm() / extent});
    }
    // Re-orthonormalise against drift.
    for (auto& p : x) {
      Eigen::Quaterniond q(p.R);
      p.R = q.normalized().toRotationMatrix();
    }
    res.iterations = it + 1;
    if (largest < o.tolerance) break;
  }
  res.rms_after = Rms(x, edges, &res.edge_rms);
  return res;
}

}  // namespace pw::reg
