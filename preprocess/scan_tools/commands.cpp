// info and convert: any scan file or model (docs/tools/pw-prep.md).
#include <cctype>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.h"
#include "core/progress.h"
#include "io/reader.h"
#include "io/writer.h"
#include "octree/format.h"
#include "octree/input.h"
#include "octree/model.h"
#include "planes/layer.h"

namespace pw::prep {

namespace {

struct InfoOpts {
  std::string path;
  bool json = false;
  bool header_only = false;
};

struct ConvertOpts {
  std::string input;
  std::string output;
  bool ascii = false;
  double las_scale = 1e-4;
  int max_level = -1;
  bool progress = false;
  bool json = false;
};

nlohmann::json BoxJson(const core::Box3d& b) {
  if (b.empty()) return nullptr;
  return {{"min", {b.min.x, b.min.y, b.min.z}}, {"max", {b.max.x, b.max.y, b.max.z}}};
}

std::string BoxText(const core::Box3d& b) {
  if (b.empty()) return "(empty)";
  char s[256];
  std::snprintf(s, sizeof s, "(%.6f, %.6f, %.6f) .. (%.6f, %.6f, %.6f)", b.min.x, b.min.y, b.min.z,
                b.max.x, b.max.y, b.max.z);
  return s;
}

bool IsLaz(const std::string& path) {
  if (path.size() < 4) return false;
  std::string ext = path.substr(path.size() - 4);
  for (auto& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return ext == ".laz";
}

// LAS/LAZ to LAZ: the point records are kept bit for bit (formats 0-3: compressor 2, 6-8:
// compressor 3), with the input's scale and offset.
int CopyLasRecords(const ConvertOpts& o) {
  core::ProgressLine line(o.progress);
  auto sum = io::CopyLasToLaz(o.input, o.output, [&](uint64_t done) {
    line({"converting", done, 0, "points"});
  });
  line.Finish();
  if (!sum.ok()) return ReportError(sum.error());
  if (o.json) {
    nlohmann::json j = {{"input", o.input},
                        {"output", o.output},
                        {"points", sum->points},
                        {"records", "copied"},
                        {"point_format", sum->point_format},
                        {"laz_compressor", sum->compressor},
                        {"vlrs_copied", sum->vlrs_copied}};
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  std::printf(
      "convert: %s -> %s: %llu points (point format %d records copied, LAZ compressor %d)\n",
      o.input.c_str(), o.output.c_str(), (unsigned long long)sum->points, sum->point_format,
      sum->compressor);
  return 0;
}

int ModelInfo(const InfoOpts& o) {
  auto model = octree::Model::Open(o.path);
  if (!model.ok()) return ReportError(model.error());
  const planes::LayerReport hyb = planes::InspectLayer(*model, false);  // MODEL/hybrid
  const octree::Metadata& m = model->metadata();
  struct Level {
    uint64_t nodes = 0, leaves = 0, points = 0, max_points = 0;
    double spacing = 0;
  };
  std::map<int, Level> levels;
  for (const auto& n : model->nodes()) {
    Level& l = levels[n.key.level];
    ++l.nodes;
    l.leaves += n.is_leaf();
    l.points += n.point_count;
    l.max_points = std::max<uint64_t>(l.max_points, n.point_count);
    l.spacing += n.spacing;
  }
  uint64_t pack_bytes = 0;
  for (const auto& p : m.packs) pack_bytes += p.bytes;
  if (o.json) {
    nlohmann::json lv = nlohmann::json::array();
    for (auto& [k, l] : levels)
      lv.push_back({{"level", k},
                    {"nodes", l.nodes},
                    {"leaves", l.leaves},
                    {"points", l.points},
                    {"max_points", l.max_points},
                    {"mean_spacing", l.spacing / double(l.nodes)}});
    nlohmann::json scans = nlohmann::json::array();
    for (const auto& s : m.scans) scans.push_back({{"name", s.name}, {"points", s.points}});
    nlohmann::json j = {{"path", o.path},
                        {"format", "model"},
                        {"version", m.version},
                        {"generation", m.generation},
                        {"points", m.total_points},
                        {"bounds", BoxJson(m.bounds)},
                        {"cube", BoxJson(m.cube)},
                        {"resolution", m.resolution},
                        {"origin", {m.origin.x, m.origin.y, m.origin.z}},
                        {"attributes", octree::AttributeNames(m.attributes)},
                        {"record_bytes", m.record_bytes},
                        {"node_capacity", m.node_capacity},
                        {"nodes", model->nodes().size()},
                        {"pack_files", m.packs.size()},
                        {"pack_bytes", pack_bytes},
                        {"garbage_bytes", m.garbage_bytes},
                        {"levels", lv},
                        {"scans", scans}};
    if (hyb.present) {
      nlohmann::json hl = nlohmann::json::array();
      for (const auto& l : hyb.levels)
        hl.push_back({{"level", l.level},
                      {"nodes", l.nodes},
                      {"simplified_points", l.simplified},
                      {"planes", l.quads},
                      {"quads", l.quads},
                      {"texels", l.texels},
                      {"remaining_points", l.remaining}});
      j["hybrid"] = {{"ok", hyb.ok()},
                     {"stale", hyb.stale},
                     {"generation", hyb.generation},
                     {"res", hyb.res},
                     {"atlases", hyb.atlases},
                     {"atlas_bytes", hyb.atlas_bytes},
                     {"layer_bytes", hyb.layer_bytes},
                     {"levels", hl},
                     {"problems", hyb.problems}};
    }
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%s: pointwall model v%d, generation %llu\n", o.path.c_str(), m.version,
              (unsigned long long)m.generation);
  std::printf("  points      %llu\n", (unsigned long long)m.total_points);
  std::printf("  bounds      %s\n", BoxText(m.bounds).c_str());
  std::printf("  cube        %s\n", BoxText(m.cube).c_str());
  std::printf("  resolution  %g m (origin %.6f, %.6f, %.6f)\n", m.resolution, m.origin.x,
              m.origin.y, m.origin.z);
  std::printf("  attributes  %s (%u bytes per point)\n",
              octree::AttributeNames(m.attributes).c_str(), m.record_bytes);
  std::printf("  nodes       %zu (capacity %u), %zu pack files, %llu bytes (%llu garbage)\n",
              model->nodes().size(), m.node_capacity, m.packs.size(),
              (unsigned long long)pack_bytes, (unsigned long long)m.garbage_bytes);
  std::printf("  scans       %zu\n", m.scans.size());
  for (const auto& s : m.scans)
    std::printf("    %s: %llu points\n", s.name.c_str(), (unsigned long long)s.points);
  std::printf("  level  nodes  leaves  points  max/node  mean spacing (m)\n");
  for (auto& [k, l] : levels)
    std::printf("  %5d %6llu %7llu %7llu %9llu  %.6g\n", k, (unsigned long long)l.nodes,
                (unsigned long long)l.leaves, (unsigned long long)l.points,
                (unsigned long long)l.max_points, l.spacing / double(l.nodes));
  if (hyb.present) {
    std::printf(
        "  hybrid      generation %llu, res %u, %llu atlases (%llu bytes), %llu bytes%s%s\n",
        (unsigned long long)hyb.generation, hyb.res, (unsigned long long)hyb.atlases,
        (unsigned long long)hyb.atlas_bytes, (unsigned long long)hyb.layer_bytes,
        hyb.stale ? ", STALE (built from another model generation)" : "",
        hyb.ok() ? "" : ", DAMAGED");
    for (const auto& p : hyb.problems) std::printf("    %s\n", p.c_str());
    std::printf("  level  nodes  simplified  planes  quads  texels  remaining\n");
    for (const auto& l : hyb.levels)
      std::printf("  %5d %6llu %11llu %7llu %6llu %7llu %10llu\n", l.level,
                  (unsigned long long)l.nodes, (unsigned long long)l.simplified,
                  (unsigned long long)l.quads, (unsigned long long)l.quads,
                  (unsigned long long)l.texels, (unsigned long long)l.remaining);
  }
  return 0;
}

int ScanFileInfo(const InfoOpts& o) {
  auto reader = io::OpenPointReader(o.path);
  if (!reader.ok()) return ReportError(reader.error());
  const io::ScanInfo& info = (*reader)->info();
  core::Box3d bounds;
  uint64_t count = 0;
  if (!o.header_only) {
    io::PointChunk c;
    for (;;) {
      auto got = (*reader)->Read(c, 1 << 18);
      if (!got.ok()) return ReportError(got.error());
      if (*got == 0) break;
      for (const auto& p : c.position) bounds.extend(p);
      count += *got;
    }
  }
  if (o.json) {
    nlohmann::json scans = nlohmann::json::array();
    for (const auto& s : info.scans) scans.push_back({{"name", s.name}, {"points", s.points}});
    nlohmann::json j = {
        {"path", o.path},
        {"format", info.format},
        {"format_version", info.format_version},
        {"declared_points", info.count_known ? nlohmann::json(info.declared_points) : nullptr},
        {"declared_bounds", BoxJson(info.declared_bounds)},
        {"attributes", octree::AttributeNames(info.attributes)},
        {"scans", scans}};
    if (!o.header_only) {
      j["points"] = count;
      j["skipped"] = (*reader)->skipped();
      j["bounds"] = BoxJson(bounds);
    }
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%s: %s %s\n", o.path.c_str(), info.format.c_str(), info.format_version.c_str());
  if (info.count_known)
    std::printf("  declared    %llu points\n", (unsigned long long)info.declared_points);
  if (!info.declared_bounds.empty())
    std::printf("  header box  %s\n", BoxText(info.declared_bounds).c_str());
  if (!o.header_only) {
    std::printf("  points      %llu (%llu skipped)\n", (unsigned long long)count,
                (unsigned long long)(*reader)->skipped());
    std::printf("  bounds      %s\n", BoxText(bounds).c_str());
  }
  std::printf("  attributes  %s\n", octree::AttributeNames(info.attributes).c_str());
  for (const auto& s : info.scans)
    std::printf("  scan        %s: %llu points\n", s.name.c_str(), (unsigned long long)s.points);
  return 0;
}

}  // namespace

void RegisterScanCommands(CLI::App& app, RunFn& run) {
  AddCommand<InfoOpts>(
      app, run, "info", "Print point count, bounds, attributes (and per-level stats of a model)",
      [](CLI::App& c, InfoOpts& o) {
        c.add_option("path", o.path, "A scan file or a model directory")->required();
        c.add_flag("--json", o.json, "Print JSON");
        c.add_flag("--header-only", o.header_only,
                   "Scan files: print what the header says, without reading the points");
      },
      [](InfoOpts& o) { return octree::IsModelDir(o.path) ? ModelInfo(o) : ScanFileInfo(o); });

  AddCommand<ConvertOpts>(
      app, run, "convert", "Convert between point formats; a model is exported with all its points",
      [](CLI::App& c, ConvertOpts& o) {
        c.add_option("input", o.input, "A scan file or a model directory")->required();
        c.add_option("-o,--output", o.output,
                     "Output file: .ply, .las, .laz, .xyz, .rtpi (by extension); LAS/LAZ to .laz "
                     "keeps the point records (formats 0-3: LAZ compressor 2, 6-8: compressor 3)")
            ->required();
        c.add_flag("--ascii", o.ascii, "PLY: write ascii instead of binary");
        c.add_option("--las-scale", o.las_scale, "LAS: coordinate step in metres")
            ->capture_default_str()
            ->check(CLI::PositiveNumber);
        c.add_option("--max-level", o.max_level,
                     "Model input: export only the points of levels 0..L")
            ->check(CLI::Range(0, 255));
        c.add_flag("--progress", o.progress,
                   "Draw the progress line even when stderr is not a terminal");
        c.add_flag("--json", o.json, "Print a one-line JSON summary");
      },
      [](ConvertOpts& o) {
        if (o.max_level >= 0 && !octree::IsModelDir(o.input))
          return ReportError(
              {"convert: " + o.input + ": --max-level needs a model directory as input"});
        if (o.max_level < 0 && IsLaz(o.output) && !octree::IsModelDir(o.input) &&
            io::LasToLazProblem(o.input).empty())
          return CopyLasRecords(o);
        auto reader = o.max_level >= 0 ? octree::OpenModelReader(o.input, o.max_level)
                                       : octree::OpenAnyReader(o.input);
        if (!reader.ok()) return ReportError(reader.error());
        const io::ScanInfo& info = (*reader)->info();
        io::WriterOptions w;
        w.attributes = info.attributes;
        w.bounds = info.declared_bounds;
        w.las_scale = o.las_scale;
        w.ascii = o.ascii;
        auto writer = io::CreatePointWriter(o.output, w);
        if (!writer.ok()) return ReportError(writer.error());
        core::ProgressLine line(o.progress);
        io::PointChunk c;
        uint64_t done = 0;
        for (;;) {
          auto got = (*reader)->Read(c, 1 << 18);
          if (!got.ok()) return line.Finish(), ReportError(got.error());
          if (*got == 0) break;
          auto st = (*writer)->Write(c);
          if (!st.ok()) return line.Finish(), ReportError(st.error());
          done += *got;
          line({"converting", done, info.count_known ? info.declared_points : 0, "points"});
        }
        auto st = (*writer)->Close();
        line.Finish();
        if (!st.ok()) return ReportError(st.error());
        if (o.json) {
          nlohmann::json j = {{"input", o.input},
                              {"input_format", info.format},
                              {"output", o.output},
                              {"points", done},
                              {"skipped", (*reader)->skipped()},
                              {"attributes", octree::AttributeNames(info.attributes)},
                              {"warnings", info.warnings}};
          std::printf("%s\n", j.dump().c_str());
          return 0;
        }
        std::printf("convert: %s -> %s: %llu points\n", o.input.c_str(), o.output.c_str(),
                    (unsigned long long)done);
        return 0;
      });
}

}  // namespace pw::prep
