// oct-gen, oct-add, oct-verify: thin wrappers over pw::octree (docs/tools/pw-prep.md).
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.h"
#include "octree/builder.h"
#include "octree/format.h"
#include "octree/verify.h"

namespace pw::prep {

namespace {

// "512M", "2G", "1500000000" -> bytes; 0 on a malformed value.
uint64_t ParseSize(const std::string& s) {
  if (s.empty()) return 0;
  size_t pos = 0;
  double v = 0;
  try {
    v = std::stod(s, &pos);
  } catch (...) {
    return 0;
  }
  std::string suffix = s.substr(pos);
  double mul = 1;
  if (suffix == "K" || suffix == "k" || suffix == "KiB") mul = 1024.0;
  else if (suffix == "M" || suffix == "m" || suffix == "MiB") mul = 1024.0 * 1024;
  else if (suffix == "G" || suffix == "g" || suffix == "GiB") mul = 1024.0 * 1024 * 1024;
  else if (!suffix.empty()) return 0;
  if (!(v > 0)) return 0;
  return static_cast<uint64_t>(v * mul);
}

struct GenOpts {
  std::vector<std::string> inputs;
  std::string output;
  uint32_t capacity = 10000;
  double resolution = 1e-4;
  std::string memory;
  int threads = 0;
  uint64_t seed = 0x70770a11ull;
  bool no_trust_header = false;
  bool force = false;
  bool json = false;
  bool progress = false;
  std::string tmp;
};

struct AddOpts {
  std::string model;
  std::vector<std::string> inputs;
  std::string memory;
  int threads = 0;
  bool no_trust_header = false;
  bool compact = false;
  bool json = false;
  bool progress = false;
};

struct VerifyOpts {
  std::string model;
  bool json = false;
  bool progress = false;
};

nlohmann::json SummaryJson(const octree::BuildSummary& s) {
  return {{"input_points", s.input_points}, {"total_points", s.total_points}, {"nodes", s.nodes},
          {"leaves", s.leaves},             {"depth", s.depth},               {"nodes_written", s.nodes_written},
          {"bytes_written", s.bytes_written}, {"spill_chunks", s.spill_chunks}, {"respilled", s.respilled},
          {"growth_steps", s.growth_steps}, {"compacted", s.compacted},       {"generation", s.generation},
          {"seconds", s.seconds},
          {"points_per_second", s.seconds > 0 ? double(s.input_points) / s.seconds : 0.0}};
}

void PrintSummary(const char* what, const std::string& model, const octree::BuildSummary& s) {
  std::printf("%s: %s: %llu points in (%llu now), %llu nodes (%llu leaves, depth %d), %llu nodes written, "
              "%.1f MB written, %.2f s, %.2f M points/s",
              what, model.c_str(), (unsigned long long)s.input_points, (unsigned long long)s.total_points,
              (unsigned long long)s.nodes, (unsigned long long)s.leaves, s.depth,
              (unsigned long long)s.nodes_written, double(s.bytes_written) / 1e6, s.seconds,
              s.seconds > 0 ? double(s.input_points) / s.seconds / 1e6 : 0.0);
  if (s.growth_steps) std::printf(", root grew %d times", s.growth_steps);
  if (s.compacted) std::printf(", compacted");
  if (s.dropped_attributes)
    std::printf(", dropped attributes the model does not store: %s",
                octree::AttributeNames(s.dropped_attributes).c_str());
  std::printf("\n");
}

}  // namespace

void RegisterOctreeCommands(CLI::App& app, RunFn& run) {
  AddCommand<GenOpts>(
      app, run, "oct-gen", "Build an octree model from scans (streaming, out of core)",
      [](CLI::App& c, GenOpts& o) {
        c.add_option("inputs", o.inputs, "Scan files (PLY, PCD, LAS, PTS, XYZ, E57, rtpi) or models")
            ->required();
        c.add_option("-o,--output", o.output, "Model directory to create")->required();
        c.add_option("--capacity", o.capacity, "Points a node keeps before it splits")
            ->capture_default_str()->check(CLI::Range(1u, 1u << 30));
        c.add_option("--resolution", o.resolution, "Position step in metres (exact to half of it)")
            ->capture_default_str()->check(CLI::PositiveNumber);
        c.add_option("--memory", o.memory, "Memory budget, e.g. 512M or 2G (default: 1/4 of RAM, at most 1G)");
        c.add_option("--threads", o.threads, "Worker threads (default: all cores)")->check(CLI::NonNegativeNumber);
        c.add_option("--seed", o.seed, "Random seed of the sampling")->capture_default_str();
        c.add_flag("--no-trust-header", o.no_trust_header,
                   "Always read the inputs once for their bounds, even when headers declare them");
        c.add_option("--tmp", o.tmp, "Directory for spill files (default: inside the output's temporary directory)");
        c.add_flag("--force", o.force, "Replace MODEL if it exists");
        c.add_flag("--json", o.json, "Print the summary as JSON");
        c.add_flag("--progress", o.progress, "Draw the progress line even when stderr is not a terminal");
      },
      [](GenOpts& o) {
        octree::BuildOptions b;
        b.capacity = o.capacity;
        b.resolution = o.resolution;
        if (!o.memory.empty() && !(b.memory = ParseSize(o.memory)))
          return ReportError({"oct-gen: --memory: cannot read \"" + o.memory + "\" (use e.g. 512M or 2G)"});
        b.threads = o.threads;
        b.seed = o.seed;
        b.trust_header_bounds = !o.no_trust_header;
        b.overwrite = o.force;
        b.temp_dir = o.tmp;
        core::ProgressLine line(o.progress);
        b.progress = line.fn();
        std::vector<octree::InputSpec> in;
        for (const auto& p : o.inputs) in.push_back(octree::FileInput(p));
        auto r = octree::BuildModel(in, o.output, b);
        line.Finish();
        if (!r.ok()) return ReportError(r.error());
        if (o.json) std::printf("%s\n", SummaryJson(*r).dump(2).c_str());
        else PrintSummary("oct-gen", o.output, *r);
        return 0;
      });

  AddCommand<AddOpts>(
      app, run, "oct-add", "Add scans to a model (grows the root; atomic and crash-safe)",
      [](CLI::App& c, AddOpts& o) {
        c.add_option("model", o.model, "Model directory")->required();
        c.add_option("inputs", o.inputs, "Scan files or models to add")->required();
        c.add_option("--memory", o.memory, "Memory budget, e.g. 512M or 2G (default: 1/4 of RAM, at most 1G)");
        c.add_option("--threads", o.threads, "Worker threads (default: all cores)")->check(CLI::NonNegativeNumber);
        c.add_flag("--no-trust-header", o.no_trust_header, "Always read the inputs once for their bounds");
        c.add_flag("--compact", o.compact, "Also rewrite all node data into one new pack file");
        c.add_flag("--json", o.json, "Print the summary as JSON");
        c.add_flag("--progress", o.progress, "Draw the progress line even when stderr is not a terminal");
      },
      [](AddOpts& o) {
        octree::BuildOptions b;
        if (!o.memory.empty() && !(b.memory = ParseSize(o.memory)))
          return ReportError({"oct-add: --memory: cannot read \"" + o.memory + "\" (use e.g. 512M or 2G)"});
        b.threads = o.threads;
        b.trust_header_bounds = !o.no_trust_header;
        b.compact = o.compact;
        core::ProgressLine line(o.progress);
        b.progress = line.fn();
        std::vector<octree::InputSpec> in;
        for (const auto& p : o.inputs) in.push_back(octree::FileInput(p));
        auto r = octree::AddToModel(o.model, in, b);
        line.Finish();
        if (!r.ok()) return ReportError(r.error());
        if (o.json) std::printf("%s\n", SummaryJson(*r).dump(2).c_str());
        else PrintSummary("oct-add", o.model, *r);
        return 0;
      });

  AddCommand<VerifyOpts>(
      app, run, "oct-verify", "Check a model: format, checksums, counts, containment, hierarchy",
      [](CLI::App& c, VerifyOpts& o) {
        c.add_option("model", o.model, "Model directory")->required();
        c.add_flag("--json", o.json, "Print the report as JSON");
        c.add_flag("--progress", o.progress, "Draw the progress line even when stderr is not a terminal");
      },
      [](VerifyOpts& o) {
        core::ProgressLine line(o.progress);
        octree::VerifyReport rep = octree::VerifyModel(o.model, line.fn());
        line.Finish();
        if (o.json) {
          nlohmann::json j = {{"model", o.model},           {"ok", rep.ok()},
                              {"problems", rep.problems},   {"leftovers", rep.leftovers},
                              {"nodes_checked", rep.nodes_checked}, {"points_checked", rep.points_checked},
                              {"generation", rep.generation}};
          std::printf("%s\n", j.dump(2).c_str());
        } else {
          for (const auto& p : rep.problems) std::fprintf(stderr, "pw-prep: %s: %s\n", o.model.c_str(), p.c_str());
          for (const auto& l : rep.leftovers)
            std::printf("oct-verify: %s: note: leftover of an interrupted update: %s\n", o.model.c_str(), l.c_str());
          std::printf("oct-verify: %s: %s: generation %llu, %llu nodes, %llu points checked, %zu problems\n",
                      o.model.c_str(), rep.ok() ? "OK" : "FAILED", (unsigned long long)rep.generation,
                      (unsigned long long)rep.nodes_checked, (unsigned long long)rep.points_checked,
                      rep.problems.size());
        }
        return rep.ok() ? 0 : 1;
      });
}

}  // namespace pw::prep
