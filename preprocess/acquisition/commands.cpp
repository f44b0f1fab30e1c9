// pw-prep acquisition commands: simulate, capture-refine, rtpi-histogram, rtpi-cut, rtpi-equalize,
// bias-calibrate, bias-correct. Thin: parse options, call the library, report.
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "acquisition/bias.h"
#include "acquisition/capture_refine.h"
#include "acquisition/intensity_tools.h"
#include "acquisition/omni_capture.h"
#include "acquisition/scene.h"
#include "acquisition/simulate.h"
#include "command.h"
#include "core/format.h"
#include "core/progress.h"
#include "image/image.h"
#include "io/rtpi.h"
#include "soi/capture.h"

namespace pw::prep {

namespace {

// "LO:HI" with 0 <= LO <= HI <= 255.
bool ParseRange(const std::string& s, int& lo, int& hi) {
  size_t c = s.find(':');
  if (c == std::string::npos) return false;
  auto a = std::from_chars(s.data(), s.data() + c, lo);
  auto b = std::from_chars(s.data() + c + 1, s.data() + s.size(), hi);
  return a.ec == std::errc() && a.ptr == s.data() + c && b.ec == std::errc() &&
         b.ptr == s.data() + s.size() && lo >= 0 && hi <= 255 && lo <= hi;
}

int Usage(const std::string& what) {
  std::fprintf(stderr, "pw-prep: %s\n", what.c_str());
  return 2;
}

core::Status WriteText(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  if (!f) return core::Fail(path, ": cannot open for writing");
  f.write(text.data(), std::streamsize(text.size()));
  f.close();
  if (!f) return core::Fail(path, ": write failed");
  return core::Ok();
}

std::string Quote(const std::string& s) { return nlohmann::json(s).dump(); }

struct SimulateOpts {
  std::string scene, out;
  int threads = 0;
  int size = 0;
  size_t max_views = 0;
  bool no_photos = false, json = false;
};

int RunSimulate(SimulateOpts& o) {
  auto scene = sim::LoadScene(o.scene);
  if (!scene.ok()) return ReportError(scene.error());
  if ((o.size > 0 || o.max_views > 0) && !scene->has_omni)
    return Usage("simulate: --size and --max-views need a scene with an [omni_capture] section");
  core::ProgressLine line;
  const bool classic = !scene->stations.empty() || !scene->cameras.empty() || !scene->has_omni;
  sim::SimulationResult r;
  if (classic) {
    sim::SimulateOptions so;
    so.threads = o.threads;
    so.photos = !o.no_photos;
    so.progress = line.fn();
    auto res = sim::Simulate(*scene, so);
    line.Finish();
    if (!res.ok()) return ReportError(res.error());
    r = std::move(res).value();
    auto st = sim::WriteSimulation(*scene, r, o.out);
    if (!st.ok()) return ReportError(st.error());
  }
  sim::CaptureStats cs;
  if (scene->has_omni) {
    sim::CaptureOptions co;
    co.threads = o.threads;
    co.max_views = o.max_views;
    co.size = o.size;
    co.progress = line.fn();
    auto res = sim::SimulateCapture(*scene, o.out, co);
    line.Finish();
    if (!res.ok()) return ReportError(res.error());
    cs = *res;
  }
  uint64_t pts = 0;
  for (const auto& s : r.stations) pts += s.scan.point_count();
  double rate = r.scan_seconds > 0 ? pts / r.scan_seconds : 0;
  if (o.json) {
    std::string capture = "null";
    if (scene->has_omni)
      capture = "{\"views\":" + std::to_string(cs.views) +
                ",\"model\":" + Quote(soi::ModelName(cs.camera.model)) +
                ",\"width\":" + std::to_string(cs.camera.width) +
                ",\"height\":" + std::to_string(cs.camera.height) +
                ",\"area_m2\":" + core::FormatNumber(cs.area_m2) +
                ",\"mean_nearest_m\":" + core::FormatNumber(cs.mean_nearest_m) +
                ",\"observations\":" + std::to_string(cs.observations) +
                ",\"proxy_triangles\":" + std::to_string(cs.proxy_triangles) +
                ",\"rays\":" + std::to_string(cs.rays) +
                ",\"threads\":" + std::to_string(cs.threads) +
                ",\"plan_seconds\":" + core::FormatNumber(cs.plan_seconds) +
                ",\"image_seconds\":" + core::FormatNumber(cs.image_seconds) +
                ",\"render_cpu_seconds\":" + core::FormatNumber(cs.render_cpu_seconds) +
                ",\"write_cpu_seconds\":" + core::FormatNumber(cs.write_cpu_seconds) +
                ",\"proxy_seconds\":" + core::FormatNumber(cs.proxy_seconds) +
                ",\"capture_file_seconds\":" + core::FormatNumber(cs.capture_file_seconds) + "}";
    std::printf(
        "{\"scene\":%s,\"out\":%s,\"stations\":%zu,\"points\":%llu,\"photos\":%zu,"
        "\"scan_seconds\":%s,\"photo_seconds\":%s,\"capture\":%s}\n",
        Quote(scene->name).c_str(), Quote(o.out).c_str(), r.stations.size(),
        static_cast<unsigned long long>(pts), r.photos.size(),
        core::FormatNumber(r.scan_seconds).c_str(), core::FormatNumber(r.photo_seconds).c_str(),
        capture.c_str());
  } else {
    if (classic)
      std::printf(
          "%s: %zu scans, %llu points (%.2f s, %.2f M points/s), %zu photos (%.2f s) -> %s\n",
          scene->name.c_str(), r.stations.size(), static_cast<unsigned long long>(pts),
          r.scan_seconds, rate / 1e6, r.photos.size(), r.photo_seconds, o.out.c_str());
    if (scene->has_omni)
      std::printf(
          "%s: %zu %s views %dx%d over %.2f m^2 (mean nearest view %.3f m), %llu fiducial "
          "observations, %zu proxy triangles; images %.2f s on %d threads (%.2f M rays per CPU "
          "second) -> "
          "%s/capture.json\n",
          scene->name.c_str(), cs.views, soi::ModelName(cs.camera.model), cs.camera.width,
          cs.camera.height, cs.area_m2, cs.mean_nearest_m,
          static_cast<unsigned long long>(cs.observations), cs.proxy_triangles, cs.image_seconds,
          cs.threads, cs.render_cpu_seconds > 0 ? cs.rays / cs.render_cpu_seconds / 1e6 : 0.0,
          o.out.c_str());
  }
  return 0;
}

struct HistogramOpts {
  std::vector<std::string> inputs;
  std::string csv, png;
  int rows = 32, width = 60;
  bool json = false, quiet = false, log_scale = false;
};

int RunHistogram(HistogramOpts& o) {
  Histogram h;
  for (const auto& in : o.inputs) {
    auto scan = io::ReadRtpi(in);
    if (!scan.ok()) return ReportError(scan.error());
    Accumulate(h, *scan);
  }
  if (!o.csv.empty()) {
    auto st = WriteText(o.csv, HistogramCsv(h));
    if (!st.ok()) return ReportError(st.error());
  }
  if (!o.png.empty()) {
    auto st = image::WritePng(o.png, PlotHistogram(h, 640, 360, o.log_scale));
    if (!st.ok()) return ReportError(st.error());
  }
  if (o.json) {
    std::printf("%s\n", HistogramJson(h).c_str());
  } else if (!o.quiet) {
    std::printf("%s", HistogramChart(h, o.rows, o.width).c_str());
    std::printf("%llu samples, intensity %d..%d, median %d, 1%%..99%%: %d..%d\n",
                static_cast<unsigned long long>(h.total()), h.min_bin(), h.max_bin(),
                h.percentile(0.5), h.percentile(0.01), h.percentile(0.99));
  }
  return 0;
}

struct CutOpts {
  std::string in, out, range;
  bool json = false;
};

int RunCut(CutOpts& o) {
  int lo = 0, hi = 255;
  if (!ParseRange(o.range, lo, hi))
    return Usage("rtpi-cut: --range '" + o.range + "': expected LO:HI with 0 <= LO <= HI <= 255");
  auto scan = io::ReadRtpi(o.in);
  if (!scan.ok()) return ReportError(scan.error());
  uint64_t before = scan->point_count();
  uint64_t removed = CutIntensity(*scan, lo, hi);
  auto st = io::WriteRtpi(o.out, *scan);
  if (!st.ok()) return ReportError(st.error());
  if (o.json)
    std::printf("{\"input\":%llu,\"kept\":%llu,\"removed\":%llu,\"lo\":%d,\"hi\":%d}\n",
                static_cast<unsigned long long>(before),
                static_cast<unsigned long long>(before - removed),
                static_cast<unsigned long long>(removed), lo, hi);
  else
    std::printf("%s: kept %llu of %llu samples with intensity %d..%d -> %s\n", o.in.c_str(),
                static_cast<unsigned long long>(before - removed),
                static_cast<unsigned long long>(before), lo, hi, o.out.c_str());
  return 0;
}

struct EqualizeOpts {
  std::string in, out, range = "0:255";
  bool json = false;
};

int RunEqualize(EqualizeOpts& o) {
  int lo = 0, hi = 255;
  if (!ParseRange(o.range, lo, hi))
    return Usage("rtpi-equalize: --to '" + o.range + "': expected LO:HI with 0 <= LO <= HI <= 255");
  auto scan = io::ReadRtpi(o.in);
  if (!scan.ok()) return ReportError(scan.error());
  Histogram h = ComputeHistogram(*scan);
  auto map = EqualizationMap(h, lo, hi);
  ApplyIntensityMap(*scan, map);
  auto st = io::WriteRtpi(o.out, *scan);
  if (!st.ok()) return ReportError(st.error());
  if (o.json) {
    std::string m = "[";
    for (int b = 0; b < kIntensityBins; ++b) m += (b ? "," : "") + std::to_string(map[b]);
    std::printf("{\"samples\":%llu,\"map\":%s]}\n", static_cast<unsigned long long>(h.total()),
                m.c_str());
  } else {
    std::printf("%s: equalized %llu samples to %d..%d -> %s\n", o.in.c_str(),
                static_cast<unsigned long long>(h.total()), lo, hi, o.out.c_str());
  }
  return 0;
}

struct CalibrateOpts {
  std::string in, out, background, range = "0:255";
  int min_samples = 20;
  double max_residual = 0.10;
  bool json = false;
};

int RunCalibrate(CalibrateOpts& o) {
  BiasCalibrateOptions bo;
  bo.min_samples = o.min_samples;
  bo.max_residual = o.max_residual;
  if (!ParseRange(o.range, bo.use_lo, bo.use_hi))
    return Usage("bias-calibrate: --range '" + o.range + "': expected LO:HI within 0..255");
  if (!o.background.empty() && !ParseRange(o.background, bo.background_lo, bo.background_hi))
    return Usage("bias-calibrate: --background '" + o.background +
                 "': expected LO:HI within 0..255");
  if (o.min_samples < 1) return Usage("bias-calibrate: --min-samples must be >= 1");
  if (!(o.max_residual > 0)) return Usage("bias-calibrate: --max-residual must be positive");
  auto scan = io::ReadRtpi(o.in);
  if (!scan.ok()) return ReportError(scan.error());
  if (scan->name.empty()) scan->name = o.in;
  auto t = CalibrateBias(*scan, bo);
  if (!t.ok()) return ReportError(t.error());
  auto st = WriteBiasTable(o.out, *t);
  if (!st.ok()) return ReportError(st.error());
  int measured = 0;
  double lo = 1e300, hi = -1e300;
  for (int b = 0; b < kIntensityBins; ++b) {
    if (t->source[b] == BinSource::kMeasured) ++measured;
    lo = std::min(lo, t->bias[b]);
    hi = std::max(hi, t->bias[b]);
  }
  if (o.json)
    std::printf(
        "{\"table\":%s,\"measured_bins\":%d,\"plane_rms\":%s,\"plane_points\":%llu,"
        "\"background\":[%d,%d],\"bias_min\":%s,\"bias_max\":%s}\n",
        Quote(o.out).c_str(), measured, core::FormatNumber(t->plane_rms).c_str(),
        static_cast<unsigned long long>(t->plane_points), t->background_lo, t->background_hi,
        core::FormatNumber(lo).c_str(), core::FormatNumber(hi).c_str());
  else
    std::printf(
        "%s: background %d..%d, plane of %llu points (rms %.2f mm), %d bins measured, "
        "bias %.2f..%.2f mm -> %s\n",
        o.in.c_str(), t->background_lo, t->background_hi,
        static_cast<unsigned long long>(t->plane_points), t->plane_rms * 1e3, measured, lo * 1e3,
        hi * 1e3, o.out.c_str());
  return 0;
}

struct CorrectOpts {
  std::string in, out, table;
  bool json = false;
};

int RunCorrect(CorrectOpts& o) {
  auto t = ReadBiasTable(o.table);
  if (!t.ok()) return ReportError(t.error());
  auto scan = io::ReadRtpi(o.in);
  if (!scan.ok()) return ReportError(scan.error());
  uint64_t n = ApplyBias(*scan, *t);
  auto st = io::WriteRtpi(o.out, *scan);
  if (!st.ok()) return ReportError(st.error());
  if (o.json)
    std::printf("{\"corrected\":%llu}\n", static_cast<unsigned long long>(n));
  else
    std::printf("%s: corrected %llu samples with %s -> %s\n", o.in.c_str(),
                static_cast<unsigned long long>(n), o.table.c_str(), o.out.c_str());
  return 0;
}

struct RefineOpts {
  std::string in, out;
  int min_observations = 2, max_iterations = 50;
  bool json = false;
};

// `relative` (resolved against the folder of `from_file`) as a path relative to the folder of
// `to_file`.
std::string Rebase(const std::string& from_file, const std::string& to_file,
                   const std::string& relative) {
  namespace fs = std::filesystem;
  if (relative.empty()) return relative;
  fs::path target = fs::absolute(soi::ResolvePath(from_file, relative)).lexically_normal();
  fs::path base = fs::absolute(fs::path(to_file)).parent_path().lexically_normal();
  return target.lexically_relative(base).generic_string();
}

int RunRefine(RefineOpts& o) {
  if (o.min_observations < 2) return Usage("capture-refine: --min-observations must be >= 2");
  if (o.max_iterations < 1) return Usage("capture-refine: --max-iterations must be >= 1");
  auto cap = soi::ReadCapture(o.in);
  if (!cap.ok()) return ReportError(cap.error());
  if (cap->fiducials.empty())
    return ReportError({o.in + ": the capture lists no fiducials: nothing to refine from"});
  sim::RefineOptions ro;
  ro.min_observations = o.min_observations;
  ro.max_iterations = o.max_iterations;
  sim::RefineReport rep = sim::RefineCapture(*cap, ro);
  for (auto& v : cap->views) v.image = Rebase(o.in, o.out, v.image);
  cap->proxy = Rebase(o.in, o.out, cap->proxy);
  auto st = soi::WriteCapture(o.out, *cap);
  if (!st.ok()) return ReportError(st.error());
  std::string unseen;
  for (int id : rep.unseen_fiducials) unseen += (unseen.empty() ? "" : ",") + std::to_string(id);
  if (o.json) {
    std::printf(
        "{\"views\":%zu,\"refined\":%zu,\"too_few_observations\":%zu,"
        "\"ill_conditioned\":%zu,\"unseen_fiducials\":[%s],\"unknown_fiducial_observations\":%d,"
        "\"unprojectable_observations\":%d,"
        "\"has_truth\":%s,\"position_rms_before_m\":%s,\"position_rms_after_m\":%s,"
        "\"heading_rms_before_deg\":%s,\"heading_rms_after_deg\":%s}\n",
        rep.views.size(), rep.refined, rep.too_few, rep.ill_conditioned, unseen.c_str(),
        rep.unknown_fiducial_observations, rep.unprojectable_observations,
        rep.has_truth ? "true" : "false", core::FormatNumber(rep.position_rms_before).c_str(),
        core::FormatNumber(rep.position_rms_after).c_str(),
        core::FormatNumber(rep.heading_rms_before_deg).c_str(),
        core::FormatNumber(rep.heading_rms_after_deg).c_str());
  } else {
    std::printf(
        "%s: refined %zu of %zu views (%zu with fewer than %d observations, %zu "
        "ill-conditioned) -> %s\n",
        o.in.c_str(), rep.refined, rep.views.size(), rep.too_few, o.min_observations,
        rep.ill_conditioned, o.out.c_str());
    if (!rep.unseen_fiducials.empty())
      std::printf("fiducials seen by no view: %s\n", unseen.c_str());
    if (rep.unknown_fiducial_observations)
      std::printf("%d observations name a fiducial the capture does not list (ignored)\n",
                  rep.unknown_fiducial_observations);
    if (rep.has_truth)
      std::printf(
          "pose error against the truth: position %.4f -> %.4f m RMS, heading %.4f -> "
          "%.4f deg RMS\n",
          rep.position_rms_before, rep.position_rms_after, rep.heading_rms_before_deg,
          rep.heading_rms_after_deg);
  }
  return 0;
}

}  // namespace

void RegisterAcquisitionCommands(CLI::App& app, RunFn& run) {
  AddCommand<RefineOpts>(
      app, run, "capture-refine",
      "Refine the view poses of a capture from its fiducial observations "
      "(docs/tools/capture-refine.md)",
      [](CLI::App& c, RefineOpts& o) {
        c.add_option("capture", o.in, "capture file (docs/formats/capture.md)")->required();
        c.add_option("-o,--out", o.out, "refined capture file to write")->required();
        c.add_option("--min-observations", o.min_observations,
                     "views with fewer fiducial observations keep their pose (default 2)");
        c.add_option("--max-iterations", o.max_iterations,
                     "Levenberg-Marquardt iterations per view (default 50)");
        c.add_flag("--json", o.json, "print a JSON summary");
      },
      RunRefine);
  AddCommand<SimulateOpts>(
      app, run, "simulate",
      "Simulate a scene: one rtpi scan per station, one PNG per camera, ground truth, and an "
      "omnidirectional capture folder for [omni_capture] (docs/tools/simulate.md)",
      [](CLI::App& c, SimulateOpts& o) {
        c.add_option("scene", o.scene, "scene file (TOML, docs/formats/scene.md)")->required();
        c.add_option("-o,--out", o.out, "output directory (created if missing)")->required();
        c.add_option("--threads", o.threads, "ray-casting threads (0: all cores)");
        c.add_flag("--no-photos", o.no_photos, "skip the camera renders");
        c.add_option("--size", o.size,
                     "omnidirectional capture: image width and height (default: the scene's)")
            ->check(CLI::Range(2, 16384));
        c.add_option("--max-views", o.max_views,
                     "omnidirectional capture: only the first N views of the path (0: all)");
        c.add_flag("--json", o.json, "print a JSON summary");
      },
      RunSimulate);
  AddCommand<HistogramOpts>(
      app, run, "rtpi-histogram",
      "Intensity histogram of rtpi scans: terminal chart, CSV, PNG plot, JSON",
      [](CLI::App& c, HistogramOpts& o) {
        c.add_option("scans", o.inputs, "rtpi scans (histograms are summed)")->required();
        c.add_option("--csv", o.csv, "write bin,intensity,count rows to this file");
        c.add_option("--png", o.png, "write a bar plot to this PNG file");
        c.add_flag("--log", o.log_scale, "logarithmic bar heights in the PNG plot");
        c.add_option("--rows", o.rows, "chart rows (bins grouped)")->check(CLI::Range(1, 256));
        c.add_option("--width", o.width, "chart bar width in characters")
            ->check(CLI::Range(1, 1000));
        c.add_flag("--json", o.json, "print counts and percentiles as JSON instead of the chart");
        c.add_flag("-q,--quiet", o.quiet, "no chart on stdout");
      },
      RunHistogram);
  AddCommand<CutOpts>(
      app, run, "rtpi-cut", "Keep only samples whose 8-bit intensity is in LO..HI (inclusive)",
      [](CLI::App& c, CutOpts& o) {
        c.add_option("scan", o.in, "input rtpi scan")->required();
        c.add_option("-o,--out", o.out, "output rtpi scan")->required();
        c.add_option("--range", o.range, "reliable intensity range LO:HI, e.g. 20:240")->required();
        c.add_flag("--json", o.json, "print counts as JSON");
      },
      RunCut);
  AddCommand<EqualizeOpts>(
      app, run, "rtpi-equalize", "Equalize the intensity histogram of an rtpi scan",
      [](CLI::App& c, EqualizeOpts& o) {
        c.add_option("scan", o.in, "input rtpi scan")->required();
        c.add_option("-o,--out", o.out, "output rtpi scan")->required();
        c.add_option("--to", o.range, "output intensity range LO:HI (default 0:255)");
        c.add_flag("--json", o.json, "print the 256-entry mapping as JSON");
      },
      RunEqualize);
  AddCommand<CalibrateOpts>(
      app, run, "bias-calibrate",
      "Build the per-intensity range-bias table from a scan of the calibration board",
      [](CLI::App& c, CalibrateOpts& o) {
        c.add_option("scan", o.in, "rtpi scan of the calibration board")->required();
        c.add_option("-o,--out", o.out, "bias table file to write (docs/formats/bias-table.md)")
            ->required();
        c.add_option("--min-samples", o.min_samples,
                     "bins with fewer samples are interpolated (default 20)");
        c.add_option("--background", o.background,
                     "intensity range LO:HI of the white surround (default: mode bin +- 2)");
        c.add_option("--range", o.range, "reliable intensity range LO:HI (the rtpi-cut range)");
        c.add_option("--max-residual", o.max_residual,
                     "ignore points farther than this from the board plane, metres (default 0.1)");
        c.add_flag("--json", o.json, "print a JSON summary");
      },
      RunCalibrate);
  AddCommand<CorrectOpts>(
      app, run, "bias-correct", "Correct the ranges of an rtpi scan: r' = r - H(i)",
      [](CLI::App& c, CorrectOpts& o) {
        c.add_option("scan", o.in, "input rtpi scan")->required();
        c.add_option("-t,--table", o.table, "bias table from bias-calibrate")->required();
        c.add_option("-o,--out", o.out, "output rtpi scan")->required();
        c.add_flag("--json", o.json, "print a JSON summary");
      },
      RunCorrect);
}

}  // namespace pw::prep
