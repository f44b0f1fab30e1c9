// pw-prep denoise, rtpi-register and colorize: parse options, call the library, report.
#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "camera_cv.h"
#include "camera_model.h"
#include "colorize.h"
#include "command.h"
#include "core/progress.h"
#include "correspondences.h"
#include "image/image.h"
#include "io/reader.h"
#include "io/rtpi.h"
#include "io/writer.h"
#include "mls.h"
#include "register_scans.h"
#include "transforms_file.h"

namespace pw::prep {

namespace {

using core::Vec3d;

bool EndsWith(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  std::string t = s.substr(s.size() - suffix.size());
  std::transform(t.begin(), t.end(), t.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return t == suffix;
}

std::string BaseName(const std::string& p) {
  const size_t s = p.find_last_of('/');
  return s == std::string::npos ? p : p.substr(s + 1);
}

int Report(const std::string& msg) { return ReportError({msg}); }

core::Status WriteChunk(const std::string& path, const io::PointChunk& chunk) {
  io::WriterOptions wo;
  wo.attributes = chunk.attributes;
  PW_TRY_ASSIGN(auto w, io::CreatePointWriter(path, wo));
  PW_TRY(w->Write(chunk));
  return w->Close();
}

Eigen::Matrix4d PoseMatrix(const io::Pose& p) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() =
      Eigen::Quaterniond(p.qw, p.qx, p.qy, p.qz).normalized().toRotationMatrix();
  m.topRightCorner<3, 1>() = Eigen::Vector3d(p.t.x, p.t.y, p.t.z);
  return m;
}

io::Pose ToIoPose(const Eigen::Matrix4d& m) {
  const Eigen::Quaterniond q = reg::QuaternionFromMatrix(m.topLeftCorner<3, 3>());
  io::Pose p;
  p.qw = q.w();
  p.qx = q.x();
  p.qy = q.y();
  p.qz = q.z();
  p.t = {m(0, 3), m(1, 3), m(2, 3)};
  return p;
}

nlohmann::json MatrixJson(const Eigen::Matrix4d& m) {
  nlohmann::json a = nlohmann::json::array();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) a.push_back(m(r, c));
  return a;
}

// ---------------------------------------------------------------- denoise
struct DenoiseOpts {
  std::string input, output;
  double accuracy = 0.0127;
  double h = 0, support = 0;
  int degree = 2, min_neighbors = 3, threads = 0;
  std::vector<double> viewpoint;
  bool json = false;
};

int RunDenoise(DenoiseOpts& o) {
  reg::MlsOptions mo;
  if (!(o.accuracy > 0)) return Report("denoise: --accuracy must be positive");
  mo.h = o.h > 0 ? o.h : 4 * o.accuracy;
  mo.support_radius = o.support;
  mo.degree = o.degree;
  mo.min_neighbors = o.min_neighbors;
  mo.threads = o.threads;
  io::PointChunk chunk;
  io::RtpiScan rtpi;
  const bool is_rtpi = EndsWith(o.input, ".rtpi");
  std::vector<Vec3d> views;
  if (is_rtpi) {
    auto r = io::ReadRtpi(o.input);
    if (!r.ok()) return ReportError(r.error());
    rtpi = std::move(r).value();
    chunk = io::RtpiToPoints(rtpi);
    views.push_back(rtpi.pose.t);  // the scanner origin in world coordinates
  } else {
    auto r = io::ReadAll(o.input);
    if (!r.ok()) return ReportError(r.error());
    chunk = std::move(r).value();
  }
  if (o.viewpoint.size() == 3) views = {Vec3d{o.viewpoint[0], o.viewpoint[1], o.viewpoint[2]}};
  core::ProgressLine line;
  auto res = reg::MlsProject(chunk.position, mo, views, {}, line.fn());
  line.Finish();
  if (!res.ok()) return Report(o.input + ": " + res.error().message);
  const reg::MlsResult& m = *res;
  uint64_t along_ray_grazing = 0;
  if (is_rtpi && EndsWith(o.output, ".rtpi")) {
    // Same strips and samples: each sample keeps its ray (theta, phi) and moves along it to where
    // the ray meets the MLS surface (the tangent plane at its projection). A grazing ray (the
    // plane within about 6 degrees of the ray) or a point without a normal takes its
    // projection's distance along the ray instead.
    size_t k = 0;
    for (auto& strip : rtpi.strips)
      for (auto& s : strip.samples) {
        const Vec3d q = io::PoseApplyInverse(rtpi.pose, m.position[k]);
        const Vec3d n = io::PoseApplyInverse(rtpi.pose, m.position[k] + m.normal[k]) - q;
        ++k;
        io::RtpiSample unit = s;
        unit.r = 1;
        const Vec3d d = io::RtpiToLocal(unit);
        const double nn = core::Norm(n), dn = core::Dot(d, n);
        double r = core::Dot(q, d);
        if (nn > 0 && std::abs(dn) > 0.1 * nn)
          r = core::Dot(q, n) / dn;
        else if (nn > 0)
          ++along_ray_grazing;
        if (std::isfinite(r) && r > 0) s.r = r;
      }
    if (auto st = io::WriteRtpi(o.output, rtpi); !st.ok()) return ReportError(st.error());
  } else {
    chunk.position = m.position;
    chunk.attributes |= io::kNormal;
    chunk.normal.resize(m.normal.size());
    for (size_t i = 0; i < m.normal.size(); ++i)
      chunk.normal[i] = {float(m.normal[i].x), float(m.normal[i].y), float(m.normal[i].z)};
    if (auto st = WriteChunk(o.output, chunk); !st.ok()) return ReportError(st.error());
  }
  const double pps = m.seconds > 0 ? double(chunk.size()) / m.seconds : 0;
  if (o.json) {
    nlohmann::json j;
    j["input"] = o.input;
    j["output"] = o.output;
    j["points"] = chunk.size();
    j["h"] = mo.h;
    j["support_radius"] = mo.support_radius > 0 ? mo.support_radius : 3 * mo.h;
    j["degree"] = mo.degree;
    for (int s = 0; s < 5; ++s) j["status"][reg::ToString(reg::MlsStatus(s))] = m.count[s];
    j["seconds"] = m.seconds;
    j["points_per_second"] = pps;
    if (EndsWith(o.output, ".rtpi")) j["along_ray_grazing"] = along_ray_grazing;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf(
        "denoise: %zu points in %.2f s (%.0f points/s); degree2 %llu, degree1 %llu, plane %llu, "
        "unsmoothed (too few neighbours) %llu, invalid %llu\n",
        chunk.size(), m.seconds, pps, (unsigned long long)m.count[0],
        (unsigned long long)m.count[1], (unsigned long long)m.count[2],
        (unsigned long long)m.count[3], (unsigned long long)m.count[4]);
  }
  return 0;
}

// ---------------------------------------------------------------- rtpi-register
struct RegisterOpts {
  std::vector<std::string> scans;
  std::string output, picks, initial;
  bool no_icp = false, no_auto = false, auto_start = false, point_to_plane = false, global = false;
  bool json = false, svd = false, levelled = false, accept_doubtful = false;
  std::vector<double> up;            // empty: 0 0 1, or with --levelled the vertical from the data
  std::vector<std::string> origins;  // NAME=X,Y,Z
  double max_distance = 0, initial_error = 0, voxel = 0, min_overlap = 0.05, max_tilt = 0;
  int iterations = 30, rounds = 3;
};

nlohmann::json ConfidenceJson(const reg::PairConfidence& c) {
  nlohmann::json j = {{"overlap_moving", c.overlap_moving},
                      {"overlap_fixed", c.overlap_fixed},
                      {"residual_median", c.residual_median},
                      {"residual_ratio", c.residual_ratio},
                      {"noise", c.noise},
                      {"spacing", c.spacing},
                      {"noise_level", c.noise_level},
                      {"constraint", c.constraint},
                      {"free_space", nullptr},
                      {"reasons", c.reasons}};
  if (c.free_space) j["free_space"] = *c.free_space;
  return j;
}

std::string Reasons(const reg::PairConfidence& c) {
  std::string s;
  for (const auto& r : c.reasons) s += (s.empty() ? "" : "; ") + r;
  return s;
}

// The scans as read, each in its file's frame: points, normals (empty where a scan has none) and
// the scanner origin (from an .rtpi file or --origin) where one is known.
struct ScanSet {
  std::vector<std::vector<Vec3d>> pts, nrm;
  std::vector<std::optional<Eigen::Vector3d>> origin;
};

// What a run reports: the --json document and one line per doubtful verdict ("A -> B: reasons").
struct RegisterFindings {
  nlohmann::json js;
  std::vector<std::string> doubtful;
};

// Options that exclude each other or are out of range, before any file is read.
core::Status CheckRegisterOptions(const RegisterOpts& o) {
  if (o.scans.size() < 2)
    return core::Error{"rtpi-register: give at least two scans (the first is fixed)"};
  if (!o.picks.empty() && o.scans.size() != 2)
    return core::Error{
        "rtpi-register: --picks needs exactly two scans (moving pairs first, fixed second)"};
  if (o.auto_start && o.no_auto)
    return core::Error{"rtpi-register: --auto and --no-auto exclude each other"};
  if (o.max_distance < 0 || o.initial_error < 0 || !std::isfinite(o.max_distance) ||
      !std::isfinite(o.initial_error))
    return core::Error{"rtpi-register: --max-distance and --initial-error must be >= 0"};
  return core::Ok();
}

// Reads every scan: at least 10 points, all finite; an .rtpi scan also gives its station.
core::Result<ScanSet> ReadScans(const std::vector<std::string>& scans) {
  ScanSet set;
  set.origin.resize(scans.size());
  for (size_t k = 0; k < scans.size(); ++k) {
    const std::string& s = scans[k];
    auto r = io::ReadAll(s);
    if (!r.ok()) return r.error();
    if (r->size() < 10) return core::Error{s + ": fewer than 10 points, nothing to register"};
    for (size_t i = 0; i < r->position.size(); ++i) {
      const Vec3d& q = r->position[i];
      if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z))
        return core::Error{s + ": point " + std::to_string(i) + " has a non-finite coordinate"};
    }
    set.pts.push_back(std::move(r->position));
    set.nrm.emplace_back();
    if (r->has(io::kNormal))
      for (const auto& n : r->normal) set.nrm.back().push_back({n.x, n.y, n.z});
    if (EndsWith(s, ".rtpi")) {  // the station: the scanner origin in the file's frame
      auto scan = io::ReadRtpi(s);
      if (!scan.ok()) return scan.error();
      set.origin[k] = Eigen::Vector3d(scan->pose.t.x, scan->pose.t.y, scan->pose.t.z);
    }
  }
  return set;
}

// --origin NAME=X,Y,Z: the scanner origin of the scan NAME (path or file name).
core::Status ApplyOrigins(const std::vector<std::string>& specs,
                          const std::vector<std::string>& scans,
                          std::vector<std::optional<Eigen::Vector3d>>& origin) {
  for (const auto& spec : specs) {
    const size_t eq = spec.rfind('=');
    double x, y, z;
    char tail;
    if (eq == std::string::npos ||
        std::sscanf(spec.c_str() + eq + 1, "%lf,%lf,%lf%c", &x, &y, &z, &tail) != 3 ||
        !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
      return core::Error{"rtpi-register: --origin '" + spec + "' is not NAME=X,Y,Z"};
    const std::string nm = spec.substr(0, eq);
    bool found = false;
    for (size_t k = 0; k < scans.size(); ++k)
      if (scans[k] == nm || BaseName(scans[k]) == nm) {
        origin[k] = Eigen::Vector3d(x, y, z);
        found = true;
      }
    if (!found)
      return core::Error{"rtpi-register: --origin names " + nm + ", which is not a given scan"};
  }
  return core::Ok();
}

// The vertical: --up as given, else 0 0 1. Returns whether --up was given.
core::Result<bool> ResolveUp(std::vector<double>& up) {
  const bool up_given = !up.empty();
  if (!up_given) up = {0, 0, 1};
  if (up.size() != 3 || !(std::hypot(up[0], up[1], up[2]) > 0) || !std::isfinite(up[0]) ||
      !std::isfinite(up[1]) || !std::isfinite(up[2]))
    return core::Error{"rtpi-register: --up needs three finite numbers, not all zero"};
  return up_given;
}

// The start pose of every scan from --initial, found by file name.
core::Result<std::vector<reg::RigidPose>> ReadInitialPoses(const std::string& initial,
                                                           const std::vector<std::string>& scans) {
  PW_TRY_ASSIGN(auto tf, reg::ReadTransforms(initial));
  std::vector<reg::RigidPose> poses(scans.size());
  for (size_t k = 0; k < scans.size(); ++k) {
    const reg::ScanTransform* st = tf.Find(BaseName(scans[k]));
    if (!st) return core::Error{initial + ": no transform for scan " + BaseName(scans[k])};
    poses[k] = reg::FromMatrix(PoseMatrix(st->pose));
  }
  return poses;
}

reg::PairOptions PairOptionsFrom(const RegisterOpts& o) {
  reg::PairOptions po;
  po.use_icp = !o.no_icp;
  po.refine.start_distance = o.max_distance;
  po.refine.iterations = o.iterations;
  po.initial_error = o.initial_error;
  po.features.voxel = o.voxel;
  po.features.levelled = o.levelled;
  po.features.up = {o.up[0], o.up[1], o.up[2]};
  po.features.max_tilt_deg = o.max_tilt;
  return po;
}

// The vertical of two levelled scans found in their data (both as placed); they must agree.
core::Result<Eigen::Vector3d> DataUp(const std::vector<Vec3d>& fixed,
                                     const std::vector<Vec3d>& moving,
                                     const std::string& fixed_name,
                                     const std::string& moving_name) {
  const Eigen::Vector3d z(0, 0, 1);
  auto uf = reg::DominantUp(reg::ScanModel(fixed), z);
  if (!uf.ok()) return core::Error{fixed_name + ": " + uf.error().message};
  auto um = reg::DominantUp(reg::ScanModel(moving), z);
  if (!um.ok()) return core::Error{moving_name + ": " + um.error().message};
  const double a = std::acos(std::clamp(uf->dot(*um), -1.0, 1.0)) * 180 / M_PI;
  if (a > 2)
    return core::Error{moving_name + " -> " + fixed_name + ": the verticals found in the " +
                       "data differ by " + std::to_string(a) +
                       " degrees, so the scans are not both levelled; give --up or drop " +
                       "--levelled"};
  return Eigen::Vector3d((*uf + *um).normalized());
}

// The --json entry of one chain pair; `up` is the vertical its coarse search used.
nlohmann::json ChainPairJson(const RegisterOpts& o, size_t k, const reg::PairReport& r,
                             const Vec3d& up, bool up_given, const reg::RigidPose& pose) {
  nlohmann::json pj;
  pj["moving"] = o.scans[k];
  pj["fixed"] = o.scans[k - 1];
  pj["coarse"] = r.coarse;
  if (r.coarse == "picks")
    pj["picks"] = {{"status", reg::ToString(r.picks.status)},
                   {"rms", r.picks.rms},
                   {"pairs", r.picks.used_pairs}};
  if (r.coarse == "features")
    pj["features"] = {{"inliers", r.features.inliers},
                      {"fitness", r.features.fitness},
                      {"seconds", r.features.seconds},
                      {"levelled", o.levelled},
                      {"up", {up.x, up.y, up.z}},
                      {"up_from", up_given ? "--up" : (o.levelled ? "data" : "default")},
                      {"hypotheses", r.features.hypotheses},
                      {"tilt_deg", r.features.tilt_deg},
                      {"voxel", r.features.voxel}};
  if (r.icp_ran)
    pj["icp"] = {{"schedule", r.icp.schedule},
                 {"start_from", r.start_from},
                 {"iterations", r.icp.iterations},
                 {"matches", r.icp.matches},
                 {"seconds", r.icp.seconds}};
  pj["overlap"] = r.overlap.overlap;
  pj["residual_rms"] = r.overlap.rms;
  pj["residual_median"] = r.overlap.median;
  pj["confidence"] = ConfidenceJson(r.confidence);
  pj["verdict"] = r.confidence.verdict();
  pj["transform"] = MatrixJson(ToMatrix(pose));
  return pj;
}

void PrintChainPair(const std::string& moving, const std::string& fixed, const reg::PairReport& r) {
  const auto& c = r.confidence;
  std::printf(
      "%s -> %s: %s%s, overlap %.1f%% / %.1f%% at %.3g m, residual median %.3g m "
      "(%.2f x noise)%s: %s%s%s\n",
      BaseName(moving).c_str(), BaseName(fixed).c_str(), r.coarse.c_str(),
      r.icp_ran ? " + ICP" : "", 100 * c.overlap_moving, 100 * c.overlap_fixed, c.noise_level,
      c.residual_median, c.residual_ratio,
      c.free_space
          ? (", free space " + std::to_string(100 * *c.free_space).substr(0, 5) + "%").c_str()
          : "",
      c.verdict().c_str(), c.ok ? "" : " (", c.ok ? "" : (Reasons(c) + ")").c_str());
}

// The pairwise chain (also the start of the global mode when no initial poses were given): scan
// k moves onto scan k-1 as already placed. Updates `poses` (and the vertical in `po` where it
// comes from the data); returns the largest point spacing the pairs measured.
core::Result<double> RegisterChain(const RegisterOpts& o, const ScanSet& scans, bool up_given,
                                   bool coarse_search, reg::PairOptions& po,
                                   std::vector<reg::RigidPose>& poses, RegisterFindings& out,
                                   core::ProgressLine& line) {
  const auto& pts = scans.pts;
  const auto& nrm = scans.nrm;
  double chain_spacing = 0;
  auto place = [&](const std::optional<Eigen::Vector3d>& x, const reg::RigidPose& P) {
    return x ? std::optional<Eigen::Vector3d>(P.Apply(*x)) : std::nullopt;
  };
  for (size_t k = 1; k < pts.size(); ++k) {
    const auto fixed = reg::TransformPoints(pts[k - 1], poses[k - 1]);
    reg::PointPairs pp;
    if (!o.picks.empty()) {
      PW_TRY_ASSIGN(pp, reg::ReadPointPairs(o.picks));
      if (o.svd) {
        const auto u = reg::UmeyamaAlign(pp.a, pp.b, pp.w);
        out.js["svd"] = {{"status", reg::ToString(u.status)}, {"rms", u.rms}};
      }
    }
    const bool use_picks = !o.picks.empty();
    const Eigen::Matrix4d start = ToMatrix(poses[k]);
    // Without picks the coarse step runs on points in the pose they already have.
    auto moving = reg::TransformPoints(pts[k], poses[k]);
    auto rotated = [&](size_t s) {
      std::vector<Vec3d> n(nrm[s].size());
      for (size_t i = 0; i < n.size(); ++i) {
        const Eigen::Vector3d v =
            poses[s].R * Eigen::Vector3d(nrm[s][i].x, nrm[s][i].y, nrm[s][i].z);
        n[i] = {v.x(), v.y(), v.z()};
      }
      return n;
    };
    const auto moving_n = rotated(k), fixed_n = rotated(k - 1);
    po.features.source_normals = moving_n.empty() ? nullptr : &moving_n;
    po.features.target_normals = fixed_n.empty() ? nullptr : &fixed_n;
    po.moving_normals = po.features.source_normals;
    po.fixed_normals = po.features.target_normals;
    po.moving_origin = use_picks ? scans.origin[k] : place(scans.origin[k], poses[k]);
    po.fixed_origin = place(scans.origin[k - 1], poses[k - 1]);
    if (o.levelled && !up_given && !use_picks && coarse_search) {
      PW_TRY_ASSIGN(const Eigen::Vector3d up, DataUp(fixed, moving, o.scans[k - 1], o.scans[k]));
      po.features.up = {up.x(), up.y(), up.z()};
    }
    line.fn()({"registering " + BaseName(o.scans[k]), k - 1, pts.size() - 1, "pairs"});
    auto r = reg::AlignPair(use_picks ? pts[k] : moving, fixed, use_picks ? &pp.a : nullptr,
                            use_picks ? &pp.b : nullptr, use_picks ? &pp.w : nullptr,
                            !use_picks && !coarse_search, Eigen::Matrix4d::Identity(), po);
    po.features.source_normals = po.features.target_normals = nullptr;  // they die here
    po.moving_normals = po.fixed_normals = nullptr;
    if (!r.ok())
      return core::Error{o.scans[k] + " -> " + o.scans[k - 1] + ": " + r.error().message};
    const Eigen::Matrix4d T = use_picks ? r->transform : Eigen::Matrix4d(r->transform * start);
    poses[k] = reg::FromMatrix(T);
    chain_spacing = std::max(chain_spacing, r->confidence.spacing);
    const auto& c = r->confidence;
    out.js["pairs"].push_back(ChainPairJson(o, k, *r, po.features.up, up_given, poses[k]));
    if (!c.ok)
      out.doubtful.push_back(BaseName(o.scans[k]) + " -> " + BaseName(o.scans[k - 1]) + ": " +
                             Reasons(c));
    if (!o.json) PrintChainPair(o.scans[k], o.scans[k - 1], *r);
  }
  line.Finish();
  return chain_spacing;
}

// The global mode's options: the first correspondence distance from --max-distance, the start's
// uncertainty or the chain's spacing, in that order.
reg::GlobalOptions GlobalOptionsFrom(const RegisterOpts& o, bool have_initial, double chain_spacing,
                                     const ScanSet& scans) {
  reg::GlobalOptions go;
  go.icp.max_correspondence_distance = o.max_distance > 0 ? o.max_distance
                                       : have_initial ? (o.initial_error > 0 ? o.initial_error : 0)
                                                      : 8 * chain_spacing;
  go.rounds = o.rounds;
  go.min_overlap = o.min_overlap;
  for (const auto& s : o.scans) go.names.push_back(BaseName(s));
  if (!(go.icp.max_correspondence_distance > 0)) {
    // From a given start without --initial-error: min(0.5 m, extent / 4) of the largest scan.
    double ext = 0;
    for (const auto& p : scans.pts) ext = std::max(ext, reg::ScanModel(p).extent());
    go.icp.max_correspondence_distance = std::min(0.5, ext / 4);
  }
  return go;
}

// The transforms file: one pose per scan, named by its file name.
core::Status WritePoses(const std::string& output, const std::vector<std::string>& scans,
                        const std::vector<reg::RigidPose>& poses) {
  reg::TransformsFile tf;
  for (size_t k = 0; k < scans.size(); ++k)
    tf.scans.push_back({BaseName(scans[k]), ToIoPose(ToMatrix(poses[k]))});
  return reg::WriteTransforms(output, tf);
}

// The joint solve from `poses`. When it fails the start poses are still written, so that
// nothing of the pairwise work is lost.
core::Result<reg::GlobalReport> SolveGlobal(const RegisterOpts& o, const ScanSet& scans,
                                            const std::vector<reg::RigidPose>& poses,
                                            const reg::GlobalOptions& go,
                                            core::ProgressLine& line) {
  auto g = reg::RegisterGlobal(scans.pts, poses, go, line.fn());
  line.Finish();
  if (!g.ok()) {
    PW_TRY(WritePoses(o.output, o.scans, poses));
    return core::Error{g.error().message + " (the start poses were written to " + o.output + ")"};
  }
  return g;
}

// Reports the solve and the verdict of each global edge under the final poses (each scan in
// its own frame); a scan without an edge judged ok is doubtful. Replaces the chain's verdicts.
void AssessGlobal(const RegisterOpts& o, const ScanSet& scans, const reg::GlobalReport& g,
                  RegisterFindings& out) {
  const auto& pts = scans.pts;
  const auto& poses = g.poses;
  out.js["global"] = {{"rms_before", g.rms_before},
                      {"rms_after", g.rms_after},
                      {"seconds", g.seconds},
                      {"lever", g.lever}};
  for (size_t k = 0; k < o.scans.size(); ++k) {
    out.js["global"]["scans"].push_back({{"scan", o.scans[k]},
                                         {"score_start", g.score_start[k]},
                                         {"score_solved", g.score_solved[k]},
                                         {"kept_start", bool(g.kept_start[k])}});
    if (g.kept_start[k])
      std::fprintf(stderr,
                   "pw-prep: rtpi-register: %s keeps its start pose: the joint solve raised its "
                   "residual score from %.3g m to %.3g m\n",
                   o.scans[k].c_str(), g.score_start[k], g.score_solved[k]);
  }
  std::vector<std::unique_ptr<reg::ScanModel>> models(pts.size());
  auto model = [&](size_t k) -> const reg::ScanModel& {
    if (!models[k]) {
      models[k] = std::make_unique<reg::ScanModel>(pts[k]);
      models[k]->Orient(scans.origin[k], scans.nrm[k].empty() ? nullptr : &scans.nrm[k]);
    }
    return *models[k];
  };
  out.doubtful.clear();
  std::vector<bool> has_ok(pts.size(), false);
  for (const auto& e : g.edges) {
    const Eigen::Matrix4d T =
        ToMatrix(reg::RigidPose{poses[e.j].R.transpose() * poses[e.i].R,
                                poses[e.j].R.transpose() * (poses[e.i].t - poses[e.j].t)});
    const auto c = reg::AssessPair(model(e.i), model(e.j), T, scans.origin[e.i], scans.origin[e.j]);
    if (c.ok) has_ok[e.i] = has_ok[e.j] = true;
    out.js["global"]["edges"].push_back({{"i", e.i},
                                         {"j", e.j},
                                         {"moving", o.scans[e.i]},
                                         {"fixed", o.scans[e.j]},
                                         {"overlap", e.overlap},
                                         {"residual_rms", e.rms},
                                         {"residual_median", e.median},
                                         {"pairs", e.pairs},
                                         {"confidence", ConfidenceJson(c)},
                                         {"verdict", c.verdict()}});
    if (!o.json)
      std::printf(
          "edge %s - %s: overlap %.1f%% / %.1f%%, residual median %.3g m (%.2f x noise): "
          "%s%s%s%s\n",
          BaseName(o.scans[e.i]).c_str(), BaseName(o.scans[e.j]).c_str(), 100 * c.overlap_moving,
          100 * c.overlap_fixed, c.residual_median, c.residual_ratio, c.verdict().c_str(),
          c.ok ? "" : " (", c.ok ? "" : Reasons(c).c_str(), c.ok ? "" : ")");
  }
  for (size_t k = 0; k < pts.size(); ++k)
    if (!has_ok[k]) out.doubtful.push_back(BaseName(o.scans[k]) + ": no edge with an ok verdict");
  if (!o.json)
    std::printf("global: pose-graph RMS %.3g m -> %.3g m in %.1f s\n", g.rms_before, g.rms_after,
                g.seconds);
}

// Writes the transforms file, prints the --json report and the doubtful verdicts; exit code 2
// when something is doubtful and --accept-doubtful is not given.
int FinishRegister(const RegisterOpts& o, const std::vector<reg::RigidPose>& poses,
                   RegisterFindings& out) {
  out.js["verdict"] = out.doubtful.empty() ? "ok" : "doubtful";
  if (auto st = WritePoses(o.output, o.scans, poses); !st.ok()) return ReportError(st.error());
  if (o.json) std::printf("%s\n", out.js.dump(2).c_str());
  if (out.doubtful.empty()) return 0;
  for (const auto& d : out.doubtful)
    std::fprintf(stderr, "pw-prep: rtpi-register: doubtful: %s\n", d.c_str());
  if (o.accept_doubtful) return 0;
  std::fprintf(stderr,
               "pw-prep: rtpi-register: %zu doubtful result(s); %s was written, exit 2 "
               "(--accept-doubtful to accept)\n",
               out.doubtful.size(), o.output.c_str());
  return 2;
}

int RunRegister(RegisterOpts& o) {
  if (auto st = CheckRegisterOptions(o); !st.ok()) return ReportError(st.error());
  auto scans = ReadScans(o.scans);
  if (!scans.ok()) return ReportError(scans.error());
  if (auto st = ApplyOrigins(o.origins, o.scans, scans->origin); !st.ok())
    return ReportError(st.error());
  auto up_given = ResolveUp(o.up);
  if (!up_given.ok()) return ReportError(up_given.error());
  std::vector<reg::RigidPose> poses(scans->pts.size());
  const bool have_initial = !o.initial.empty();
  if (have_initial) {
    auto initial = ReadInitialPoses(o.initial, o.scans);
    if (!initial.ok()) return ReportError(initial.error());
    poses = std::move(initial).value();
  }
  // A given start is used as it is; the automatic coarse search runs without one, or with --auto.
  const bool coarse_search = have_initial ? o.auto_start : !o.no_auto;
  reg::PairOptions po = PairOptionsFrom(o);
  RegisterFindings out;
  out.js["scans"] = o.scans;
  core::ProgressLine line;
  const bool pairwise = o.scans.size() == 2 && !o.global;
  double chain_spacing = 0;
  if (pairwise || !have_initial) {
    auto chain = RegisterChain(o, *scans, *up_given, coarse_search, po, poses, out, line);
    if (!chain.ok()) return ReportError(chain.error());
    chain_spacing = *chain;
  }
  if (!pairwise) {
    auto g = SolveGlobal(o, *scans, poses,
                         GlobalOptionsFrom(o, have_initial, chain_spacing, *scans), line);
    if (!g.ok()) return ReportError(g.error());
    poses = g->poses;
    AssessGlobal(o, *scans, *g, out);
  }
  return FinishRegister(o, poses, out);
}

// ---------------------------------------------------------------- colorize
struct ColorizeOpts {
  std::vector<std::string> inputs;
  std::string output;
  std::vector<std::string> photos, intrinsics, picks, poses, pose_out;
  std::string calibrate, board = "9x6";
  double square = 0.025;
  bool undistort = false, json = false;
  std::string unseen = "intensity";
  double reject = 50, depth_tolerance = 0.01, splat_scale = 0.75, ransac_px = 3, max_rms = 2;
};

int RunCalibrate(ColorizeOpts& o) {
  reg::CheckerboardOptions co;
  if (std::sscanf(o.board.c_str(), "%dx%d", &co.inner_cols, &co.inner_rows) != 2)
    return Report("colorize: --board must look like 9x6 (inner corners)");
  co.square = o.square;
  std::vector<image::Image> imgs;
  for (const auto& p : o.inputs) {
    auto r = image::ReadImage(p);
    if (!r.ok()) return ReportError(r.error());
    imgs.push_back(std::move(r).value());
  }
  auto rep = reg::CalibrateFromCheckerboards(imgs, co);
  if (!rep.ok()) return ReportError(rep.error());
  if (auto st = reg::WriteIntrinsics(o.calibrate, rep->intrinsics); !st.ok())
    return ReportError(st.error());
  const auto& k = rep->intrinsics;
  if (o.json) {
    nlohmann::json j = {{"views_used", rep->views_used},
                        {"rms_px", k.rms},
                        {"fx", k.fx},
                        {"fy", k.fy},
                        {"cx", k.cx},
                        {"cy", k.cy},
                        {"distortion", {k.k1, k.k2, k.p1, k.p2, k.k3}}};
    j["board_found"] = rep->board_found;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf(
        "calibrated from %zu of %zu photos: f = (%.2f, %.2f), c = (%.2f, %.2f), RMS %.3f px\n",
        rep->views_used, imgs.size(), k.fx, k.fy, k.cx, k.cy, k.rms);
  }
  return 0;
}

int RunColorize(ColorizeOpts& o) {
  if (!o.calibrate.empty()) return RunCalibrate(o);
  if (o.inputs.size() != 1) return Report("colorize: give exactly one point file (or --calibrate)");
  if (o.output.empty()) return Report("colorize: -o is required");
  const size_t np = o.photos.size();
  if (np == 0) return Report("colorize: give at least one --photo");
  if (!(o.intrinsics.size() == 1 || o.intrinsics.size() == np))
    return Report("colorize: give one --intrinsics for all photos or one per photo");
  if (o.picks.size() + o.poses.size() != np || (!o.picks.empty() && !o.poses.empty()))
    return Report("colorize: give one --picks file per photo, or one --pose file per photo");
  auto cr = io::ReadAll(o.inputs[0]);
  if (!cr.ok()) return ReportError(cr.error());
  io::PointChunk chunk = std::move(cr).value();
  std::vector<image::Image> images(np);
  std::vector<reg::Photo> photos(np);
  nlohmann::json js;
  for (size_t p = 0; p < np; ++p) {
    auto img = image::ReadImage(o.photos[p]);
    if (!img.ok()) return ReportError(img.error());
    auto k = reg::ReadIntrinsics(o.intrinsics.size() == 1 ? o.intrinsics[0] : o.intrinsics[p]);
    if (!k.ok()) return ReportError(k.error());
    if (k->width != img->width || k->height != img->height)
      return Report(o.photos[p] + ": photo size differs from its intrinsics");
    reg::Intrinsics use_k = *k;
    images[p] = std::move(img).value();
    nlohmann::json pj;
    pj["photo"] = o.photos[p];
    reg::CameraPose pose;
    if (!o.picks.empty()) {
      auto pairs = reg::ReadImagePairs(o.picks[p]);
      if (!pairs.ok()) return ReportError(pairs.error());
      reg::PnpOptions po;
      po.ransac_threshold_px = o.ransac_px;
      po.max_rms_px = o.max_rms;
      const reg::PnpResult r = reg::SolvePnp(pairs->point, pairs->pixel, *k, po);
      pj["pnp"] = {{"status", reg::ToString(r.status)},
                   {"message", r.message},
                   {"rms_px", r.rms_px},
                   {"inliers", r.inliers},
                   {"method", reg::ToString(r.method_used)}};
      if (r.status != reg::PnpStatus::kOk)
        return Report(o.picks[p] + ": pose " + reg::ToString(r.status) + ": " + r.message);
      pose = r.pose;
      if (p < o.pose_out.size())
        if (auto st = reg::WriteCameraPose(o.pose_out[p], pose); !st.ok())
          return ReportError(st.error());
    } else {
      auto pr = reg::ReadCameraPose(o.poses[p]);
      if (!pr.ok()) return ReportError(pr.error());
      pose = *pr;
    }
    if (o.undistort && k->has_distortion()) {
      reg::Intrinsics nk;
      auto und = reg::UndistortImage(images[p], *k, 0.0, nk);
      if (!und.ok()) return Report(o.photos[p] + ": " + und.error().message);
      images[p] = std::move(und).value();
      use_k = nk;
    }
    photos[p] = {BaseName(o.photos[p]), &images[p], use_k, pose};
    js["photos"].push_back(pj);
  }
  reg::ColorizeOptions co;
  co.blend.reject_threshold = o.reject;
  co.depth_tolerance = o.depth_tolerance;
  co.splat_scale = o.splat_scale;
  std::vector<Vec3d> normals;
  if (chunk.has(io::kNormal))
    for (const auto& n : chunk.normal) normals.push_back({n.x, n.y, n.z});
  core::ProgressLine line;
  auto res = reg::ColorizePoints(chunk.position, normals, photos, co, line.fn());
  line.Finish();
  if (!res.ok()) return Report(o.inputs[0] + ": " + res.error().message);
  // Points no photo saw keep the colour they came with; without one they get a grey from their
  // intensity (scaled by the file's largest intensity) with --unseen intensity, else black.
  const bool had_color = chunk.has(io::kColor);
  const bool grey = o.unseen == "intensity" && chunk.has(io::kIntensity);
  float imax = 0;
  if (grey)
    for (float v : chunk.intensity)
      if (std::isfinite(v)) imax = std::max(imax, v);
  chunk.attributes |= io::kColor;
  chunk.color.resize(chunk.size());
  size_t filled = 0;
  for (size_t i = 0; i < chunk.size(); ++i) {
    if (res->colored[i]) {
      chunk.color[i] = {uint16_t(res->rgb[3 * i] * 257), uint16_t(res->rgb[3 * i + 1] * 257),
                        uint16_t(res->rgb[3 * i + 2] * 257)};
    } else if (!had_color) {
      uint16_t g = 0;
      if (grey && imax > 0 && std::isfinite(chunk.intensity[i])) {
        g = uint16_t(std::clamp(double(chunk.intensity[i]) / double(imax), 0.0, 1.0) * 65535.0 +
                     0.5);
        ++filled;
      }
      chunk.color[i] = {g, g, g};
    }
  }
  if (auto st = WriteChunk(o.output, chunk); !st.ok()) return ReportError(st.error());
  if (o.json) {
    js["points"] = chunk.size();
    js["colored"] = res->colored_count;
    js["fallback"] = res->fallback_count;
    js["unseen"] = chunk.size() - res->colored_count;
    js["unseen_from_intensity"] = filled;
    js["seconds"] = res->seconds;
    for (size_t p = 0; p < np; ++p)
      js["photos"][p]["stats"] = {{"in_front", res->photos[p].in_front},
                                  {"in_image", res->photos[p].in_image},
                                  {"visible", res->photos[p].visible}};
    std::printf("%s\n", js.dump(2).c_str());
  } else {
    std::printf(
        "colorize: %zu of %zu points coloured from %zu photos (%zu by fallback) in %.2f s\n",
        res->colored_count, chunk.size(), np, res->fallback_count, res->seconds);
  }
  return 0;
}

}  // namespace

void RegisterRegistrationCommands(CLI::App& app, RunFn& run) {
  AddCommand<DenoiseOpts>(
      app, run, "denoise",
      "MLS projection (Levin, theta = exp(-d^2/h^2), h = 4a) with normals towards the scanner",
      [](CLI::App& s, DenoiseOpts& o) {
        s.add_option("input", o.input, "point file or .rtpi scan")->required();
        s.add_option("-o,--output", o.output,
                     "output (.rtpi keeps the scan structure; else normals are added)")
            ->required();
        s.add_option("--accuracy", o.accuracy, "scanner accuracy a in metres (h = 4a)")
            ->capture_default_str();
        s.add_option("--h", o.h, "Gaussian width h in metres (overrides --accuracy)");
        s.add_option("--support", o.support, "support radius in metres (default 3h)");
        s.add_option("--degree", o.degree, "polynomial degree 0, 1 or 2")->capture_default_str();
        s.add_option("--min-neighbors", o.min_neighbors, "fewer neighbours: point kept unsmoothed")
            ->capture_default_str();
        s.add_option("--threads", o.threads, "worker threads (0: all cores)");
        s.add_option("--viewpoint", o.viewpoint, "scanner origin x y z for normal orientation")
            ->expected(3);
        s.add_flag("--json", o.json, "print a JSON report");
      },
      RunDenoise);
  AddCommand<RegisterOpts>(
      app, run, "rtpi-register",
      "rigid registration: picks (Horn) or FPFH + RANSAC, ICP refinement, global pose graph",
      [](CLI::App& s, RegisterOpts& o) {
        s.add_option("scans", o.scans, "scans; the first is the fixed reference")->required();
        s.add_option("-o,--output", o.output,
                     "transforms file to write (docs/formats/transforms.md)")
            ->required();
        s.add_option("--picks", o.picks,
                     "picked pairs, moving scan first (docs/formats/correspondences.md)");
        s.add_option("--initial", o.initial, "start from the poses of this transforms file");
        s.add_flag("--no-icp", o.no_icp, "skip ICP refinement (pairwise mode)");
        s.add_option("--initial-error", o.initial_error,
                     "uncertainty of the --initial start (m): the first ICP distance (0: min(0.5 "
                     "m, extent / 4))");
        s.add_flag("--auto", o.auto_start,
                   "run the automatic (FPFH + RANSAC) coarse search even with --initial");
        s.add_flag("--no-auto", o.no_auto, "no automatic (FPFH + RANSAC) coarse alignment");
        s.add_flag("--point-to-plane", o.point_to_plane,
                   "point-to-plane ICP (the only kind now; accepted for older scripts)");
        s.add_option("--origin", o.origins,
                     "scanner origin of a scan, NAME=X,Y,Z in its file's frame (repeat; .rtpi "
                     "scans carry theirs)");
        s.add_flag("--accept-doubtful", o.accept_doubtful,
                   "exit 0 even when a pair's verdict is doubtful");
        s.add_flag("--svd", o.svd, "also report the SVD (Umeyama) solution of the picks");
        s.add_flag("--global", o.global, "pose-graph alignment even for two scans");
        s.add_option("--max-distance", o.max_distance,
                     "first ICP correspondence distance (m; 0: from the start's uncertainty); "
                     "halves down to 3 point spacings")
            ->capture_default_str();
        s.add_option("--iterations", o.iterations, "ICP iterations per distance at most")
            ->capture_default_str();
        s.add_option("--voxel", o.voxel, "FPFH downsampling leaf (m; 0: from the point spacing)");
        s.add_flag("--levelled", o.levelled,
                   "scans share the vertical (levelled scanner): the automatic start searches "
                   "heading + translation only");
        s.add_option(
            "--max-tilt", o.max_tilt,
            "6-DOF automatic start: refuse results that tip --up by more degrees (0: off)");
        s.add_option("--up", o.up,
                     "the vertical of --levelled, x y z (default: found in the data, the "
                     "dominant normal near 0 0 1)")
            ->expected(3);
        s.add_option("--rounds", o.rounds, "global rounds (distance halves each round)")
            ->capture_default_str();
        s.add_option("--min-overlap", o.min_overlap, "pairs below this overlap are not edges")
            ->capture_default_str();
        s.add_flag("--json", o.json, "print a JSON report");
      },
      RunRegister);
  AddCommand<ColorizeOpts>(
      app, run, "colorize",
      "colours from photos: calibration, PnP extrinsics, visibility, median/cos-d blending",
      [](CLI::App& s, ColorizeOpts& o) {
        s.add_option("inputs", o.inputs, "point file (or checkerboard photos with --calibrate)")
            ->required();
        s.add_option("-o,--output", o.output, "coloured point file");
        s.add_option("--photo", o.photos, "photo (repeat for several)");
        s.add_option("--intrinsics", o.intrinsics, "intrinsics JSON (one, or one per photo)");
        s.add_option("--picks", o.picks, "2-D/3-D picks per photo (PnP)");
        s.add_option("--pose", o.poses, "camera pose JSON per photo (instead of picks)");
        s.add_option("--pose-out", o.pose_out, "write the PnP pose of each photo here");
        s.add_option("--unseen", o.unseen,
                     "points no photo sees and without an input colour: intensity (grey) or black")
            ->check(CLI::IsMember({"intensity", "black"}))
            ->capture_default_str();
        s.add_flag("--undistort", o.undistort, "undistort the photos first (new K, no distortion)");
        s.add_option("--reject", o.reject, "median rejection threshold d_T (0-255)")
            ->capture_default_str();
        s.add_option("--depth-tolerance", o.depth_tolerance,
                     "visibility tolerance, fraction of depth")
            ->capture_default_str();
        s.add_option("--splat-scale", o.splat_scale, "depth splat radius in point spacings")
            ->capture_default_str();
        s.add_option("--ransac-px", o.ransac_px, "PnP RANSAC threshold (px)")
            ->capture_default_str();
        s.add_option("--max-rms", o.max_rms, "PnP accept limit (px)")->capture_default_str();
        s.add_option("--calibrate", o.calibrate,
                     "calibrate from checkerboard photos, write intrinsics here");
        s.add_option("--board", o.board, "inner corners, e.g. 9x6")->capture_default_str();
        s.add_option("--square", o.square, "square size (m)")->capture_default_str();
        s.add_flag("--json", o.json, "print a JSON report");
      },
      RunColorize);
}

}  // namespace pw::prep
