// COPC 1.0 export of a model (docs/formats/copc.md): one LAZ file (LAS 1.4 point format 6, or 7
// with colour; compressor 3) with one chunk per model node and the COPC hierarchy. The model's
// nodes map one to one onto COPC's voxel keys (the same root cube, the same halving, the same
// points in every node).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/result.h"
#include "octree/model.h"

namespace pw::exporter {

struct CopcExportOptions {
  core::ProgressFn progress;
};

struct CopcExportSummary {
  uint64_t points = 0, nodes = 0, bytes = 0, hierarchy_bytes = 0;
  int depth = 0;
  int point_format = 6;
};

// Writes the model to `path` (under a temporary name, renamed into place when complete).
core::Result<CopcExportSummary> ExportCopc(const octree::Model& model, const std::string& path,
                                           const CopcExportOptions& options = {});

}  // namespace pw::exporter
