// export-potree and export-copc: a model as a Potree 2.0 point cloud or a COPC 1.0 file
// (docs/tools/pw-prep.md, docs/interop.md).
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "command.h"
#include "core/progress.h"
#include "export/copc.h"
#include "export/potree.h"
#include "octree/model.h"

namespace pw::prep {

namespace {

struct PotreeOpts {
  std::string model;
  std::string output;
  std::string name;
  int step = exporter::kPotreeHierarchyStep;
  bool json = false;
  bool progress = false;
};

int RunExportPotree(const PotreeOpts& o) {
  auto model = octree::Model::Open(o.model);
  if (!model.ok()) return ReportError(model.error());
  core::ProgressLine line(o.progress);
  exporter::PotreeOptions opt;
  opt.name = o.name;
  opt.hierarchy_step = o.step;
  opt.progress = line.fn();
  auto sum = exporter::ExportPotree(*model, o.output, opt);
  line.Finish();
  if (!sum.ok()) return ReportError(sum.error());
  if (o.json) {
    nlohmann::json j = {{"model", o.model},
                        {"output", o.output},
                        {"format", "potree-2.0"},
                        {"encoding", "DEFAULT"},
                        {"points", sum->points},
                        {"nodes", sum->nodes},
                        {"depth", sum->depth},
                        {"hierarchy_chunks", sum->hierarchy_chunks},
                        {"point_bytes", sum->point_bytes},
                        {"octree_bytes", sum->octree_bytes},
                        {"hierarchy_bytes", sum->hierarchy_bytes},
                        {"attributes", sum->attributes}};
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  std::printf("export-potree: %s -> %s: %llu points, %llu nodes (depth %d), %llu bytes\n",
              o.model.c_str(), o.output.c_str(), (unsigned long long)sum->points,
              (unsigned long long)sum->nodes, sum->depth,
              (unsigned long long)(sum->octree_bytes + sum->hierarchy_bytes));
  return 0;
}

struct CopcOpts {
  std::string model;
  std::string output;
  bool json = false;
  bool progress = false;
};

int RunExportCopc(const CopcOpts& o) {
  auto model = octree::Model::Open(o.model);
  if (!model.ok()) return ReportError(model.error());
  core::ProgressLine line(o.progress);
  exporter::CopcExportOptions opt;
  opt.progress = line.fn();
  auto sum = exporter::ExportCopc(*model, o.output, opt);
  line.Finish();
  if (!sum.ok()) return ReportError(sum.error());
  if (o.json) {
    nlohmann::json j = {{"model", o.model},
                        {"output", o.output},
                        {"format", "copc-1.0"},
                        {"point_format", sum->point_format},
                        {"laz_compressor", 3},
                        {"points", sum->points},
                        {"nodes", sum->nodes},
                        {"depth", sum->depth},
                        {"hierarchy_bytes", sum->hierarchy_bytes},
                        {"bytes", sum->bytes}};
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  std::printf("export-copc: %s -> %s: %llu points, %llu nodes (depth %d), %llu bytes\n",
              o.model.c_str(), o.output.c_str(), (unsigned long long)sum->points,
              (unsigned long long)sum->nodes, sum->depth, (unsigned long long)sum->bytes);
  return 0;
}

}  // namespace

void RegisterExportCommands(CLI::App& app, RunFn& run) {
  AddCommand<PotreeOpts>(
      app, run, "export-potree",
      "Write a model as a Potree 2.0 point cloud (metadata.json, hierarchy.bin, octree.bin)",
      [](CLI::App& c, PotreeOpts& o) {
        c.add_option("model", o.model, "A model directory")->required();
        c.add_option("-o,--output", o.output, "Output directory (created when missing)")
            ->required();
        c.add_option("--name", o.name, "Name in metadata.json (default: the model's folder name)");
        c.add_option("--hierarchy-step", o.step, "Levels per hierarchy chunk")
            ->capture_default_str()
            ->check(CLI::Range(1, 16));
        c.add_flag("--json", o.json, "Print a one-line JSON summary");
        c.add_flag("--progress", o.progress,
                   "Draw the progress line even when stderr is not a terminal");
      },
      [](PotreeOpts& o) { return RunExportPotree(o); });
  AddCommand<CopcOpts>(
      app, run, "export-copc",
      "Write a model as a COPC 1.0 file (LAZ 1.4, one chunk per node, the COPC hierarchy)",
      [](CLI::App& c, CopcOpts& o) {
        c.add_option("model", o.model, "A model directory")->required();
        c.add_option("-o,--output", o.output, "Output file (.copc.laz)")->required();
        c.add_flag("--json", o.json, "Print a one-line JSON summary");
        c.add_flag("--progress", o.progress,
                   "Draw the progress line even when stderr is not a terminal");
      },
      [](CopcOpts& o) { return RunExportCopc(o); });
}

}  // namespace pw::prep
