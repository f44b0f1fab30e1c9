// What accuracy costs in time in the acquisition pipeline, measured on
// the simulated office (config/scenes/office.toml) against the simulator's ground truth:
//   mls     MLS support radius (2h, 3h, 4h; h = 4a) x polynomial degree (0, 1, 2), and no MLS:
//           distance to the true surface (mixed pixels excluded) and points/s;
//   icp     PCL ICP of office-2 onto office-1 from a perturbed start (2 degrees, 5.4 cm), by
//           iteration cap and source subsample size, point-to-point and point-to-plane;
//   global  the multiview ICP of the three scans that rtpi-register runs, by sample size;
//   colour  every subset of the photos (true intrinsics and poses): colour error against
//           the true surface colour, coloured fraction.
// Every time is the median of --reps runs. The intensity bias effect of the office is left out:
// bias-correct removes it before denoise in the pipeline, so the rows measure the step alone.
// Writes DIR/acquisition.json (tests/bench/acquisition_report.py turns it into docs/).
#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <sys/utsname.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "acquisition/scene.h"
#include "acquisition/simulate.h"
#include "core/camera.h"
#include "io/rtpi.h"
#include "registration/colorize.h"
#include "registration/mls.h"
#include "registration/pcl_align.h"
#include "registration/register_scans.h"
#include "registration/rigid.h"

namespace pw {
namespace {

namespace sim = prep::sim;
using core::Vec3d;
using nlohmann::json;
constexpr double kPi = 3.14159265358979323846;

double CpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / double(v.size());
}

double Rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0 : std::sqrt(s / double(v.size()));
}

double LoadAverage() {
  std::ifstream in("/proc/loadavg");
  double l = 0;
  in >> l;
  return l;
}

json Machine() {
  json m;
  std::string cpu = "unknown CPU";
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 1);
      cpu.erase(0, cpu.find_first_not_of(" \t"));
      break;
    }
  m["cpu"] = cpu;
  m["cores"] = std::thread::hardware_concurrency();
  std::ifstream mi("/proc/meminfo");
  for (std::string line; std::getline(mi, line);)
    if (line.rfind("MemTotal:", 0) == 0) {
      std::istringstream ss(line.substr(9));
      double kb = 0;
      ss >> kb;
      m["memory_gib"] = kb / (1024.0 * 1024.0);
    }
  utsname u{};
  if (uname(&u) == 0) m["kernel"] = std::string(u.sysname) + " " + u.release;
  return m;
}

std::string Now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S%z", std::localtime(&t));
  return buf;
}

// Runs `fn` `reps` times; wall and process CPU seconds of each run.
struct Timing {
  std::vector<double> wall, cpu;
  json Json() const {
    return {{"seconds", Median(wall)},
            {"cpu_seconds", Median(cpu)},
            {"seconds_runs", wall},
            {"cpu_seconds_runs", cpu}};
  }
};
template <typename F>
Timing Time(int reps, F&& fn) {
  Timing t;
  for (int r = 0; r < reps; ++r) {
    const double c0 = CpuSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    t.wall.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    t.cpu.push_back(CpuSeconds() - c0);
  }
  return t;
}

void Note(const std::string& s) {
  std::fprintf(stderr, "acquisition_bench: %s\n", s.c_str());
  std::fflush(stderr);
}

std::string Fmt(const char* f, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c, d);
  return buf;
}

reg::RigidPose ToRigid(const io::Pose& p) {
  reg::RigidPose r;
  r.R = Eigen::Quaterniond(p.qw, p.qx, p.qy, p.qz).normalized().toRotationMatrix();
  r.t = Eigen::Vector3d(p.t.x, p.t.y, p.t.z);
  return r;
}

// One station: measured points (world frame, true pose) with the truth of each sample.
struct StationData {
  std::string name;
  io::Pose pose;
  std::vector<Vec3d> points, truth;
  std::vector<uint16_t> object;
  std::vector<bool> mixed;
  std::vector<sim::Rgb8> color;
};

struct Errors {
  double surface_rms = 0, surface_median = 0, position_rms = 0;
  double curved_rms = 0;  // points on spheres and cylinders only
  size_t evaluated = 0, curved = 0;
};

// Distance of each non-mixed point to its true object's surface, and to its sample's true
// position.
Errors PositionErrors(const sim::Scene& scene, const std::vector<StationData>& st,
                      const std::vector<std::vector<Vec3d>>& pos) {
  std::vector<double> ds, dp, dc;
  for (size_t k = 0; k < st.size(); ++k)
    for (size_t i = 0; i < st[k].points.size(); ++i) {
      if (st[k].mixed[i]) continue;
      const sim::Object& obj = scene.objects[st[k].object[i]];
      ds.push_back(obj.shape->Distance(pos[k][i]));
      dp.push_back(core::Norm(pos[k][i] - st[k].truth[i]));
      if (obj.type == "sphere" || obj.type == "cylinder") dc.push_back(ds.back());
    }
  Errors e;
  e.surface_rms = Rms(ds);
  e.surface_median = Median(ds);
  e.position_rms = Rms(dp);
  e.curved_rms = Rms(dc);
  e.evaluated = ds.size();
  e.curved = dc.size();
  return e;
}

struct Args {
  std::string scene = std::string(PW_SOURCE_DIR) + "/config/scenes/office.toml";
  std::string out;
  double step = 1.5;
  int reps = 3, threads = 2;
  std::vector<double> mls_radii = {2, 3, 4};  // in units of h
  std::vector<int> mls_degrees = {0, 1, 2};
  std::vector<int> icp_iterations = {1, 2, 5, 10, 20, 50, 100};
  std::vector<size_t> icp_points = {1000, 3000, 10000, 0};  // 0: every point
  std::vector<size_t> global_points = {500, 1000, 2000, 4000, 8000, 16000};
  double icp_distance = 0.15;
};

int Run(const Args& a) {
  json out;
  out["machine"] = Machine();
  out["date"] = Now();
  out["load_start"] = LoadAverage();
  out["reps"] = a.reps;
  out["threads"] = a.threads;

  // ---- Simulation
  auto sc = sim::LoadScene(a.scene);
  if (!sc.ok()) return Note(sc.error().message), 1;
  sim::Scene scene = std::move(sc).value();
  for (auto& s : scene.stations) s.h_step_deg = s.v_step_deg = a.step;
  std::erase_if(scene.effects,
                [](const sim::Effect& e) { return e.type == sim::EffectType::kIntensityBias; });
  json effects = json::array();
  for (const auto& e : scene.effects) effects.push_back(sim::ToString(e.type));
  Note("simulating " + scene.name + Fmt(" at %.2f degree steps", a.step));
  sim::SimulateOptions so;
  so.threads = a.threads;
  auto sr = sim::Simulate(scene, so);
  if (!sr.ok()) return Note(sr.error().message), 1;
  const sim::SimulationResult& simr = *sr;
  if (simr.stations.size() < 2) return Note("the scene needs at least two stations"), 1;
  std::vector<StationData> st;
  size_t total = 0;
  for (const auto& s : simr.stations) {
    StationData d;
    d.name = s.scan.name;
    d.pose = s.scan.pose;
    for (size_t j = 0; j < s.scan.strips.size(); ++j)
      for (size_t i = 0; i < s.scan.strips[j].samples.size(); ++i) {
        const sim::TruthSample& t = s.truth[j][i];
        d.points.push_back(
            io::PoseApply(s.scan.pose, io::RtpiToLocal(s.scan.strips[j].samples[i])));
        d.truth.push_back(sim::TruePosition(s.scan.pose, t));
        d.object.push_back(t.object);
        d.mixed.push_back(t.flags & sim::kFlagMixed);
        d.color.push_back(t.color);
      }
    total += d.points.size();
    st.push_back(std::move(d));
  }
  {
    json j;
    j["name"] = scene.name;
    j["file"] = std::filesystem::path(a.scene).filename().string();
    j["step_deg"] = a.step;
    j["effects"] = effects;
    j["accuracy_m"] = scene.stations[0].accuracy;
    for (const auto& d : st)
      j["stations"].push_back({{"name", d.name}, {"points", d.points.size()}});
    j["points"] = total;
    j["photos"] = simr.photos.size();
    j["simulate_seconds"] = simr.scan_seconds + simr.photo_seconds;
    out["scene"] = j;
  }
  Note(Fmt("%.0f points in %.0f stations, %.0f photos", double(total), double(st.size()),
           double(simr.photos.size())));

  // ---- MLS: support radius x degree (and no MLS)
  const double h = 4 * scene.stations[0].accuracy;
  out["mls_h_m"] = h;
  std::vector<std::vector<Vec3d>> denoised(st.size()), normals(st.size());
  {
    std::vector<std::vector<Vec3d>> raw;
    for (const auto& d : st) raw.push_back(d.points);
    const Errors e = PositionErrors(scene, st, raw);
    out["mls"].push_back({{"method", "none"},
                          {"surface_rms_mm", e.surface_rms * 1e3},
                          {"surface_median_mm", e.surface_median * 1e3},
                          {"position_rms_mm", e.position_rms * 1e3},
                          {"evaluated", e.evaluated},
                          {"curved_rms_mm", e.curved_rms * 1e3},
                          {"curved_evaluated", e.curved},
                          {"points", total}});
    Note(Fmt("mls none: surface RMS %.2f mm", e.surface_rms * 1e3));
  }
  for (double f : a.mls_radii)
    for (int deg : a.mls_degrees) {
      reg::MlsOptions mo;
      mo.h = h;
      mo.support_radius = f * h;
      mo.degree = deg;
      mo.threads = a.threads;
      json row = {{"method", "mls"},
                  {"support_h", f},
                  {"support_m", f * h},
                  {"degree", deg},
                  {"points", total}};
      std::vector<std::vector<Vec3d>> pos(st.size()), nrm(st.size());
      std::string error;
      uint64_t count[5] = {0, 0, 0, 0, 0};
      double neighbours = 0;
      const Timing t = Time(a.reps, [&] {
        std::fill(std::begin(count), std::end(count), 0);
        neighbours = 0;
        for (size_t k = 0; k < st.size() && error.empty(); ++k) {
          auto r = reg::MlsProject(st[k].points, mo, {st[k].pose.t});
          if (!r.ok()) {
            error = r.error().message;
            break;
          }
          for (int c = 0; c < 5; ++c) count[c] += r->count[c];
          for (uint16_t n : r->neighbors) neighbours += n;
          pos[k] = std::move(r->position);
          nrm[k] = std::move(r->normal);
        }
      });
      if (!error.empty()) {
        row["error"] = error;
      } else {
        const Errors e = PositionErrors(scene, st, pos);
        row.update(t.Json());
        row["surface_rms_mm"] = e.surface_rms * 1e3;
        row["surface_median_mm"] = e.surface_median * 1e3;
        row["position_rms_mm"] = e.position_rms * 1e3;
        row["evaluated"] = e.evaluated;
        row["curved_rms_mm"] = e.curved_rms * 1e3;
        row["curved_evaluated"] = e.curved;
        row["points_per_s"] = double(total) / Median(t.wall);
        row["points_per_cpu_s"] = double(total) / Median(t.cpu);
        row["mean_neighbours"] = neighbours / double(total);
        row["status"] = {{"degree2", count[0]},
                         {"degree1", count[1]},
                         {"plane", count[2]},
                         {"unsmoothed", count[3]},
                         {"invalid", count[4]}};
        if (f == 3 && deg == 2) denoised = pos, normals = nrm;  // the pipeline's default
        Note(Fmt("mls %gh degree %.0f: surface RMS %.2f mm, %.0f points/s", f, deg,
                 e.surface_rms * 1e3, double(total) / Median(t.wall)) +
             Fmt(" (median of %.0f runs, load %.1f)", a.reps, LoadAverage()));
      }
      row["load"] = LoadAverage();
      out["mls"].push_back(row);
    }
  if (denoised[0].empty()) {
    Note("the default MLS (3h, degree 2) did not run; ICP and colour use the raw points");
    for (size_t k = 0; k < st.size(); ++k) denoised[k] = st[k].points;
    for (size_t k = 0; k < st.size(); ++k) normals[k].assign(st[k].points.size(), Vec3d{});
    out["icp_input"] = "raw";
  } else {
    out["icp_input"] = "mls 3h degree 2";
  }

  // ---- ICP: office-2 onto office-1 from the e2e test's perturbed start.
  std::vector<std::vector<Vec3d>> local(st.size());
  std::vector<reg::RigidPose> truth(st.size()), start(st.size());
  const std::vector<Vec3d> shift = {{0, 0, 0}, {0.03, -0.04, 0.02}, {-0.04, 0.03, -0.02}};
  const std::vector<Vec3d> axis = {{0, 0, 1}, {0.2, 0.1, 1}, {-0.1, 0.2, 1}};
  const std::vector<double> turn_deg = {0, 2.0, -2.0};
  for (size_t k = 0; k < st.size(); ++k) {
    for (const Vec3d& p : denoised[k]) local[k].push_back(io::PoseApplyInverse(st[k].pose, p));
    truth[k] = ToRigid(st[k].pose);
    start[k] = truth[k];
    if (k > 0) {
      const size_t m = (k - 1) % 2 + 1;
      const Vec3d ax = core::Normalized(axis[m]);
      start[k].R = Eigen::AngleAxisd(turn_deg[m] * kPi / 180, Eigen::Vector3d(ax.x, ax.y, ax.z))
                       .toRotationMatrix() *
                   truth[k].R;
      start[k].t += Eigen::Vector3d(shift[m].x, shift[m].y, shift[m].z);
    }
  }
  // Rotation (degrees) and translation at the moving scan's centroid (metres).
  auto pose_error = [&](size_t k, const reg::RigidPose& est, double& rot_deg, double& trans_m) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const Vec3d& p : local[k]) c += Eigen::Vector3d(p.x, p.y, p.z);
    c /= double(std::max<size_t>(1, local[k].size()));
    rot_deg = reg::RotationDistance(est.R, truth[k].R) * 180 / kPi;
    trans_m = (est.Apply(c) - truth[k].Apply(c)).norm();
  };
  {
    double r0 = 0, t0 = 0;
    pose_error(1, start[1], r0, t0);
    out["icp_start"] = {{"moving", st[1].name},
                        {"fixed", st[0].name},
                        {"rotation_deg", r0},
                        {"translation_mm", t0 * 1e3},
                        {"max_distance_m", a.icp_distance},
                        {"moving_points", local[1].size()},
                        {"fixed_points", denoised[0].size()}};
    Note(Fmt("icp start: %.3f degrees, %.1f mm", r0, t0 * 1e3));
  }
  for (int variant = 0; variant < 2; ++variant)
    for (size_t n : a.icp_points)
      for (int it : a.icp_iterations) {
        reg::IcpOptions icp;
        icp.max_iterations = it;
        icp.max_correspondence_distance = a.icp_distance;
        icp.point_to_plane = variant == 1;
        const std::vector<Vec3d> src = n > 0 ? reg::Subsample(local[1], n) : local[1];
        json row = {{"variant", variant ? "point-to-plane" : "point-to-point"},
                    {"iterations", it},
                    {"source_points", src.size()},
                    {"all_points", n == 0}};
        std::string error;
        reg::IcpResult res;
        const Timing t = Time(a.reps, [&] {
          auto r = reg::IcpAlign(src, denoised[0], reg::ToMatrix(start[1]), icp);
          if (r.ok())
            res = *r;
          else
            error = r.error().message;
        });
        if (!error.empty()) {
          row["error"] = error;
        } else {
          double re = 0, te = 0;
          pose_error(1, reg::FromMatrix(res.transform), re, te);
          row.update(t.Json());
          row["rotation_deg"] = re;
          row["translation_mm"] = te * 1e3;
          row["converged"] = res.converged;
          row["fitness"] = res.fitness;
          Note(std::string("icp ") + (variant ? "point-to-plane" : "point-to-point") +
               Fmt(" %.0f points, %.0f iterations: %.4f degrees, %.2f mm", double(src.size()), it,
                   re, te * 1e3) +
               Fmt(", %.3f s", Median(t.wall)));
        }
        row["load"] = LoadAverage();
        out["icp"].push_back(row);
      }

  // ---- Global multiview ICP of every scan (rtpi-register's path), by sample size.
  for (size_t n : a.global_points) {
    reg::GlobalOptions go;
    go.icp.max_correspondence_distance = a.icp_distance;
    go.rounds = 4;
    go.icp_source_points = n;
    json row = {{"source_points", n}, {"rounds_min", go.rounds}};
    std::string error;
    reg::GlobalReport rep;
    const Timing t = Time(a.reps, [&] {
      auto r = reg::RegisterGlobal(local, start, go);
      if (r.ok())
        rep = *r;
      else
        error = r.error().message;
    });
    if (!error.empty()) {
      row["error"] = error;
    } else {
      double worst_r = 0, worst_t = 0;
      for (size_t k = 1; k < st.size(); ++k) {
        double re = 0, te = 0;
        pose_error(k, rep.poses[k], re, te);
        row["scans"].push_back(
            {{"name", st[k].name}, {"rotation_deg", re}, {"translation_mm", te * 1e3}});
        worst_r = std::max(worst_r, re);
        worst_t = std::max(worst_t, te);
      }
      row.update(t.Json());
      row["rotation_deg"] = worst_r;
      row["translation_mm"] = worst_t * 1e3;
      row["rounds"] = rep.rounds;
      row["steps"] = rep.iterations;
      row["edges"] = rep.edges.size();
      Note(Fmt("global %.0f samples: worst %.4f degrees, %.2f mm, %.2f s", double(n), worst_r,
               worst_t * 1e3, Median(t.wall)));
    }
    row["load"] = LoadAverage();
    out["global"].push_back(row);
  }
  {
    json j = json::array();
    for (size_t k = 1; k < st.size(); ++k) {
      double re = 0, te = 0;
      pose_error(k, start[k], re, te);
      j.push_back({{"name", st[k].name}, {"rotation_deg", re}, {"translation_mm", te * 1e3}});
    }
    out["global_start"] = j;
  }

  // ---- Colour: every subset of the photos, true intrinsics and poses, onto the MLS points at
  // the true station poses (registration error left out), MLS normals.
  std::vector<Vec3d> cpts, cnrm;
  std::vector<const StationData*> owner;
  std::vector<size_t> index;
  for (size_t k = 0; k < st.size(); ++k)
    for (size_t i = 0; i < denoised[k].size(); ++i) {
      cpts.push_back(denoised[k][i]);
      cnrm.push_back(normals[k][i]);
      owner.push_back(&st[k]);
      index.push_back(i);
    }
  std::vector<reg::Photo> all;
  for (const auto& p : simr.photos) {
    const sim::Camera& c = p.camera;
    reg::Photo ph;
    ph.name = c.name;
    ph.image = &p.image;
    ph.intrinsics.width = c.width;
    ph.intrinsics.height = c.height;
    ph.intrinsics.fx = c.fx;
    ph.intrinsics.fy = c.fy;
    ph.intrinsics.cx = c.cx;
    ph.intrinsics.cy = c.cy;
    ph.intrinsics.k1 = c.k1;
    ph.intrinsics.k2 = c.k2;
    ph.intrinsics.k3 = c.k3;
    const core::Quat inv{c.orientation.w, -c.orientation.x, -c.orientation.y, -c.orientation.z};
    for (int col = 0; col < 3; ++col) {
      Vec3d e{0, 0, 0};
      e[col] = 1;
      const Vec3d r = core::Rotate(inv, e);
      ph.pose.R.col(col) = Eigen::Vector3d(r.x, r.y, r.z);
    }
    const Vec3d t = -core::Rotate(inv, c.position);
    ph.pose.t = Eigen::Vector3d(t.x, t.y, t.z);
    all.push_back(ph);
  }
  out["colour_points"] = cpts.size();
  {
    // The per-point part of every colouring run, whatever the number of photos.
    const reg::ColorizeOptions co;
    const Timing t = Time(a.reps, [&] { (void)reg::PointSpacing(cpts, co.spacing_k); });
    out["colour_spacing"] = t.Json();
  }
  const size_t np = std::min<size_t>(all.size(), 16);
  std::vector<unsigned> masks;
  for (unsigned m = 1; m < (1u << np); ++m) masks.push_back(m);
  std::stable_sort(masks.begin(), masks.end(),
                   [](unsigned x, unsigned y) { return std::popcount(x) < std::popcount(y); });
  // Per-point error of each photo alone (NaN where it colours nothing): on the points two or
  // more photos of a subset see, the blend is compared with the single photos there.
  const double kNan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::vector<double>> single(np);
  for (unsigned m : masks) {
    std::vector<reg::Photo> use;
    json names = json::array();
    for (size_t p = 0; p < np; ++p)
      if (m & (1u << p)) use.push_back(all[p]), names.push_back(all[p].name);
    reg::ColorizeOptions co;
    co.threads = a.threads;
    json row = {{"photos", use.size()}, {"names", names}};
    std::string error;
    reg::ColorizeResult res;
    const Timing t = Time(a.reps, [&] {
      auto r = reg::ColorizePoints(cpts, cnrm, use, co);
      if (r.ok())
        res = std::move(r).value();
      else
        error = r.error().message;
    });
    if (!error.empty()) {
      row["error"] = error;
    } else {
      std::vector<double> err, clean, per_point(cpts.size(), kNan);
      for (size_t i = 0; i < cpts.size(); ++i) {
        if (!res.colored[i]) continue;
        const sim::Rgb8 tc = owner[i]->color[index[i]];
        const double e =
            (std::abs(double(res.rgb[3 * i]) - tc.r) + std::abs(double(res.rgb[3 * i + 1]) - tc.g) +
             std::abs(double(res.rgb[3 * i + 2]) - tc.b)) /
            3.0;
        err.push_back(e);
        per_point[i] = e;
        if (!owner[i]->mixed[index[i]]) clean.push_back(e);
      }
      if (std::popcount(m) == 1) {
        single[size_t(std::countr_zero(m))] = per_point;
      } else {
        std::vector<double> blend, alone;
        for (size_t i = 0; i < cpts.size(); ++i) {
          double sum = 0;
          int seen = 0;
          for (size_t p = 0; p < np; ++p)
            if ((m & (1u << p)) && !single[p].empty() && !std::isnan(single[p][i]))
              sum += single[p][i], ++seen;
          if (seen < 2 || std::isnan(per_point[i])) continue;
          blend.push_back(per_point[i]);
          alone.push_back(sum / seen);
        }
        row["overlap_points"] = blend.size();
        row["overlap_median_error"] = Median(blend);
        row["overlap_median_error_single"] = Median(alone);
      }
      const size_t within10 =
          size_t(std::count_if(err.begin(), err.end(), [](double e) { return e <= 10; }));
      row.update(t.Json());
      row["coloured"] = res.colored_count;
      row["coloured_fraction"] = double(res.colored_count) / double(cpts.size());
      row["fallback"] = res.fallback_count;
      row["median_error"] = Median(err);
      row["mean_error"] = Mean(err);
      row["median_error_without_mixed"] = Median(clean);
      row["fraction_within_10"] = err.empty() ? 0.0 : double(within10) / double(err.size());
      std::string list;
      for (const auto& x : names) list += (list.empty() ? "" : "+") + x.get<std::string>();
      Note("colour " + list +
           Fmt(": %.1f%% coloured, median %.2f, mean %.2f levels, %.3f s",
               100.0 * double(res.colored_count) / double(cpts.size()), Median(err), Mean(err),
               Median(t.wall)));
    }
    row["load"] = LoadAverage();
    out["colour"].push_back(row);
  }

  out["load_end"] = LoadAverage();
  std::filesystem::create_directories(a.out);
  const std::string path = (std::filesystem::path(a.out) / "acquisition.json").string();
  std::ofstream(path) << out.dump(2) << "\n";
  Note("wrote " + path);
  return 0;
}

}  // namespace
}  // namespace pw

int main(int argc, char** argv) {
  pw::Args a;
  CLI::App app{
      "acquisition_bench: what accuracy costs in time (MLS, ICP, colour) on the simulated office"};
  app.add_option("--out", a.out, "directory for acquisition.json")->required();
  app.add_option("--scene", a.scene, "scene file")->capture_default_str();
  app.add_option("--step", a.step, "angular step of every station (degrees)")
      ->capture_default_str();
  app.add_option("--reps", a.reps, "runs per sweep point (the median is reported)")
      ->capture_default_str();
  app.add_option("--threads", a.threads, "worker threads")->capture_default_str();
  app.add_option("--mls-radii", a.mls_radii, "MLS support radii in units of h")->delimiter(',');
  app.add_option("--mls-degrees", a.mls_degrees, "MLS polynomial degrees")->delimiter(',');
  app.add_option("--icp-iterations", a.icp_iterations, "ICP iteration caps")->delimiter(',');
  app.add_option("--icp-points", a.icp_points, "ICP source subsample sizes (0: all)")
      ->delimiter(',');
  app.add_option("--global-points", a.global_points, "multiview ICP samples per scan")
      ->delimiter(',');
  app.add_option("--icp-distance", a.icp_distance, "ICP max correspondence distance (m)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (a.reps < 1) {
    std::fprintf(stderr, "acquisition_bench: --reps must be >= 1\n");
    return 2;
  }
  return pw::Run(a);
}
