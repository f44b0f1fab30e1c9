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
  p.R =
      Eigen::Quaterniond(Eigen::Matrix3d(m.topLeftCorner<3, 3>())).normalized().toRotationMatrix();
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

std::vector<size_t> SubsampleIndices(size_t n, size_t max_points, uint64_t seed = 1) {
  return RandomSubset(n, max_points, seed);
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

std::vector<core::Vec3d> Subsample(const std::vector<core::Vec3d>& p, size_t max_points,
                                   uint64_t seed) {
  std::vector<core::Vec3d> out;
  for (size_t i : SubsampleIndices(p.size(), max_points, seed)) out.push_back(p[i]);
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
  ScanModel fixed_model(fixed), moving_model(moving);
  fixed_model.Orient(o.fixed_origin, o.fixed_normals);
  moving_model.Orient(o.moving_origin, o.moving_normals);
  const double spacing = std::max(fixed_model.spacing(), moving_model.spacing());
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
    r.start_distance = std::max(3 * r.picks.rms, 10 * spacing);
    r.start_from = "picks: 3 x their RMS, at least 10 spacings";
  } else if (!initial_only) {
    r.coarse = "features";
    FeatureAlignOptions fo = o.features;
    if (!(fo.voxel > 0)) fo.voxel = DefaultVoxel(moving, fixed, spacing);
    PW_TRY_ASSIGN(r.features, FeatureAlign(moving, fixed, fo));
    if (!o.features.levelled && o.features.max_tilt_deg > 0 &&
        r.features.tilt_deg > o.features.max_tilt_deg)
      return core::Fail("automatic coarse alignment (FPFH + RANSAC) tips the vertical by ",
                        std::to_string(r.features.tilt_deg), " degrees (more than the ",
                        std::to_string(o.features.max_tilt_deg),
                        " allowed); pick pairs, or use --levelled for levelled scans");
    if (!r.features.converged)
      return core::Fail("automatic coarse alignment (FPFH + RANSAC) found no transform with ",
                        std::to_string(o.features.inlier_fraction), " inlier fraction; pick pairs");
    T = r.features.transform;
    r.start_distance = 3 * std::max(std::sqrt(r.features.fitness), r.features.voxel);
    r.start_from = "features: 3 x the larger of their residual and the voxel";
  } else {
    r.coarse = "initial";
    if (o.initial_error > 0) {
      r.start_distance = o.initial_error;
      r.start_from = "the given initial error";
    } else {
      r.start_distance = std::min(0.5, std::max(fixed_model.extent(), moving_model.extent()) / 4);
      r.start_from = "default initial error: min(0.5 m, extent / 4)";
    }
  }
  if (o.refine.start_distance > 0) {
    r.start_distance = o.refine.start_distance;
    r.start_from = "given";
  }
  double last_d = o.refine.final_distance > 0 ? o.refine.final_distance : 3 * spacing;
  if (o.use_icp) {
    RobustIcpOptions ro = o.refine;
    ro.start_distance = r.start_distance;
    ro.final_distance = last_d;
    auto icp = RobustIcp(moving_model, fixed_model, T, ro);
    if (!icp.ok()) return icp.error();
    r.icp = std::move(icp).value();
    r.icp_ran = true;
    T = r.icp.transform;
    last_d = r.icp.schedule.back();
  }
  r.transform = T;
  const double d = o.overlap_distance > 0 ? o.overlap_distance : last_d;
  r.overlap = EstimateOverlap(TransformPoints(moving, FromMatrix(T)), fixed, d);
  r.confidence =
      AssessPair(moving_model, fixed_model, T, o.moving_origin, o.fixed_origin, o.thresholds);
  return r;
}

namespace {

// Median distance from a point to its nearest other point of the same scan (from a sample).
double PointSpacing(const std::vector<core::Vec3d>& p, const KdTree& tree) {
  std::vector<double> d;
  std::vector<Neighbor> nb;
  for (size_t i : SubsampleIndices(p.size(), 500)) {
    tree.KnnSearch(p[i], 2, nb);
    if (nb.size() == 2 && nb[1].sqr_distance > 0) d.push_back(std::sqrt(nb[1].sqr_distance));
  }
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

Eigen::Vector3d E3(const core::Vec3d& v) { return {v.x, v.y, v.z}; }

struct PairMatches {
  PoseGraphEdge edge;
  size_t samples = 0;
};

}  // namespace

core::Result<GlobalReport> RegisterGlobal(const std::vector<std::vector<core::Vec3d>>& scans,
                                          const std::vector<RigidPose>& initial,
                                          const GlobalOptions& o,
                                          const core::ProgressFn& progress) {
  const size_t n = scans.size();
  if (n < 2) return core::Fail("global registration: need at least 2 scans");
  if (initial.size() != n)
    return core::Fail("global registration: one initial pose per scan needed");
  if (o.rounds < 1) return core::Fail("global registration: rounds must be >= 1");
  if (!(o.icp.max_correspondence_distance > 0))
    return core::Fail("global registration: the correspondence distance must be positive");
  auto name = [&](size_t k) {
    return k < o.names.size() ? o.names[k] : "scan " + std::to_string(k);
  };
  for (size_t k = 0; k < n; ++k)
    if (scans[k].size() < 10)
      return core::Fail("global registration: ", name(k), " has fewer than 10 points");
  const auto t0 = std::chrono::steady_clock::now();
  GlobalReport rep;
  rep.poses = initial;
  // Everything per scan is built once, in the scan's own frame: kd-tree, PCA normals, spacing,
  // the sample of source points. Queries are mapped into the target scan's frame instead.
  std::vector<KdTree> trees(n);
  std::vector<std::vector<Vec3d>> normals(n);
  std::vector<std::vector<size_t>> sample(n);
  std::vector<double> spacings;
  double lever = 0;
  for (size_t k = 0; k < n; ++k) {
    trees[k] = KdTree(scans[k]);
    normals[k] = PcaNormals(scans[k], 10);
    sample[k] = SubsampleIndices(scans[k].size(), o.icp_source_points, 1 + k);
    spacings.push_back(PointSpacing(scans[k], trees[k]));
    // Half the robust extent (twice the 90th percentile radius about the median point).
    std::vector<double> xs, ys, zs, r;
    for (size_t i : sample[k]) {
      xs.push_back(scans[k][i].x);
      ys.push_back(scans[k][i].y);
      zs.push_back(scans[k][i].z);
    }
    auto med = [](std::vector<double>& v) {
      std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
      return v[v.size() / 2];
    };
    const Eigen::Vector3d c(med(xs), med(ys), med(zs));
    for (size_t i : sample[k]) r.push_back((E3(scans[k][i]) - c).norm());
    std::sort(r.begin(), r.end());
    lever = std::max(lever, r[std::min(r.size() - 1, r.size() * 9 / 10)]);
  }
  rep.lever = lever;
  std::nth_element(spacings.begin(), spacings.begin() + long(n / 2), spacings.end());
  const double spacing = spacings[n / 2];
  // Coarse to fine: the distance halves each round, and rounds go on until it is within three
  // point spacings, never below two.
  std::vector<double> schedule;
  const double floor_d = spacing > 0 ? 2 * spacing : 0;
  for (double d = o.icp.max_correspondence_distance;; d *= 0.5) {
    schedule.push_back(std::max(d, floor_d));
    if (int(schedule.size()) >= o.rounds && (spacing <= 0 || schedule.back() <= 3 * spacing)) break;
    if (schedule.size() >= 64) break;
  }
  const double kCosNormal = std::cos(30.0 * M_PI / 180);
  std::vector<std::pair<size_t, size_t>> pairs;  // ordered: samples of i against scan j
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < n; ++j)
      if (i != j) pairs.emplace_back(i, j);
  const unsigned threads = std::max(1u, std::min(4u, std::thread::hardware_concurrency()));
  // Correspondences of every ordered pair at distance d under the current poses. A pair is an
  // edge only where the matches form a real surface overlap: at least min_overlap of the samples
  // have a partner within d whose normal agrees within 30 degrees and whose point-to-plane
  // distance is within d. Robust (Huber) weights on the point-to-plane residual, scale `huber`.
  auto match = [&](double d, double huber) {
    std::vector<PairMatches> out(pairs.size());
    std::atomic<size_t> next{0};
    auto worker = [&]() {
      for (;;) {
        const size_t e = next.fetch_add(1);
        if (e >= pairs.size()) break;
        const auto [i, j] = pairs[e];
        // Scan i's frame -> scan j's frame.
        RigidPose rel;
        rel.R = rep.poses[j].R.transpose() * rep.poses[i].R;
        rel.t = rep.poses[j].R.transpose() * (rep.poses[i].t - rep.poses[j].t);
        PairMatches& M = out[e];
        M.edge.i = i;
        M.edge.j = j;
        M.samples = sample[i].size();
        for (size_t s : sample[i]) {
          const Eigen::Vector3d pl = E3(scans[i][s]);
          const Eigen::Vector3d y = rel.Apply(pl);
          Neighbor nb;
          if (!trees[j].Nearest({y.x(), y.y(), y.z()}, d, nb)) continue;
          const Eigen::Vector3d nj = E3(normals[j][nb.index]);
          const Eigen::Vector3d ni = rel.R * E3(normals[i][s]);
          if (nj.squaredNorm() == 0 || ni.squaredNorm() == 0) continue;
          if (std::abs(ni.dot(nj)) < kCosNormal) continue;
          const Eigen::Vector3d ql = E3(scans[j][nb.index]);
          const double r = std::abs(nj.dot(y - ql));
          if (r > d) continue;
          M.edge.p.push_back(pl);
          M.edge.q.push_back(ql);
          if (o.point_to_plane_graph) M.edge.nq.push_back(nj);
          M.edge.w.push_back(huber > 0 && r > huber ? huber / r : 1.0);
        }
      }
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (auto& th : pool) th.join();
    return out;
  };
  auto is_edge = [&](const PairMatches& M) {
    return M.samples > 0 && M.edge.p.size() >= 10 &&
           double(M.edge.p.size()) / double(M.samples) >= o.min_overlap;
  };
  // Keep at most edge_pairs pairs per edge (evenly spread).
  auto thin = [&](PoseGraphEdge& E) {
    if (o.edge_pairs == 0 || E.p.size() <= o.edge_pairs) return;
    const auto keep = SubsampleIndices(E.p.size(), o.edge_pairs);
    PoseGraphEdge T;
    T.i = E.i;
    T.j = E.j;
    for (size_t k : keep) {
      T.p.push_back(E.p[k]);
      T.q.push_back(E.q[k]);
      if (!E.nq.empty()) T.nq.push_back(E.nq[k]);
      T.w.push_back(E.w[k]);
    }
    E = std::move(T);
  };
  const int kIterations = 8;  // match + solve steps per distance at most
  size_t step = 0;
  const size_t steps = schedule.size() * size_t(kIterations);
  bool first_solve = true;
  for (size_t round = 0; round < schedule.size(); ++round) {
    const double d = schedule[round];
    const double huber = std::max(spacing, d / 4);
    for (int it = 0; it < kIterations; ++it, ++step) {
      auto matches = match(d, huber);
      std::vector<PoseGraphEdge> graph;
      for (auto& M : matches)
        if (is_edge(M)) {
          thin(M.edge);
          graph.push_back(std::move(M.edge));
        }
      PoseGraphOptions go = o.graph;
      go.fixed = o.fixed;
      if (go.names.empty()) go.names = o.names;
      // The correspondences change after each solve: a few Gauss-Newton steps are enough.
      go.max_iterations = std::min(go.max_iterations, 3);
      PW_TRY_ASSIGN(PoseGraphResult pg, SolvePoseGraph(rep.poses, graph, go));
      if (first_solve) rep.rms_before = pg.rms_before;
      first_solve = false;
      rep.rms_after = pg.rms_after;
      // Largest pose change, in metres at the scans' extent (rotation) plus translation.
      double moved = 0;
      for (size_t k = 0; k < n; ++k) {
        const Eigen::AngleAxisd a(pg.poses[k].R * rep.poses[k].R.transpose());
        moved =
            std::max(moved, std::abs(a.angle()) * lever + (pg.poses[k].t - rep.poses[k].t).norm());
      }
      rep.poses = pg.poses;
      if (progress)
        progress({"global ICP at " + std::to_string(d) + " m", step + 1, steps, "steps"});
      ++rep.iterations;
      if (moved < 0.05 * std::max(spacing, 1e-9)) {
        step += size_t(kIterations - 1 - it);
        break;
      }
    }
  }
  const double d_last = schedule.back();
  // Per-scan score under a set of poses: mean of min(|residual|, d_last) over the scan's
  // samples against the nearest other scan.
  auto score = [&](const std::vector<RigidPose>& poses) {
    std::vector<double> sc(n, 0);
    for (size_t i = 0; i < n; ++i) {
      double sum = 0;
      for (size_t s : sample[i]) {
        double best = d_last;
        const Eigen::Vector3d w = poses[i].Apply(E3(scans[i][s]));
        for (size_t j = 0; j < n; ++j) {
          if (j == i) continue;
          const Eigen::Vector3d y = poses[j].R.transpose() * (w - poses[j].t);
          Neighbor nb;
          if (!trees[j].Nearest({y.x(), y.y(), y.z()}, d_last, nb)) continue;
          const Eigen::Vector3d nj = E3(normals[j][nb.index]);
          const double r = nj.squaredNorm() > 0 ? std::abs(nj.dot(y - E3(scans[j][nb.index])))
                                                : std::sqrt(nb.sqr_distance);
          best = std::min(best, r);
        }
        sum += best;
      }
      sc[i] = sample[i].empty() ? 0 : sum / double(sample[i].size());
    }
    return sc;
  };
  rep.score_start = score(initial);
  rep.score_solved = score(rep.poses);
  rep.kept_start.assign(n, false);
  for (size_t k = 0; k < n; ++k)
    if (k != o.fixed &&
        rep.score_solved[k] > rep.score_start[k] * (1 + o.keep_start_tolerance) + 1e-12) {
      rep.poses[k] = initial[k];
      rep.kept_start[k] = true;
    }
  // Report the unordered pairs that are edges at the last distance, after the final solve.
  const auto matches = match(d_last, 0);
  for (size_t e = 0; e < pairs.size(); ++e) {
    const auto [i, j] = pairs[e];
    if (i > j) continue;
    const size_t back = j * (n - 1) + (i < j ? i : i - 1);  // index of (j, i)
    if (!is_edge(matches[e]) && !is_edge(matches[back])) continue;
    GlobalEdgeReport er;
    er.i = i;
    er.j = j;
    er.pairs = matches[e].edge.p.size() + matches[back].edge.p.size();
    const auto a = TransformPoints(scans[i], rep.poses[i]);
    const auto b = TransformPoints(scans[j], rep.poses[j]);
    const OverlapStats s = EstimateOverlap(Subsample(a, 3000), b, d_last);
    er.overlap = s.overlap;
    er.rms = s.rms;
    er.median = s.median;
    rep.edges.push_back(er);
  }
  rep.rounds = schedule.size();
  rep.spacing = spacing;
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace pw::reg
