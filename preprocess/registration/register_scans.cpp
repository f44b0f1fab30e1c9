#include "register_scans.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>

#include "colorize.h"
#include "kdtree.h"

namespace pw::reg {

using core::Vec3d;

Eigen::Matrix4d ToMatrix(const RigidPose& p) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = p.R;
  m.topRightCorner<3, 1>() = p.t;
  return m;
}

RigidPose FromMatrix(const Eigen::Matrix4d& m) {
  RigidPose p;
  // Re-orthonormalise (float PCL results).
  p.R = Eigen::Quaterniond(Eigen::Matrix3d(m.topLeftCorner<3, 3>())).normalized().toRotationMatrix();
  p.t = m.topRightCorner<3, 1>();
  return p;
}

std::vector<core::Vec3d> TransformPoints(const std::vector<core::Vec3d>& p, const RigidPose& T) {
  std::vector<core::Vec3d> out(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    const Eigen::Vector3d q = T.Apply(Eigen::Vector3d(p[i].x, p[i].y, p[i].z));
    out[i] = {q.x(), q.y(), q.z()};
  }
  return out;
}

namespace {

std::vector<size_t> SubsampleIndices(size_t n, size_t max_points) {
  std::vector<size_t> idx;
  if (n == 0 || max_points == 0) return idx;
  const double step = n > max_points ? double(n) / double(max_points) : 1.0;
  for (double f = 0; size_t(f) < n && idx.size() < max_points; f += step) idx.push_back(size_t(f));
  return idx;
}

OverlapStats Overlap(const std::vector<core::Vec3d>& source, const KdTree& target, double distance,
                     size_t max_samples) {
  OverlapStats s;
  const auto idx = SubsampleIndices(source.size(), max_samples);
  std::vector<double> d;
  d.reserve(idx.size());
  for (size_t i : idx) {
    Neighbor nb;
    if (target.Nearest(source[i], distance, nb)) d.push_back(std::sqrt(nb.sqr_distance));
  }
  s.samples = idx.size();
  s.close = d.size();
  if (s.samples) s.overlap = double(s.close) / double(s.samples);
  if (!d.empty()) {
    double e = 0;
    for (double x : d) e += x * x;
    s.rms = std::sqrt(e / double(d.size()));
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    s.median = d[d.size() / 2];
  }
  return s;
}

Eigen::Matrix4d Mat(const Similarity& s) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = s.s * s.R;
  m.topRightCorner<3, 1>() = s.t;
  return m;
}

}  // namespace

std::vector<core::Vec3d> Subsample(const std::vector<core::Vec3d>& p, size_t max_points) {
  std::vector<core::Vec3d> out;
  for (size_t i : SubsampleIndices(p.size(), max_points)) out.push_back(p[i]);
  return out;
}

OverlapStats EstimateOverlap(const std::vector<core::Vec3d>& source,
                             const std::vector<core::Vec3d>& target, double distance,
                             size_t max_samples) {
  const KdTree tree(target);
  return Overlap(source, tree, distance, max_samples);
}

core::Result<PairReport> AlignPair(const std::vector<core::Vec3d>& moving,
                                   const std::vector<core::Vec3d>& fixed,
                                   const std::vector<Eigen::Vector3d>* picks_a,
                                   const std::vector<Eigen::Vector3d>* picks_b,
                                   const std::vector<double>* picks_w, bool initial_only,
                                   const Eigen::Matrix4d& initial, const PairOptions& o) {
  PairReport r;
  Eigen::Matrix4d T = initial;
  if (picks_a && picks_b) {
    r.coarse = "picks";
    r.picks = HornAlign(*picks_a, *picks_b, picks_w ? *picks_w : std::vector<double>{}, o.horn);
    if (r.picks.status == AlignStatus::kDegenerate || r.picks.status == AlignStatus::kInvalid)
      return core::Fail("picked pairs are ", ToString(r.picks.status), ": ", r.picks.message);
    if (r.picks.status == AlignStatus::kMirrored)
      return core::Fail("picked pairs are mirrored (RMS ", std::to_string(r.picks.rms),
                        " m with the best rotation): check the order of the pairs and the "
                        "handedness of the scans");
    T = Mat(*r.picks.transform);
  } else if (!initial_only) {
    r.coarse = "features";
    PW_TRY_ASSIGN(r.features, FeatureAlign(moving, fixed, o.features));
    if (!r.features.converged)
      return core::Fail("automatic coarse alignment (FPFH + RANSAC) found no transform with ",
                        std::to_string(o.features.inlier_fraction), " inlier fraction; pick pairs");
    T = r.features.transform;
  } else {
    r.coarse = "initial";
  }
  if (o.use_icp) {
    PW_TRY_ASSIGN(r.icp, IcpAlign(moving, fixed, T, o.icp));
    r.icp_ran = true;
    T = r.icp.transform;
  }
  r.transform = T;
  const double d = o.overlap_distance > 0 ? o.overlap_distance : o.icp.max_correspondence_distance;
  RigidPose P;
  P.R = T.topLeftCorner<3, 3>();
  P.t = T.topRightCorner<3, 1>();
  r.overlap = EstimateOverlap(TransformPoints(moving, P), fixed, d);
  return r;
}

core::Result<GlobalReport> RegisterGlobal(const std::vector<std::vector<core::Vec3d>>& scans,
                                          const std::vector<RigidPose>& initial,
                                          const GlobalOptions& o,
                                          const core::ProgressFn& progress) {
  const size_t n = scans.size();
  if (n < 2) return core::Fail("global registration: need at least 2 scans");
  if (initial.size() != n) return core::Fail("global registration: one initial pose per scan needed");
  if (o.rounds < 1) return core::Fail("global registration: rounds must be >= 1");
  for (size_t k = 0; k < n; ++k)
    if (scans[k].size() < 10)
      return core::Fail("global registration: scan ", std::to_string(k), " has fewer than 10 points");
  const auto t0 = std::chrono::steady_clock::now();
  GlobalReport rep;
  rep.poses = initial;
  double dist = o.icp.max_correspondence_distance;
  // Unsigned PCA normals per scan (local frames) for the point-to-plane residuals.
  std::vector<std::vector<Vec3d>> normals(n);
  if (o.point_to_plane_graph)
    for (size_t k = 0; k < n; ++k) normals[k] = PcaNormals(scans[k], 10);
  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) pairs.emplace_back(i, j);
  for (int round = 0; round < o.rounds; ++round, dist *= 0.5) {
    std::vector<std::vector<core::Vec3d>> world(n), sub(n);
    std::vector<std::vector<size_t>> sub_idx(n);
    std::vector<KdTree> trees(n);
    for (size_t k = 0; k < n; ++k) {
      world[k] = TransformPoints(scans[k], rep.poses[k]);
      sub_idx[k] = SubsampleIndices(world[k].size(), o.icp_source_points);
      for (size_t i : sub_idx[k]) sub[k].push_back(world[k][i]);
      trees[k] = KdTree(world[k]);
    }
    std::vector<PoseGraphEdge> edges(pairs.size());
    std::vector<char> used(pairs.size(), 0);
    std::atomic<size_t> next{0}, done{0};
    std::mutex err_mutex, progress_mutex;
    std::string error;
    IcpOptions icp = o.icp;
    icp.max_correspondence_distance = dist;
    auto worker = [&]() {
      for (;;) {
        const size_t e = next.fetch_add(1);
        if (e >= pairs.size()) break;
        const auto [i, j] = pairs[e];
        const OverlapStats ov = Overlap(sub[i], trees[j], dist, 2000);
        if (ov.overlap >= o.min_overlap && ov.close >= 10) {
          auto res = IcpAlign(sub[i], world[j], Eigen::Matrix4d::Identity(), icp);
          if (!res.ok()) {
            std::lock_guard<std::mutex> lock(err_mutex);
            error = res.error().message;
          } else {
            // Pairs from the pairwise result: p (scan i frame) ~ q (scan j frame).
            const RigidPose delta = FromMatrix(res->transform);
            const auto keep = SubsampleIndices(sub_idx[i].size(), o.edge_pairs);
            PoseGraphEdge& E = edges[e];
            E.i = i;
            E.j = j;
            for (size_t s : keep) {
              const size_t pi = sub_idx[i][s];
              const core::Vec3d& w = world[i][pi];
              const Eigen::Vector3d moved = delta.Apply(Eigen::Vector3d(w.x, w.y, w.z));
              Neighbor nb;
              if (!trees[j].Nearest({moved.x(), moved.y(), moved.z()}, dist, nb)) continue;
              const core::Vec3d& pl = scans[i][pi];
              const core::Vec3d& ql = scans[j][nb.index];
              // p is the local point of scan i that pairwise ICP moved onto q.
              if (o.point_to_plane_graph) {
                const Vec3d& nn = normals[j][nb.index];
                if (core::Dot(nn, nn) == 0) continue;
                E.nq.emplace_back(nn.x, nn.y, nn.z);
              }
              E.p.emplace_back(pl.x, pl.y, pl.z);
              E.q.emplace_back(ql.x, ql.y, ql.z);
            }
            if (E.p.size() >= 10) used[e] = 1;
          }
        }
        const size_t d = ++done;
        if (progress) {
          std::lock_guard<std::mutex> lock(progress_mutex);
          progress({"pairwise ICP, round " + std::to_string(round + 1), d, pairs.size(), "pairs"});
        }
      }
    };
    const unsigned threads = std::max(1u, std::min(4u, std::thread::hardware_concurrency()));
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (auto& th : pool) th.join();
    if (!error.empty()) return core::Fail("global registration: ", error);
    std::vector<PoseGraphEdge> graph;
    std::vector<std::pair<size_t, size_t>> graph_pairs;
    for (size_t e = 0; e < edges.size(); ++e)
      if (used[e]) {
        graph.push_back(std::move(edges[e]));
        graph_pairs.push_back(pairs[e]);
      }
    PoseGraphOptions go = o.graph;
    go.fixed = o.fixed;
    PW_TRY_ASSIGN(PoseGraphResult pg, SolvePoseGraph(rep.poses, graph, go));
    rep.poses = pg.poses;
    rep.rms_before = pg.rms_before;
    rep.rms_after = pg.rms_after;
    if (round == o.rounds - 1) {
      rep.edges.clear();
      for (size_t e = 0; e < graph.size(); ++e) {
        GlobalEdgeReport er;
        er.i = graph[e].i;
        er.j = graph[e].j;
        er.pairs = graph[e].p.size();
        const auto a = TransformPoints(scans[er.i], rep.poses[er.i]);
        const auto b = TransformPoints(scans[er.j], rep.poses[er.j]);
        const OverlapStats s = EstimateOverlap(Subsample(a, 3000), b, dist);
        er.overlap = s.overlap;
        er.rms = s.rms;
        er.median = s.median;
        rep.edges.push_back(er);
      }
    }
  }
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace pw::reg
