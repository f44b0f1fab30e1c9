// Potree 2.0 export of a model (docs/formats/potree.md): metadata.json, hierarchy.bin and
// octree.bin as PotreeConverter 2 writes them, encoding DEFAULT. The model's nodes map one to one
// onto Potree's nodes (the same cube halving, the same points in every node).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/result.h"
#include "octree/model.h"

namespace pw::exporter {

// Potree's hierarchy chunks hold this many levels below their root (PotreeConverter's default).
inline constexpr int kPotreeHierarchyStep = 4;
inline constexpr size_t kPotreeNodeRecordBytes = 22;

struct PotreeOptions {
  std::string name;  // metadata "name"; default: the model directory's name
  int hierarchy_step = kPotreeHierarchyStep;
  core::ProgressFn progress;
};

struct PotreeSummary {
  uint64_t points = 0;
  uint64_t nodes = 0;
  uint64_t hierarchy_chunks = 0;
  uint64_t octree_bytes = 0;
  uint64_t hierarchy_bytes = 0;
  int depth = 0;  // deepest level (root 0)
  uint32_t point_bytes = 0;
  std::vector<std::string> attributes;  // Potree attribute names, in record order
};

// Potree's child index of our octant o (x | y << 1 | z << 2): x << 2 | y << 1 | z, and back
// (the mapping is its own inverse).
constexpr int PotreeChildIndex(int octant) {
  return ((octant & 1) << 2) | (octant & 2) | ((octant >> 2) & 1);
}

// Writes the export into `dir` (created when missing). Each file is written under a temporary
// name and renamed when complete, metadata.json last.
core::Result<PotreeSummary> ExportPotree(const octree::Model& model, const std::string& dir,
                                         const PotreeOptions& options = {});

}  // namespace pw::exporter
