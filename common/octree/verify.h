// oct-verify: checks a model completely (format, versions, checksums, counts, containment,
// hierarchy structure) and reports every problem found.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/progress.h"

namespace pw::octree {

struct VerifyReport {
  std::vector<std::string> problems;  // empty when the model is sound
  std::vector<std::string>
      leftovers;  // files of an interrupted update (harmless; oct-add removes them)
  uint64_t nodes_checked = 0;
  uint64_t points_checked = 0;
  uint64_t generation = 0;
  bool ok() const { return problems.empty(); }
};

// Never fails: every problem, including an unreadable model, goes into the report.
VerifyReport VerifyModel(const std::string& dir, const core::ProgressFn& progress = {});

}  // namespace pw::octree
