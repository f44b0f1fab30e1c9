// The views file of mesh-color (docs/formats/views.md): per view an image, pinhole intrinsics
// and a world -> camera pose, inline or as references to colorize's pw-intrinsics and
// pw-camera-pose files.
#pragma once

#include <string>
#include <vector>

#include "core/result.h"
#include "raster/raster.h"
#include "registration/camera_model.h"

namespace pw::mesh_color {

struct View {
  std::string name;
  std::string image;  // path as given (relative paths are relative to the views file)
  reg::Intrinsics intrinsics;
  reg::CameraPose pose;
};

struct ParseOptions {
  // Resolve "intrinsics"/"pose" given as file names (relative to base_dir). Off, such
  // references are an error (the fuzz target parses without touching the file system).
  bool read_files = true;
};

// Parses a views file's text; `name` appears in errors ("views.json: view 2 (\"cam2\"): ...").
core::Result<std::vector<View>> ParseViews(const std::string& text, const std::string& name,
                                           const std::string& base_dir,
                                           const ParseOptions& options = {});
core::Result<std::vector<View>> ReadViews(const std::string& path);
// Inline form (version 1), exactly round-tripping every value.
std::string FormatViews(const std::vector<View>& views);
core::Status WriteViews(const std::string& path, const std::vector<View>& views);
// The image path of a view as opened: relative to the folder of the views file.
std::string ResolveImage(const std::string& views_path, const View& v);

// The rasteriser's camera for a view.
raster::Camera ToRasterCamera(const View& v);

}  // namespace pw::mesh_color
