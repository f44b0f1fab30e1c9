// Simulated Sea of Images capture (paper 002, docs/formats/scene.md [omni_capture]): a zig-zag
// path of upright omnidirectional cameras at eye height, each image ray-cast pixel by pixel
// (Unproject -> CameraToWorld -> CastRay), the scene's triangles as a proxy mesh, fiducial
// observations, and only the effects the scene lists (sensor_noise, exposure, pose_noise,
// fiducial_noise, proxy_error). Output: a capture folder (docs/formats/capture.md).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "acquisition/geometry.h"
#include "acquisition/scene.h"
#include "core/progress.h"
#include "core/result.h"
#include "core/vec.h"
#include "image/image.h"
#include "soi/capture.h"
#include "soi/omni_camera.h"

namespace pw::prep::sim {

struct PathPose {
  core::Vec3d position;
  double heading = 0;  // radians
  int row = 0;
};

// The true poses in path order: rows at y = area_min.y + r row_spacing (r = 0, 1, ... while
// inside the area), each with views at x = area_min.x + k step; even rows run towards +x, odd
// rows back towards -x (zig-zag). A zero-width area gives one column, a zero-depth one one row.
std::vector<PathPose> CapturePath(const OmniCaptureSpec& spec);

// Mean over the views of the horizontal (x, y) distance to the nearest other view; 0 for fewer
// than two views.
double MeanNearestDistance(const std::vector<core::Vec3d>& positions);

struct OmniImage {
  image::Image image;
  double gain = 1;  // the exposure effect's gain (1 without it)
};

// The image of the scene from an upright omnidirectional camera at `position` with `heading`:
// every pixel shows the material colour of the first surface its centre ray hits (the scene's
// background where it hits nothing, and outside the catadioptric disc). With view >= 0 the
// scene's exposure and sensor_noise effects are applied with that view's random streams; with
// view < 0 the image is exact.
OmniImage RenderOmni(const Scene& scene, const soi::OmniCamera& cam, const core::Vec3d& position,
                     double heading, int64_t view);

// The capture without its images: camera, fiducials, and per view the image name, the true pose,
// the stored pose (truth + pose_noise) and the fiducial observations (projections from the true
// pose of the fiducials in view and not occluded, + fiducial_noise). max_views > 0 keeps the
// first max_views views of the path.
soi::Capture PlanCapture(const Scene& scene, const soi::OmniCamera& cam, size_t max_views = 0);

// The scene's surfaces as triangles in world coordinates (spheres and cylinders with
// omni.proxy_segments steps); with apply_error, the proxy_error effect moves every triangle by
// its offset along the triangle's normal turned towards the centre of the capture area at eye
// height (positive: nearer the cameras).
std::vector<Triangle> ProxyTriangles(const Scene& scene, bool apply_error);

// Binary little-endian PLY (docs/formats/mesh.md): three double vertices per triangle, written
// to a temporary file beside `path` and renamed over it.
core::Status WriteProxyPly(const std::string& path, const std::vector<Triangle>& tris);

struct CaptureOptions {
  int threads = 0;       // 0: all cores
  size_t max_views = 0;  // 0: the whole path
  int size = 0;          // > 0: override the image width and height
  core::ProgressFn progress;
};

struct CaptureStats {
  size_t views = 0;
  uint64_t observations = 0;
  size_t proxy_triangles = 0;
  double area_m2 = 0;         // of the capture rectangle
  double mean_nearest_m = 0;  // MeanNearestDistance of the true positions
  soi::OmniCamera camera;
  // Wall-clock seconds per stage, and the CPU seconds (all threads) of the image stage split
  // into ray casting and PNG encoding / writing.
  double plan_seconds = 0, image_seconds = 0, proxy_seconds = 0, capture_file_seconds = 0;
  double render_cpu_seconds = 0, write_cpu_seconds = 0;
  uint64_t rays = 0;  // pixels cast (inside the image disc)
  int threads = 1;
};

// Writes DIR/images/NNNNNN.png, DIR/proxy.ply and, last, DIR/capture.json (so that an
// interrupted run never leaves a capture file naming missing images).
core::Result<CaptureStats> SimulateCapture(const Scene& scene, const std::string& dir,
                                           const CaptureOptions& opt = {});

}  // namespace pw::prep::sim
