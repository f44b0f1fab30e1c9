// End-to-end acquisition test (docs/pipeline.md): the real pw-prep runs
// simulate -> bias-calibrate -> bias-correct -> denoise -> rtpi-register (from starts without the
// true poses) -> colorize -> oct-gen -> oct-verify on the office scene, and the result is checked
// against the simulation's ground truth. Every command and its output, and the measured numbers,
// go to <build>/tests/e2e/work/e2e.log (and stdout).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "acquisition/simulate.h"
#include "core/camera.h"
#include "io/reader.h"
#include "io/rtpi.h"
#include "io/writer.h"
#include "octree/model.h"
#include "registration/transforms_file.h"

namespace pw {
namespace {

namespace fs = std::filesystem;
using core::Vec3d;

constexpr double kPi = 3.14159265358979323846;
const std::array<std::string, 3> kStations = {"office-1", "office-2", "office-3"};

std::string PwPrep() {
  if (const char* e = std::getenv("PW_PREP")) return e;
  return std::string(PW_BINARY_DIR) + "/bin/pw-prep";
}

std::string Quote(const fs::path& p) {
  std::string s(1, '\'');  // appended, not "'" + s: GCC 12 -O3 warns falsely (-Wrestrict) there
  s += p.string();
  s += '\'';
  return s;
}

class Log {
 public:
  explicit Log(const fs::path& path) : out_(path) {}
  void Line(const std::string& s) {
    out_ << s << "\n";
    out_.flush();
    std::printf("%s\n", s.c_str());
    std::fflush(stdout);
  }
  void Raw(const std::string& s) {
    out_ << s;
    out_.flush();
  }

 private:
  std::ofstream out_;
};

// Runs a shell command in `dir`, stdout and stderr into the log; returns the exit status and
// fills `out` with stdout (the --json report).
int RunStep(Log& log, const fs::path& dir, const std::string& cmd, std::string* out = nullptr,
            double* seconds = nullptr) {
  const fs::path so = dir / "last.stdout", se = dir / "last.stderr";
  const std::string full = "cd " + Quote(dir) + " && " + cmd + " >" + Quote(so) + " 2>" + Quote(se);
  log.Line("$ " + cmd);
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = std::system(full.c_str());
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  auto slurp = [](const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  const std::string o = slurp(so), e = slurp(se);
  log.Raw(o);
  if (!e.empty()) log.Raw("[stderr] " + e);
  char buf[96];
  std::snprintf(buf, sizeof buf, "  -> exit %d, %.2f s wall", WEXITSTATUS(rc), s);
  log.Line(buf);
  if (out) *out = o;
  if (seconds) *seconds = s;
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

io::Pose PoseFromJson(const nlohmann::json& p) {
  io::Pose pose;
  const auto& q = p.at("quaternion_wxyz");
  const auto& t = p.at("position");
  pose.qw = q[0];
  pose.qx = q[1];
  pose.qy = q[2];
  pose.qz = q[3];
  pose.t = {t[0], t[1], t[2]};
  return pose;
}

core::Quat Q(const io::Pose& p) { return {p.qw, p.qx, p.qy, p.qz}; }

// a o b: first b, then a.
io::Pose Compose(const io::Pose& a, const io::Pose& b) {
  const core::Quat q = core::Normalized(core::Multiply(Q(a), Q(b)));
  io::Pose r;
  r.qw = q.w;
  r.qx = q.x;
  r.qy = q.y;
  r.qz = q.z;
  r.t = io::PoseApply(a, b.t);
  return r;
}

// Angle (degrees) of the rotation between two poses.
double AngleDeg(const io::Pose& a, const io::Pose& b) {
  const double d = std::abs(a.qw * b.qw + a.qx * b.qx + a.qy * b.qy + a.qz * b.qz);
  return 2.0 * std::acos(std::min(1.0, d)) * 180.0 / kPi;
}

std::string Fmt(const char* f, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c, d);
  return buf;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, size_t(p * double(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + long(k), v.end());
  return v[k];
}

// The true point of a sample: its ray (theta, phi) at the true range, through `pose`.
Vec3d TruePoint(io::RtpiSample s, const prep::sim::TruthSample& t, const io::Pose& pose) {
  s.r = t.r;
  return io::PoseApply(pose, io::RtpiToLocal(s));
}

io::PointChunk ReadOrDie(const fs::path& p) {
  auto r = io::ReadAll(p.string());
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  return r.ok() ? std::move(r).value() : io::PointChunk{};
}

bool WriteOrFail(const fs::path& p, const io::PointChunk& c) {
  io::WriterOptions wo;
  wo.attributes = c.attributes;
  auto w = io::CreatePointWriter(p.string(), wo);
  if (!w.ok()) return false;
  if (!(*w)->Write(c).ok()) return false;
  return (*w)->Close().ok();
}

TEST(E2E, OfficeAcquisitionToModel) {
  const std::string prep = PwPrep();
  ASSERT_TRUE(fs::exists(prep)) << "pw-prep not built at " << prep << " (set PW_PREP)";
  const fs::path src = PW_SOURCE_DIR;
  const fs::path work = fs::path(PW_BINARY_DIR) / "tests" / "e2e" / "work";
  fs::remove_all(work);
  fs::create_directories(work);
  Log log(work / "e2e.log");
  const std::string P = Quote(prep);
  std::string out;
  double secs = 0;
  nlohmann::json results;

  // The shipped office scene, with the angular step optionally coarsened (PW_E2E_STEP_DEG) to
  // keep the run short; meshes and textures are copied next to it (relative paths).
  const fs::path scenes = src / "config" / "scenes";
  fs::create_directories(work / "scene");
  fs::copy(scenes / "meshes", work / "scene" / "meshes", fs::copy_options::recursive);
  fs::copy(scenes / "textures", work / "scene" / "textures", fs::copy_options::recursive);
  std::string step = "1.5";  // the shipped 0.75 quadruples points and MLS time
  if (const char* e = std::getenv("PW_E2E_STEP_DEG")) step = e;
  {
    std::ifstream in(scenes / "office.toml");
    std::ofstream o(work / "scene" / "office.toml");
    std::string line;
    int replaced = 0;
    while (std::getline(in, line)) {
      if (line.rfind("h_step_deg = 0.75", 0) == 0) line = "h_step_deg = " + step, ++replaced;
      if (line.rfind("v_step_deg = 0.75", 0) == 0) line = "v_step_deg = " + step, ++replaced;
      o << line << "\n";
    }
    ASSERT_EQ(replaced, 6) << "office.toml no longer has three stations at 0.75 degrees";
  }
  log.Line("e2e: office scene with " + step + " degree steps");
  results["step_deg"] = step;

  // 1. Simulated acquisition: the office (scans, photos, truth) and the calibration board.
  ASSERT_EQ(RunStep(log, work, P + " simulate scene/office.toml -o office --threads 2 --json", &out,
                    &secs),
            0);
  results["seconds"]["simulate_office"] = secs;
  ASSERT_EQ(RunStep(log, work,
                    P + " simulate " + Quote(scenes / "calibration-board.toml") +
                        " -o board --no-photos --threads 2 --json",
                    &out, &secs),
            0);
  results["seconds"]["simulate_board"] = secs;
  nlohmann::json gt;
  {
    std::ifstream in(work / "office" / "ground-truth.json");
    gt = nlohmann::json::parse(in);
  }
  ASSERT_EQ(gt.at("stations").size(), 3u);

  // 2. Bias table from the board, applied to every station.
  ASSERT_EQ(
      RunStep(log, work, P + " bias-calibrate board/board-scan.rtpi -o board/bias.table --json",
              &out, &secs),
      0);
  results["seconds"]["bias_calibrate"] = secs;
  results["bias_calibrate"] = nlohmann::json::parse(out);
  // 3. Starts without the true poses: office-1 keeps its pose (it defines the world frame, as the
  // reference scan of a survey does); office-2 and office-3 lose theirs (identity: their points
  // stay in their scanner frames, metres and tens of degrees away).
  fs::create_directories(work / "reg");
  std::array<io::Pose, 3> file_pose;
  std::array<std::vector<std::vector<prep::sim::TruthSample>>, 3> truth;
  std::array<io::RtpiScan, 3> raw, corrected;
  double t_correct = 0, t_denoise = 0;
  for (size_t k = 0; k < 3; ++k) {
    const std::string& s = kStations[k];
    ASSERT_EQ(RunStep(log, work,
                      P + " bias-correct office/" + s + ".rtpi -t board/bias.table -o " + s +
                          ".corrected.rtpi --json",
                      &out, &secs),
              0);
    t_correct += secs;
    auto t = prep::sim::ReadTruth((work / "office" / (s + ".truth")).string());
    ASSERT_TRUE(t.ok()) << t.error().message;
    truth[k] = std::move(t).value();
    auto r0 = io::ReadRtpi((work / "office" / (s + ".rtpi")).string());
    auto r1 = io::ReadRtpi((work / (s + ".corrected.rtpi")).string());
    ASSERT_TRUE(r0.ok() && r1.ok());
    raw[k] = std::move(r0).value();
    corrected[k] = std::move(r1).value();
    io::RtpiScan stripped = corrected[k];
    if (k > 0) stripped.pose = io::Pose{};
    file_pose[k] = stripped.pose;
    ASSERT_TRUE(io::WriteRtpi((work / "reg" / (s + ".rtpi")).string(), stripped).ok());
    // 4. MLS denoising (h = 4a with the scanner's 12.7 mm accuracy, the default); the normals
    // are oriented towards the scanner (the rtpi origin). Written as PLY with normals: an rtpi
    // output cannot hold points that MLS moved off their strip's azimuth.
    ASSERT_EQ(
        RunStep(log, work,
                P + " denoise reg/" + s + ".rtpi -o " + s + ".denoised.ply --threads 2 --json",
                &out, &secs),
        0);
    t_denoise += secs;
  }
  results["seconds"]["bias_correct"] = t_correct;
  results["seconds"]["denoise"] = t_denoise;

  // Position error against the truth after each step (what each step fixes), per station, in the
  // frame of the registration input (mixed pixels excluded: no surface to compare with).
  std::array<io::PointChunk, 3> denoised;
  for (size_t k = 0; k < 3; ++k) {
    denoised[k] = ReadOrDie(work / (kStations[k] + ".denoised.ply"));
    ASSERT_EQ(denoised[k].size(), corrected[k].point_count());
    for (const char* stage : {"raw", "corrected", "denoised"}) {
      double sum2 = 0, n = 0;
      size_t idx = 0;
      ASSERT_EQ(corrected[k].strips.size(), truth[k].size());
      for (size_t j = 0; j < truth[k].size(); ++j) {
        ASSERT_EQ(corrected[k].strips[j].samples.size(), truth[k][j].size());
        for (size_t i = 0; i < truth[k][j].size(); ++i, ++idx) {
          if (truth[k][j][i].flags & 1) continue;
          const Vec3d q =
              TruePoint(corrected[k].strips[j].samples[i], truth[k][j][i], file_pose[k]);
          Vec3d p;
          if (std::string(stage) == "raw")
            p = io::PoseApply(file_pose[k], io::RtpiToLocal(raw[k].strips[j].samples[i]));
          else if (std::string(stage) == "corrected")
            p = io::PoseApply(file_pose[k], io::RtpiToLocal(corrected[k].strips[j].samples[i]));
          else
            p = denoised[k].position[idx];
          sum2 += Dot(p - q, p - q);
          n += 1;
        }
      }
      const double rms = std::sqrt(sum2 / std::max(1.0, n));
      results["position_rms_mm"][kStations[k]][stage] = rms * 1e3;
      log.Line("e2e: " + kStations[k] + " " + stage +
               Fmt(": position RMS vs truth %.2f mm over %.0f samples (mixed pixels excluded)",
                   rms * 1e3, n));
    }
  }

  // The .rtpi output of denoise keeps the scan's structure: every sample keeps its ray (theta,
  // phi) and moves along it onto the MLS surface. It must remove noise as the PLY output does.
  {
    ASSERT_EQ(RunStep(log, work,
                      P + " denoise reg/office-1.rtpi -o office-1.denoised.rtpi --threads 2 --json",
                      &out, &secs),
              0);
    auto dr = io::ReadRtpi((work / "office-1.denoised.rtpi").string());
    ASSERT_TRUE(dr.ok()) << dr.error().message;
    ASSERT_EQ(dr->strips.size(), corrected[0].strips.size());
    double sum2 = 0, n = 0;
    for (size_t j = 0; j < truth[0].size(); ++j) {
      ASSERT_EQ(dr->strips[j].samples.size(), truth[0][j].size());
      for (size_t i = 0; i < truth[0][j].size(); ++i) {
        const io::RtpiSample& c = corrected[0].strips[j].samples[i];
        const io::RtpiSample& d = dr->strips[j].samples[i];
        ASSERT_EQ(d.theta, c.theta);
        ASSERT_EQ(d.phi, c.phi);
        if (truth[0][j][i].flags & 1) continue;
        const Vec3d e = io::PoseApply(dr->pose, io::RtpiToLocal(d)) -
                        TruePoint(c, truth[0][j][i], file_pose[0]);
        sum2 += Dot(e, e);
        n += 1;
      }
    }
    const double rms = std::sqrt(sum2 / std::max(1.0, n));
    const double before = results["position_rms_mm"]["office-1"]["corrected"].get<double>() * 1e-3;
    results["position_rms_mm"]["office-1"]["denoised_rtpi_along_ray"] = rms * 1e3;
    log.Line(Fmt("e2e: office-1 denoised to .rtpi (along the rays): position RMS vs truth %.2f mm",
                 rms * 1e3));
    EXPECT_LT(rms, 0.9 * before);
  }

  // 5. Registration without any start: office-2 and office-3 are in their scanner frames
  // (identity poses), and rtpi-register finds them from FPFH features alone. The scanner is
  // levelled (the DeltaSphere stands on a levelled tripod), so the automatic start searches the
  // heading and the translation only (--levelled); a 6-DOF search matches this nearly symmetric
  // box room upside down (docs/pipeline.md). The chain's ICP and the pose graph then solve the
  // three scans together, from 15 cm down (--max-distance 0.15, 4 rounds).
  ASSERT_EQ(
      RunStep(log, work,
              P + " rtpi-register office-1.denoised.ply office-2.denoised.ply office-3.denoised.ply"
                  " --levelled --max-distance 0.15 --rounds 4 -o office.transforms --json",
              &out, &secs),
      0);
  results["rtpi_register"] = nlohmann::json::parse(out);
  results["seconds"]["register"] = secs;
  auto tf = reg::ReadTransforms((work / "office.transforms").string());
  ASSERT_TRUE(tf.ok()) << tf.error().message;

  std::array<io::Pose, 3> est;
  double worst_t = 0, worst_r = 0;
  for (size_t k = 0; k < 3; ++k) {
    const reg::ScanTransform* st = tf->Find(kStations[k] + ".denoised.ply");
    ASSERT_NE(st, nullptr) << kStations[k];
    est[k] = Compose(st->pose, file_pose[k]);  // scanner frame -> registered world
    const io::Pose tru = PoseFromJson(gt["stations"][k].at("pose"));
    // Translation error at the scan's centroid (scanner frame), rotation angle.
    Vec3d c{0, 0, 0};
    double n = 0;
    for (const auto& strip : corrected[k].strips)
      for (const auto& smp : strip.samples) c = c + io::RtpiToLocal(smp), n += 1;
    c = c / n;
    const double et = Norm(io::PoseApply(est[k], c) - io::PoseApply(tru, c));
    const double er = AngleDeg(est[k], tru);
    worst_t = std::max(worst_t, et);
    worst_r = std::max(worst_r, er);
    results["registration"][kStations[k]] = {{"translation_at_centroid_mm", et * 1e3},
                                             {"rotation_deg", er}};
    log.Line("e2e: registration " + kStations[k] +
             Fmt(": %.3f mm at the scan centroid, %.4f degrees", et * 1e3, er));
    EXPECT_LT(et, 0.005) << kStations[k];
    EXPECT_LT(er, 0.1) << kStations[k];
  }

  // 5. Colour from the three simulated photos: intrinsics and camera poses from
  // ground-truth.json (no picked 2D-3D correspondences exist for the simulated photos).
  io::PointChunk merged;
  merged.attributes = io::kNormal;
  std::array<size_t, 3> first{};
  for (size_t k = 0; k < 3; ++k) {
    first[k] = merged.size();
    const io::Pose& t = tf->Find(kStations[k] + ".denoised.ply")->pose;  // file frame -> world
    const bool has_n = denoised[k].has(io::kNormal);
    for (size_t i = 0; i < denoised[k].size(); ++i) {
      merged.position.push_back(io::PoseApply(t, denoised[k].position[i]));
      Vec3d n{0, 0, 0};
      if (has_n)
        n = core::Rotate(
            Q(t), Vec3d{denoised[k].normal[i].x, denoised[k].normal[i].y, denoised[k].normal[i].z});
      merged.normal.push_back({float(n.x), float(n.y), float(n.z)});
    }
  }
  ASSERT_TRUE(WriteOrFail(work / "registered.ply", merged));
  std::string photo_args;
  for (const auto& cam : gt.at("cameras")) {
    const std::string name = cam.at("name");
    nlohmann::json k = {{"format", "pw-intrinsics"},
                        {"version", 1},
                        {"width", cam["width"]},
                        {"height", cam["height"]},
                        {"fx", cam["fx"]},
                        {"fy", cam["fy"]},
                        {"cx", cam["cx"]},
                        {"cy", cam["cy"]},
                        {"distortion", {cam["k1"], cam["k2"], 0.0, 0.0, cam["k3"]}},
                        {"rms_px", 0.0}};
    std::vector<double> r;
    for (const auto& row : cam.at("world_to_camera").at("R"))
      for (const auto& v : row) r.push_back(v);
    nlohmann::json pose = {{"format", "pw-camera-pose"},
                           {"version", 1},
                           {"R", r},
                           {"t", cam.at("world_to_camera").at("t")}};
    std::ofstream(work / (name + ".intrinsics.json")) << k.dump(2) << "\n";
    std::ofstream(work / (name + ".pose.json")) << pose.dump(2) << "\n";
    photo_args += " --photo office/" + std::string(cam.at("image_file")) + " --intrinsics " + name +
                  ".intrinsics.json --pose " + name + ".pose.json";
  }
  ASSERT_EQ(
      RunStep(log, work,
              P + " colorize registered.ply -o colored.ply --unseen black" + photo_args + " --json",
              &out, &secs),
      0);
  results["seconds"]["colorize"] = secs;
  const nlohmann::json cj = nlohmann::json::parse(out);
  const io::PointChunk colored = ReadOrDie(work / "colored.ply");
  ASSERT_EQ(colored.size(), merged.size());
  ASSERT_TRUE(colored.has(io::kColor));

  // Colour error against the true surface colour of each sample (0..255 per channel), over the
  // points the photos coloured (an uncoloured point stays black; no office surface is black).
  std::vector<double> err, err_clean;
  size_t coloured = 0;
  for (size_t k = 0; k < 3; ++k) {
    size_t idx = first[k];
    for (size_t j = 0; j < truth[k].size(); ++j)
      for (size_t i = 0; i < truth[k][j].size(); ++i, ++idx) {
        const io::Rgb16 c = colored.color[idx];
        if (c.r == 0 && c.g == 0 && c.b == 0) continue;
        ++coloured;
        const auto& t = truth[k][j][i].color;
        const double e = (std::abs(c.r / 257.0 - t.r) + std::abs(c.g / 257.0 - t.g) +
                          std::abs(c.b / 257.0 - t.b)) /
                         3.0;
        err.push_back(e);
        if (!(truth[k][j][i].flags & 1)) err_clean.push_back(e);
      }
  }
  ASSERT_FALSE(err.empty());
  double mean = 0;
  for (double e : err) mean += e;
  mean /= double(err.size());
  size_t within10 = size_t(std::count_if(err.begin(), err.end(), [](double e) { return e <= 10; }));
  const double med = Percentile(err, 0.5), p90 = Percentile(err, 0.9);
  const double med_clean = Percentile(err_clean, 0.5);
  results["colour"] = {{"points", merged.size()},
                       {"coloured", coloured},
                       {"colorize_report_coloured", cj["colored"]},
                       {"mean_abs_error", mean},
                       {"median_abs_error", med},
                       {"p90_abs_error", p90},
                       {"median_abs_error_without_mixed", med_clean},
                       {"fraction_within_10", double(within10) / double(err.size())}};
  log.Line("e2e: colour error vs truth (mean |d| over R,G,B, 0-255): " +
           Fmt("mean %.2f, median %.2f, 90%% %.2f, median without mixed pixels %.2f", mean, med,
               p90, med_clean) +
           Fmt("; %.1f%% within 10 levels; %.0f of %.0f points coloured",
               100.0 * double(within10) / double(err.size()), double(coloured),
               double(merged.size())));
  EXPECT_EQ(coloured, size_t(cj.at("colored").get<uint64_t>()));
  // Sanity bound: vignetting (strength 0.25) darkens the photos by up to a quarter towards the
  // corners, the only colour effect the office lists; so a correct pipeline leaves the median
  // sample within 0.25 x 255 / 2 = 32 levels, while a wrong pose or a visibility failure
  // (wall colour on furniture, checker cells swapped) gives errors of 50-150 levels.
  EXPECT_LT(med, 32.0);

  // The default for points no photo sees: a grey from their intensity (the denoised scans carry
  // the scanner's intensity), so nothing is left black that has an intensity.
  {
    ASSERT_EQ(
        RunStep(log, work,
                P + " colorize office-1.denoised.ply -o office-1.grey.ply" + photo_args + " --json",
                &out, &secs),
        0);
    const nlohmann::json gj = nlohmann::json::parse(out);
    const io::PointChunk grey = ReadOrDie(work / "office-1.grey.ply");
    ASSERT_TRUE(grey.has(io::kColor));
    const uint64_t unseen = gj.at("unseen");
    EXPECT_GT(unseen, 0u);
    EXPECT_EQ(gj.at("unseen_from_intensity").get<uint64_t>(), unseen);
    size_t black = 0;
    for (const auto& c : grey.color) black += c.r == 0 && c.g == 0 && c.b == 0;
    EXPECT_LT(double(black), 0.01 * double(grey.size()));
  }

  // 6. The model: one scan per station, in the registered frame, with the colours.
  std::string oct_inputs;
  uint64_t input_points = 0;
  for (size_t k = 0; k < 3; ++k) {
    io::PointChunk part;
    part.attributes = io::kColor;
    const size_t end = k + 1 < 3 ? first[k + 1] : colored.size();
    for (size_t i = first[k]; i < end; ++i) {
      part.position.push_back(colored.position[i]);
      part.color.push_back(colored.color[i]);
    }
    input_points += part.size();
    ASSERT_TRUE(WriteOrFail(work / (kStations[k] + ".colored.ply"), part));
    oct_inputs += " " + kStations[k] + ".colored.ply";
  }
  ASSERT_EQ(RunStep(log, work, P + " oct-gen" + oct_inputs + " -o office.model --threads 2 --json",
                    &out, &secs),
            0);
  results["seconds"]["oct_gen"] = secs;
  EXPECT_EQ(RunStep(log, work, P + " oct-verify office.model --json", &out, &secs), 0);
  results["seconds"]["oct_verify"] = secs;
  auto model = octree::Model::Open((work / "office.model").string());
  ASSERT_TRUE(model.ok()) << model.error().message;
  EXPECT_EQ(model->metadata().total_points, input_points);
  EXPECT_EQ(model->metadata().scans.size(), 3u);
  EXPECT_TRUE(model->metadata().attributes & io::kColor);
  results["model_points"] = model->metadata().total_points;
  results["input_points"] = input_points;
  log.Line(Fmt("e2e: model %.0f points (inputs %.0f), %.0f nodes",
               double(model->metadata().total_points), double(input_points),
               double(model->metadata().node_count)));
  std::ofstream(work / "e2e-results.json") << results.dump(2) << "\n";
  log.Line("e2e: results " + results.dump());
}

}  // namespace
}  // namespace pw
