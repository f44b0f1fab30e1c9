// Building a SOI file from a capture (docs/tools/soi.md): deduplicated viewpoints, the image tree,
// I/P coding top-down from decoded references, the flat JPEG baseline of the same images in the
// same run, and the crash-safe write.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/result.h"
#include "soi/coding.h"
#include "soi/soi_file.h"

namespace pw::soi {

struct BuildOptions {
  Priority priority = Priority::kLength;
  int levels = 5;
  CodingOptions coding;
  int flat_quality = 75;  // the baseline: every distinct image as JPEG at this quality
  int energy_size = 128;  // Priority::kEnergy compares images at this size
  core::ProgressFn progress;
};

struct BuildSummary {
  uint64_t input_views = 0, distinct = 0, nodes = 0, intra = 0, predicted = 0;
  uint64_t intra_bytes = 0, predicted_bytes = 0, file_bytes = 0, flat_bytes = 0;
  double soi_psnr = 0, flat_psnr = 0;  // mean per-image PSNR against the input (capped at 100 dB)
  int depth = 0;                       // of the deepest node
  double tree_seconds = 0, coding_seconds = 0, seconds = 0;
};

// An image of the capture by view index (RGB at the camera's size).
using ImageFn = std::function<core::Result<Pixels8>(int view)>;

// Codes in memory: fills `index` and `frames` (one per node) for WriteSoi.
core::Result<BuildSummary> EncodeSoi(const OmniCamera& camera, const std::vector<Pose>& poses,
                                     const ImageFn& images, const Proxy& proxy,
                                     const BuildOptions& options, SoiIndex& index,
                                     std::vector<std::vector<uint8_t>>& frames);

// Reads the capture (its images and proxy mesh) and writes the SOI file.
core::Result<BuildSummary> BuildSoi(const std::string& capture_path, const std::string& out_path,
                                    const BuildOptions& options);

}  // namespace pw::soi
