// `pw-prep planes`: the hybrid quads + points layer of paper 001 (docs/tools/planes.md).
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "command.h"
#include "planes/encoding.h"
#include "planes/hybrid.h"

namespace pw::prep {

namespace {

struct PlanesOpts {
  std::string model;
  uint32_t res = 64;
  double phi = 8;
  int planes = 5;
  int candidates = 0;
  double failure_prob = 1e-6;
  uint64_t seed = 0x0001a7e5ull;
  bool json = false;
  bool progress = false;
};

nlohmann::json SummaryJson(const planes::HybridSummary& s) {
  nlohmann::json levels = nlohmann::json::array();
  uint64_t simplified = 0, remaining = 0, quads = 0, texels = 0;
  for (const auto& l : s.levels) {
    levels.push_back({{"level", l.level},
                      {"nodes", l.nodes},
                      {"simplified_points", l.simplified},
                      {"planes", l.planes},
                      {"quads", l.quads},
                      {"texels", l.texels},
                      {"remaining_points", l.remaining}});
    simplified += l.simplified;
    remaining += l.remaining;
    quads += l.quads;
    texels += l.texels;
  }
  const double stored_bits = 8.0 * double(s.layer_bytes + s.atlas_bytes);
  return {{"layer", s.layer_dir},
          {"generation", s.generation},
          {"input_points", s.input_points},
          {"nodes", s.nodes},
          {"atlases", s.atlases},
          {"candidates", s.candidates},
          {"simplified_points", simplified},
          {"quads", quads},
          {"texels", texels},
          {"remaining_points", remaining},
          {"layer_bytes", s.layer_bytes},
          {"atlas_bytes", s.atlas_bytes},
          {"bits_per_simplified_point", simplified ? stored_bits / double(simplified) : 0.0},
          {"bits_per_texel_atlas", texels ? 8.0 * double(s.atlas_bytes) / double(texels) : 0.0},
          {"levels", levels},
          {"seconds",
           {{"total", s.seconds},
            {"clustering", s.cluster_seconds},
            {"planes", s.plane_seconds},
            {"textures", s.texture_seconds},
            {"writing", s.write_seconds}}},
          {"input_points_per_second", s.seconds > 0 ? double(s.input_points) / s.seconds : 0.0}};
}

void PrintSummary(const planes::HybridSummary& s) {
  std::printf("%5s %8s %12s %8s %8s %12s %12s\n", "level", "nodes", "simpl. p.", "planes", "quads",
              "texels", "remain. p.");
  for (const auto& l : s.levels)
    std::printf("%5d %8llu %12llu %8llu %8llu %12llu %12llu\n", l.level,
                (unsigned long long)l.nodes, (unsigned long long)l.simplified,
                (unsigned long long)l.planes, (unsigned long long)l.quads,
                (unsigned long long)l.texels, (unsigned long long)l.remaining);
  std::printf(
      "planes: %s: %llu points in, %llu nodes, %llu atlases, %d candidates per round, "
      "%.1f MB layer + %.1f MB atlases, %.2f s (clustering %.2f, planes %.2f, textures %.2f, "
      "writing %.2f), %.2f M points/s\n",
      s.layer_dir.c_str(), (unsigned long long)s.input_points, (unsigned long long)s.nodes,
      (unsigned long long)s.atlases, s.candidates, double(s.layer_bytes) / 1e6,
      double(s.atlas_bytes) / 1e6, s.seconds, s.cluster_seconds, s.plane_seconds, s.texture_seconds,
      s.write_seconds, s.seconds > 0 ? double(s.input_points) / s.seconds / 1e6 : 0.0);
}

}  // namespace

void RegisterPlanesCommands(CLI::App& app, RunFn& run) {
  AddCommand<PlanesOpts>(
      app, run, "planes",
      "Hybrid level of detail: RANSAC planes per node as textured quads plus remaining points "
      "(writes MODEL/hybrid/)",
      [](CLI::App& c, PlanesOpts& o) {
        c.add_option("model", o.model, "Model directory")->required();
        c.add_option("--res", o.res, "Grid cells per node side: eps = node side / res")
            ->capture_default_str()
            ->check(CLI::Range(1u, 1024u));
        c.add_option("--phi", o.phi, "Texel-to-vertex speed ratio of the compactness test")
            ->capture_default_str()
            ->check(CLI::PositiveNumber);
        c.add_option("--planes", o.planes,
                     "Planes expected per node (k): sets the candidate count ln(1/p_f) k^2")
            ->capture_default_str()
            ->check(CLI::Range(1, 1000));
        c.add_option("--candidates", o.candidates,
                     "RANSAC candidates per round (default: computed from --failure-prob and "
                     "--planes)")
            ->check(CLI::Range(1, 100000000));
        c.add_option("--failure-prob", o.failure_prob, "Chance p_f of missing a plane in a round")
            ->capture_default_str()
            ->check(CLI::Range(0.0, 1.0));
        c.add_option("--seed", o.seed, "Random seed of the candidate draws")->capture_default_str();
        c.add_flag("--json", o.json, "Print the summary as JSON");
        c.add_flag("--progress", o.progress,
                   "Draw the progress line even when stderr is not a terminal");
      },
      [](PlanesOpts& o) {
        planes::HybridOptions h;
        h.res = o.res;
        h.ransac.phi = o.phi;
        h.ransac.planes = o.planes;
        h.ransac.candidates = o.candidates;
        h.ransac.failure_prob = o.failure_prob;
        h.ransac.seed = o.seed;
        core::ProgressLine line(o.progress);
        h.progress = line.fn();
        auto r = planes::BuildHybrid(o.model, h);
        line.Finish();
        if (!r.ok()) return ReportError(r.error());
        if (o.json)
          std::printf("%s\n", SummaryJson(*r).dump(2).c_str());
        else
          PrintSummary(*r);
        return 0;
      });
}

}  // namespace pw::prep
