// Building and updating models: oct-gen (BuildModel) and oct-add (AddToModel).
// Both stream their input and keep their memory within BuildOptions::memory (docs/tools/pw-prep.md
// explains the stages; docs/formats/model.md the result).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/result.h"
#include "core/vec.h"
#include "octree/input.h"

namespace pw::octree {

// An explicit quantisation grid (origin, root cube in resolution units), for tests and for
// building several models on one grid. Normally derived from the input bounds.
struct GridSpec {
  core::Vec3d origin;
  std::array<int64_t, 3> cube_min{};
  int cube_log2 = 0;
};

struct BuildOptions {
  uint32_t capacity = 10000;        // points kept in a node before it splits
  double resolution = 1e-4;         // metres per quantisation step (positions exact to half of it)
  uint64_t memory = 0;              // bytes; 0 = DefaultMemoryBudget()
  int threads = 0;                  // 0 = all hardware threads
  uint64_t seed = 0x70770a11ull;    // sampling and shuffling seed (builds are deterministic)
  bool trust_header_bounds = true;  // skip the bounds pass when every input declares bounds+count
  std::optional<GridSpec> grid;     // oct-gen only
  std::string temp_dir;             // spill files (default: inside the output's temp directory)
  bool overwrite = false;           // oct-gen: replace an existing model directory
  bool compact = false;             // oct-add: rewrite all node data into one new pack file
  core::ProgressFn progress;
};

struct BuildSummary {
  uint64_t input_points = 0;  // points read from the inputs
  uint64_t total_points = 0;  // points in the model afterwards
  uint64_t nodes = 0, leaves = 0;
  int depth = 0;               // deepest level
  uint64_t nodes_written = 0;  // node records whose data was (re)written
  uint64_t bytes_written = 0;  // node data bytes written
  uint64_t spill_chunks = 0;   // oct-gen: chunks built in memory
  uint64_t respilled = 0;      // oct-gen: chunks too large for memory, split once more
  int growth_steps = 0;        // oct-add: times the root doubled
  bool compacted = false;
  uint64_t generation = 0;
  uint32_t dropped_attributes = 0;  // oct-add: input attributes the model does not store
  // "MODEL.tmp-<pid>" directories that builds killed before their end had left beside the
  // model, removed by this run (RemoveStaleTempDirs in octree/store.h).
  std::vector<std::string> removed_temp_dirs;
  double seconds = 0;
};

uint64_t DefaultMemoryBudget();  // a quarter of physical memory, at most 1 GiB

core::Result<BuildSummary> BuildModel(const std::vector<InputSpec>& inputs,
                                      const std::string& out_dir, const BuildOptions& options);
core::Result<BuildSummary> AddToModel(const std::string& dir, const std::vector<InputSpec>& inputs,
                                      const BuildOptions& options);
// oct-rebalance: rebuilds every level of a model from its own points (same grid, capacity, seed
// and scans), committed as a new generation inside it. Afterwards every node is a uniform
// sample of its subtree again, whatever oct-add did before. options: memory, threads, progress.
core::Result<BuildSummary> RebalanceModel(const std::string& dir, const BuildOptions& options);

}  // namespace pw::octree
