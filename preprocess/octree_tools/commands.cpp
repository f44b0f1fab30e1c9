// oct-gen, oct-add, oct-verify: thin wrappers over pw::octree (docs/tools/pw-prep.md).
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.h"
#include "io/rtpi.h"
#include "octree/builder.h"
#include "octree/format.h"
#include "octree/model.h"
#include "octree/verify.h"
#include "planes/layer.h"
#include "registration/transforms_file.h"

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
  if (suffix == "K" || suffix == "k" || suffix == "KiB")
    mul = 1024.0;
  else if (suffix == "M" || suffix == "m" || suffix == "MiB")
    mul = 1024.0 * 1024;
  else if (suffix == "G" || suffix == "g" || suffix == "GiB")
    mul = 1024.0 * 1024 * 1024;
  else if (!suffix.empty())
    return 0;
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
  std::string transforms;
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
  std::string transforms;
};

struct RebalanceOpts {
  std::string model;
  std::string memory;
  int threads = 0;
  bool json = false;
  bool progress = false;
};

struct VerifyOpts {
  std::string model;
  bool json = false;
  bool progress = false;
};

nlohmann::json SummaryJson(const octree::BuildSummary& s) {
  return {{"input_points", s.input_points},
          {"total_points", s.total_points},
          {"nodes", s.nodes},
          {"leaves", s.leaves},
          {"depth", s.depth},
          {"nodes_written", s.nodes_written},
          {"bytes_written", s.bytes_written},
          {"spill_chunks", s.spill_chunks},
          {"respilled", s.respilled},
          {"growth_steps", s.growth_steps},
          {"compacted", s.compacted},
          {"generation", s.generation},
          {"removed_temp_dirs", s.removed_temp_dirs},
          {"seconds", s.seconds},
          {"points_per_second", s.seconds > 0 ? double(s.input_points) / s.seconds : 0.0}};
}

void PrintSummary(const char* what, const std::string& model, const octree::BuildSummary& s) {
  std::printf(
      "%s: %s: %llu points in (%llu now), %llu nodes (%llu leaves, depth %d), %llu nodes written, "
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

// One line on stderr (stdout may carry JSON) naming the temporary directories of killed builds
// that this run removed beside the model.
void ReportRemovedTempDirs(const char* what, const std::string& model,
                           const octree::BuildSummary& s) {
  if (s.removed_temp_dirs.empty()) return;
  std::string names;
  for (const auto& n : s.removed_temp_dirs) names += (names.empty() ? "" : ", ") + n;
  std::fprintf(stderr, "%s: %s: removed what killed builds left beside it: %s\n", what,
               model.c_str(), names.c_str());
}

// --transforms FILE (docs/formats/transforms.md): a reader that applies the scan's registered
// pose to the positions (and normals) of the reader it wraps. Header bounds are dropped (they
// describe the untransformed points), so the builder reads the input once for its bounds.
class PosedReader : public io::PointReader {
 public:
  PosedReader(std::unique_ptr<io::PointReader> inner, const io::Pose& pose)
      : inner_(std::move(inner)), pose_(pose), info_(inner_->info()) {
    info_.declared_bounds = core::Box3d{};
    for (auto& s : info_.scans) {
      io::Pose c;
      const double aw = pose.qw, ax = pose.qx, ay = pose.qy, az = pose.qz;
      const double bw = s.pose.qw, bx = s.pose.qx, by = s.pose.qy, bz = s.pose.qz;
      c.qw = aw * bw - ax * bx - ay * by - az * bz;
      c.qx = aw * bx + ax * bw + ay * bz - az * by;
      c.qy = aw * by - ax * bz + ay * bw + az * bx;
      c.qz = aw * bz + ax * by - ay * bx + az * bw;
      c.t = io::PoseApply(pose, s.pose.t);
      s.pose = c;
    }
  }
  const io::ScanInfo& info() const override { return info_; }
  core::Result<size_t> Read(io::PointChunk& out, size_t max_points) override {
    auto r = inner_->Read(out, max_points);
    if (!r.ok()) return r;
    for (auto& p : out.position) p = io::PoseApply(pose_, p);
    if (out.has(io::kNormal)) {
      const io::Pose rot{pose_.qw, pose_.qx, pose_.qy, pose_.qz, core::Vec3d{0, 0, 0}};
      for (auto& n : out.normal) {
        const core::Vec3d m = io::PoseApply(rot, core::Vec3d{n.x, n.y, n.z});
        n = {float(m.x), float(m.y), float(m.z)};
      }
    }
    return r;
  }
  uint64_t skipped() const override { return inner_->skipped(); }

 private:
  std::unique_ptr<io::PointReader> inner_;
  io::Pose pose_;
  io::ScanInfo info_;
};

std::string FileName(const std::string& path) {
  const size_t k = path.find_last_of('/');
  return k == std::string::npos ? path : path.substr(k + 1);
}

// The inputs as InputSpecs; with a transforms file every input must have exactly one entry
// (matched by file name without directories) and every entry an input.
core::Result<std::vector<octree::InputSpec>> MakeInputs(const std::vector<std::string>& paths,
                                                        const std::string& transforms) {
  std::vector<octree::InputSpec> in;
  if (transforms.empty()) {
    for (const auto& p : paths) in.push_back(octree::FileInput(p));
    return in;
  }
  PW_TRY_ASSIGN(reg::TransformsFile tf, reg::ReadTransforms(transforms));
  for (const auto& p : paths) {
    const reg::ScanTransform* t = tf.Find(FileName(p));
    if (!t) return core::Fail(transforms, ": no entry for input ", p, " (scan ", FileName(p), ")");
    octree::InputSpec spec = octree::FileInput(p);
    auto open = spec.open;
    const io::Pose pose = t->pose;
    spec.open = [open, pose]() -> core::Result<std::unique_ptr<io::PointReader>> {
      PW_TRY_ASSIGN(std::unique_ptr<io::PointReader> r, open());
      return std::unique_ptr<io::PointReader>(std::make_unique<PosedReader>(std::move(r), pose));
    };
    in.push_back(std::move(spec));
  }
  for (const auto& s : tf.scans) {
    bool used = false;
    for (const auto& p : paths) used = used || FileName(p) == s.name;
    if (!used) return core::Fail(transforms, ": entry for scan ", s.name, " matches no input");
  }
  return in;
}

}  // namespace

void RegisterOctreeCommands(CLI::App& app, RunFn& run) {
  AddCommand<GenOpts>(
      app, run, "oct-gen", "Build an octree model from scans (streaming, out of core)",
      [](CLI::App& c, GenOpts& o) {
        c.add_option("inputs", o.inputs,
                     "Scan files (PLY, PCD, LAS, PTS, XYZ, E57, rtpi) or models")
            ->required();
        c.add_option("-o,--output", o.output, "Model directory to create")->required();
        c.add_option("--capacity", o.capacity, "Points a node keeps before it splits")
            ->capture_default_str()
            ->check(CLI::Range(1u, 1u << 30));
        c.add_option("--resolution", o.resolution, "Position step in metres (exact to half of it)")
            ->capture_default_str()
            ->check(CLI::PositiveNumber);
        c.add_option(
            "--memory", o.memory,
            "Memory budget of the build, e.g. 512M or 2G (default: 1/4 of RAM, at most 1G; "
            "fewer workers when a worker's share would be too small for --capacity)");
        c.add_option("--threads", o.threads, "Worker threads (default: all cores)")
            ->check(CLI::NonNegativeNumber);
        c.add_option("--seed", o.seed, "Random seed of the sampling")->capture_default_str();
        c.add_flag("--no-trust-header", o.no_trust_header,
                   "Always read the inputs once for their bounds, even when headers declare them");
        c.add_option(
            "--tmp", o.tmp,
            "Directory for spill files (default: inside the output's temporary directory)");
        c.add_flag("--force", o.force, "Replace MODEL if it exists");
        c.add_flag("--json", o.json, "Print the summary as JSON");
        c.add_flag("--progress", o.progress,
                   "Draw the progress line even when stderr is not a terminal");
        c.add_option(
            "--transforms", o.transforms,
            "Apply each input's pose from this transforms file (docs/formats/transforms.md)");
      },
      [](GenOpts& o) {
        octree::BuildOptions b;
        b.capacity = o.capacity;
        b.resolution = o.resolution;
        if (!o.memory.empty() && !(b.memory = ParseSize(o.memory)))
          return ReportError(
              {"oct-gen: --memory: cannot read \"" + o.memory + "\" (use e.g. 512M or 2G)"});
        b.threads = o.threads;
        b.seed = o.seed;
        b.trust_header_bounds = !o.no_trust_header;
        b.overwrite = o.force;
        b.temp_dir = o.tmp;
        core::ProgressLine line(o.progress);
        b.progress = line.fn();
        auto inputs = MakeInputs(o.inputs, o.transforms);
        if (!inputs.ok()) return ReportError(inputs.error());
        std::vector<octree::InputSpec> in = std::move(inputs).value();
        auto r = octree::BuildModel(in, o.output, b);
        line.Finish();
        if (!r.ok()) return ReportError(r.error());
        ReportRemovedTempDirs("oct-gen", o.output, *r);
        if (o.json)
          std::printf("%s\n", SummaryJson(*r).dump(2).c_str());
        else
          PrintSummary("oct-gen", o.output, *r);
        return 0;
      });

  AddCommand<AddOpts>(
      app, run, "oct-add", "Add scans to a model (grows the root; atomic and crash-safe)",
      [](CLI::App& c, AddOpts& o) {
        c.add_option("model", o.model, "Model directory")->required();
        c.add_option("inputs", o.inputs, "Scan files or models to add")->required();
        c.add_option("--memory", o.memory,
                     "Memory budget, e.g. 512M or 2G (default: 1/4 of RAM, at most 1G)");
        c.add_option("--threads", o.threads, "Worker threads (default: all cores)")
            ->check(CLI::NonNegativeNumber);
        c.add_flag("--no-trust-header", o.no_trust_header,
                   "Always read the inputs once for their bounds");
        c.add_flag("--compact", o.compact, "Also rewrite all node data into one new pack file");
        c.add_flag("--json", o.json, "Print the summary as JSON");
        c.add_flag("--progress", o.progress,
                   "Draw the progress line even when stderr is not a terminal");
        c.add_option(
            "--transforms", o.transforms,
            "Apply each input's pose from this transforms file (docs/formats/transforms.md)");
      },
      [](AddOpts& o) {
        octree::BuildOptions b;
        if (!o.memory.empty() && !(b.memory = ParseSize(o.memory)))
          return ReportError(
              {"oct-add: --memory: cannot read \"" + o.memory + "\" (use e.g. 512M or 2G)"});
        b.threads = o.threads;
        b.trust_header_bounds = !o.no_trust_header;
        b.compact = o.compact;
        core::ProgressLine line(o.progress);
        b.progress = line.fn();
        auto inputs = MakeInputs(o.inputs, o.transforms);
        if (!inputs.ok()) return ReportError(inputs.error());
        std::vector<octree::InputSpec> in = std::move(inputs).value();
        auto r = octree::AddToModel(o.model, in, b);
        line.Finish();
        if (!r.ok()) return ReportError(r.error());
        ReportRemovedTempDirs("oct-add", o.model, *r);
        if (o.json)
          std::printf("%s\n", SummaryJson(*r).dump(2).c_str());
        else
          PrintSummary("oct-add", o.model, *r);
        return 0;
      });

  AddCommand<RebalanceOpts>(
      app, run, "oct-rebalance",
      "Rebuild every level of a model from its own points (fair coarse levels after many oct-adds)",
      [](CLI::App& c, RebalanceOpts& o) {
        c.add_option("model", o.model, "Model directory")->required();
        c.add_option("--memory", o.memory,
                     "Memory budget, e.g. 512M or 2G (default: 1/4 of RAM, at most 1G)");
        c.add_option("--threads", o.threads, "Worker threads (default: all cores)")
            ->check(CLI::NonNegativeNumber);
        c.add_flag("--json", o.json, "Print the summary as JSON");
        c.add_flag("--progress", o.progress,
                   "Draw the progress line even when stderr is not a terminal");
      },
      [](RebalanceOpts& o) {
        octree::BuildOptions b;
        if (!o.memory.empty() && !(b.memory = ParseSize(o.memory)))
          return ReportError(
              {"oct-rebalance: --memory: cannot read \"" + o.memory + "\" (use e.g. 512M or 2G)"});
        b.threads = o.threads;
        core::ProgressLine line(o.progress);
        b.progress = line.fn();
        auto r = octree::RebalanceModel(o.model, b);
        line.Finish();
        if (!r.ok()) return ReportError(r.error());
        ReportRemovedTempDirs("oct-rebalance", o.model, *r);
        if (o.json)
          std::printf("%s\n", SummaryJson(*r).dump(2).c_str());
        else
          PrintSummary("oct-rebalance", o.model, *r);
        return 0;
      });

  AddCommand<VerifyOpts>(
      app, run, "oct-verify", "Check a model: format, checksums, counts, containment, hierarchy",
      [](CLI::App& c, VerifyOpts& o) {
        c.add_option("model", o.model, "Model directory")->required();
        c.add_flag("--json", o.json, "Print the report as JSON");
        c.add_flag("--progress", o.progress,
                   "Draw the progress line even when stderr is not a terminal");
      },
      [](VerifyOpts& o) {
        core::ProgressLine line(o.progress);
        octree::VerifyReport rep = octree::VerifyModel(o.model, line.fn());
        line.Finish();
        // The hybrid layer beside the model (pw-prep planes), when there is one.
        planes::LayerReport hyb;
        if (auto m = octree::Model::Open(o.model); m.ok()) hyb = planes::InspectLayer(*m, true);
        for (const auto& p : hyb.problems) rep.problems.push_back(p);
        if (o.json) {
          nlohmann::json j = {{"model", o.model},
                              {"ok", rep.ok()},
                              {"problems", rep.problems},
                              {"leftovers", rep.leftovers},
                              {"nodes_checked", rep.nodes_checked},
                              {"points_checked", rep.points_checked},
                              {"generation", rep.generation}};
          if (hyb.present)
            j["hybrid"] = {{"ok", hyb.ok()},
                           {"stale", hyb.stale},
                           {"generation", hyb.generation},
                           {"model_generation", hyb.model_generation},
                           {"atlases", hyb.atlases}};
          std::printf("%s\n", j.dump(2).c_str());
        } else {
          for (const auto& p : rep.problems)
            std::fprintf(stderr, "pw-prep: %s: %s\n", o.model.c_str(), p.c_str());
          for (const auto& l : rep.leftovers)
            std::printf("oct-verify: %s: note: leftover of an interrupted update: %s\n",
                        o.model.c_str(), l.c_str());
          if (hyb.present && hyb.stale)
            std::printf(
                "oct-verify: %s: note: the hybrid layer was built from generation %llu (the model "
                "is at %llu): stale, rerun pw-prep planes\n",
                o.model.c_str(), (unsigned long long)hyb.model_generation,
                (unsigned long long)rep.generation);
          else if (hyb.present)
            std::printf("oct-verify: %s: hybrid layer generation %llu, %llu atlases checked\n",
                        o.model.c_str(), (unsigned long long)hyb.generation,
                        (unsigned long long)hyb.atlases);
          std::printf(
              "oct-verify: %s: %s: generation %llu, %llu nodes, %llu points checked, %zu "
              "problems\n",
              o.model.c_str(), rep.ok() ? "OK" : "FAILED", (unsigned long long)rep.generation,
              (unsigned long long)rep.nodes_checked, (unsigned long long)rep.points_checked,
              rep.problems.size());
        }
        return rep.ok() ? 0 : 1;
      });
}

}  // namespace pw::prep
