// `pw-prep soi-build`, `soi-verify`, `soi-info`: the Sea of Images file (docs/tools/soi.md).
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "command.h"
#include "core/progress.h"
#include "soi/build.h"
#include "soi/soi_file.h"

namespace pw::prep {
namespace {

struct BuildOpts {
  std::string capture, out, priority = "length";
  int levels = 5, quality = 75, flat_quality = 75, residual_scale = 2;
  bool lossless = false, no_subsample = false, json = false, progress = false;
};

struct FileOpts {
  std::string soi;
  bool json = false, progress = false;
};

double Ratio(uint64_t a, uint64_t b) { return b ? double(a) / double(b) : 0.0; }

nlohmann::json BuildJson(const soi::BuildSummary& s, const std::string& out) {
  return {
      {"soi", out},
      {"input_views", s.input_views},
      {"distinct_viewpoints", s.distinct},
      {"nodes", s.nodes},
      {"depth", s.depth},
      {"i_frames", s.intra},
      {"p_frames", s.predicted},
      {"i_frame_bytes", s.intra_bytes},
      {"p_frame_bytes", s.predicted_bytes},
      {"file_bytes", s.file_bytes},
      {"flat_jpeg_bytes", s.flat_bytes},
      {"ratio_to_flat", Ratio(s.file_bytes, s.flat_bytes)},
      {"mean_psnr_db", s.soi_psnr},
      {"flat_mean_psnr_db", s.flat_psnr},
      {"seconds", {{"total", s.seconds}, {"tree", s.tree_seconds}, {"coding", s.coding_seconds}}}};
}

struct Info {
  uint64_t nodes = 0, leaves = 0, intra = 0, predicted = 0, reference = 0;
  uint64_t intra_bytes = 0, predicted_bytes = 0;
  int depth = 0;
};

Info Count(const soi::SoiIndex& idx) {
  Info i;
  i.nodes = idx.nodes.size();
  for (const auto& n : idx.nodes) {
    i.leaves += n.tree.leaf();
    i.depth = std::max(i.depth, n.tree.depth);
    if (n.tree.kind == soi::FrameKind::kIntra) {
      ++i.intra;
      i.intra_bytes += n.size;
    } else if (n.tree.kind == soi::FrameKind::kPredicted) {
      ++i.predicted;
      i.predicted_bytes += n.size;
    } else {
      ++i.reference;
    }
  }
  return i;
}

nlohmann::json InfoJson(const soi::SoiReader& r) {
  const auto& idx = r.index();
  const auto& h = idx.header;
  const Info i = Count(idx);
  return {{"soi", r.name()},
          {"version", h.version},
          {"camera",
           {{"model", soi::ModelName(h.camera.model)},
            {"width", h.camera.width},
            {"height", h.camera.height}}},
          {"coding",
           {{"lossless", h.coding.lossless},
            {"quality", h.coding.quality},
            {"residual_scale", h.coding.residual_scale},
            {"chroma_subsampling", h.coding.subsample},
            {"levels", h.levels},
            {"priority", h.priority == soi::Priority::kLength ? "length" : "energy"}}},
          {"input_views", h.input_views},
          {"distinct_viewpoints", i.leaves},
          {"nodes", i.nodes},
          {"depth", i.depth},
          {"i_frames", i.intra},
          {"p_frames", i.predicted},
          {"reference_nodes", i.reference},
          {"i_frame_bytes", i.intra_bytes},
          {"p_frame_bytes", i.predicted_bytes},
          {"proxy_triangles", idx.proxy_faces.size()},
          {"file_bytes", idx.file_bytes},
          {"flat_jpeg_quality", h.flat_quality},
          {"flat_jpeg_bytes", h.flat_bytes},
          {"ratio_to_flat", Ratio(idx.file_bytes, h.flat_bytes)},
          {"mean_psnr_db", h.soi_psnr},
          {"flat_mean_psnr_db", h.flat_psnr}};
}

}  // namespace

void RegisterSoiCommands(CLI::App& app, RunFn& run) {
  AddCommand<BuildOpts>(
      app, run, "soi-build",
      "Sea of Images: build the image tree of a capture and code it (I/P frames) into a SOI file",
      [](CLI::App& c, BuildOpts& o) {
        c.add_option("capture", o.capture, "Capture file (docs/formats/capture.md)")->required();
        c.add_option("-o,--output", o.out, "SOI file to write")->required();
        c.add_option("--priority", o.priority,
                     "Edge collapse order: shortest edge or lowest residual energy at 128x128")
            ->capture_default_str()
            ->check(CLI::IsMember({"length", "energy"}));
        c.add_option("--levels", o.levels, "I-frame spacing L in tree depth")
            ->capture_default_str()
            ->check(CLI::Range(1, 64));
        c.add_option("--quality", o.quality, "JPEG quality of I-frames and residuals")
            ->capture_default_str()
            ->check(CLI::Range(1, 100));
        c.add_option("--residual-scale", o.residual_scale,
                     "Lossy residuals are stored as r / scale + 128 (2 keeps -255..255, 1 clamps "
                     "to -128..127)")
            ->capture_default_str()
            ->check(CLI::IsMember({1, 2}));
        c.add_option("--flat-quality", o.flat_quality, "JPEG quality of the flat baseline")
            ->capture_default_str()
            ->check(CLI::Range(1, 100));
        c.add_flag("--lossless", o.lossless, "Lossless frames (deflate; 16-bit residuals)");
        c.add_flag("--no-subsample", o.no_subsample, "4:4:4 chroma instead of 4:2:0 (both sides)");
        c.add_flag("--json", o.json, "Print the summary as JSON");
        c.add_flag("--progress", o.progress,
                   "Draw the progress line even when stderr is not a terminal");
      },
      [](BuildOpts& o) {
        soi::BuildOptions b;
        b.priority = o.priority == "energy" ? soi::Priority::kEnergy : soi::Priority::kLength;
        b.levels = o.levels;
        b.coding.quality = o.quality;
        b.coding.lossless = o.lossless;
        b.coding.residual_scale = o.residual_scale;
        b.coding.subsample = !o.no_subsample;
        b.flat_quality = o.flat_quality;
        core::ProgressLine line(o.progress);
        b.progress = line.fn();
        auto r = soi::BuildSoi(o.capture, o.out, b);
        line.Finish();
        if (!r.ok()) return ReportError(r.error());
        if (o.json) {
          std::printf("%s\n", BuildJson(*r, o.out).dump(2).c_str());
        } else {
          std::printf(
              "soi-build: %s: %llu views (%llu distinct), %llu nodes, depth %d, %llu I + %llu P "
              "frames, %.2f MB (%.3fx the flat JPEG q%d %.2f MB), mean PSNR %.2f dB (flat %.2f), "
              "%.1f s\n",
              o.out.c_str(), (unsigned long long)r->input_views, (unsigned long long)r->distinct,
              (unsigned long long)r->nodes, r->depth, (unsigned long long)r->intra,
              (unsigned long long)r->predicted, double(r->file_bytes) / 1e6,
              Ratio(r->file_bytes, r->flat_bytes), o.flat_quality, double(r->flat_bytes) / 1e6,
              r->soi_psnr, r->flat_psnr, r->seconds);
        }
        return 0;
      });

  AddCommand<FileOpts>(
      app, run, "soi-verify", "Check every record of a SOI file (checksums, structure, decoding)",
      [](CLI::App& c, FileOpts& o) {
        c.add_option("soi", o.soi, "SOI file")->required();
        c.add_flag("--json", o.json, "Print the result as JSON");
        c.add_flag("--progress", o.progress,
                   "Draw the progress line even when stderr is not a terminal");
      },
      [](FileOpts& o) {
        auto r = soi::SoiReader::Open(o.soi);
        if (!r.ok()) return ReportError(r.error());
        const uint64_t coded = Count((*r)->index()).intra + Count((*r)->index()).predicted;
        core::ProgressLine line(o.progress);
        uint64_t done = 0;
        auto s = (*r)->DecodeAll([&](int, const soi::Pixels8&) {
          line({"verifying", ++done, coded, "frames"});
        });
        line.Finish();
        if (!s.ok()) return ReportError(s.error());
        if (o.json)
          std::printf("%s\n", nlohmann::json{{"soi", o.soi},
                                             {"ok", true},
                                             {"frames", done},
                                             {"nodes", (*r)->index().nodes.size()}}
                                  .dump(2)
                                  .c_str());
        else
          std::printf("soi-verify: %s: ok, %llu nodes, %llu frames decoded\n", o.soi.c_str(),
                      (unsigned long long)(*r)->index().nodes.size(), (unsigned long long)done);
        return 0;
      });

  AddCommand<FileOpts>(
      app, run, "soi-info", "Counts, bytes and the ratio to the flat JPEG baseline of a SOI file",
      [](CLI::App& c, FileOpts& o) {
        c.add_option("soi", o.soi, "SOI file")->required();
        c.add_flag("--json", o.json, "Print as JSON");
      },
      [](FileOpts& o) {
        auto r = soi::SoiReader::Open(o.soi);
        if (!r.ok()) return ReportError(r.error());
        const auto j = InfoJson(**r);
        if (o.json) {
          std::printf("%s\n", j.dump(2).c_str());
          return 0;
        }
        std::printf("%s: SOI version %u, %s %dx%d, %s coding (quality %d, L = %d)\n", o.soi.c_str(),
                    j["version"].get<unsigned>(), j["camera"]["model"].get<std::string>().c_str(),
                    j["camera"]["width"].get<int>(), j["camera"]["height"].get<int>(),
                    j["coding"]["lossless"].get<bool>() ? "lossless" : "lossy",
                    j["coding"]["quality"].get<int>(), j["coding"]["levels"].get<int>());
        std::printf(
            "  %llu views, %llu distinct, %llu nodes (depth %d): %llu I-frames (%.2f MB), "
            "%llu P-frames (%.2f MB), %llu reference nodes\n",
            (unsigned long long)j["input_views"].get<uint64_t>(),
            (unsigned long long)j["distinct_viewpoints"].get<uint64_t>(),
            (unsigned long long)j["nodes"].get<uint64_t>(), j["depth"].get<int>(),
            (unsigned long long)j["i_frames"].get<uint64_t>(),
            double(j["i_frame_bytes"].get<uint64_t>()) / 1e6,
            (unsigned long long)j["p_frames"].get<uint64_t>(),
            double(j["p_frame_bytes"].get<uint64_t>()) / 1e6,
            (unsigned long long)j["reference_nodes"].get<uint64_t>());
        std::printf(
            "  file %.2f MB = %.3fx the flat JPEG q%u (%.2f MB); mean PSNR %.2f dB (flat %.2f "
            "dB)\n",
            double(j["file_bytes"].get<uint64_t>()) / 1e6, j["ratio_to_flat"].get<double>(),
            j["flat_jpeg_quality"].get<unsigned>(),
            double(j["flat_jpeg_bytes"].get<uint64_t>()) / 1e6, j["mean_psnr_db"].get<double>(),
            j["flat_mean_psnr_db"].get<double>());
        return 0;
      });
}

}  // namespace pw::prep
