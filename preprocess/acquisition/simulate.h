// Simulated acquisition (docs/architecture.md design decision 10): ray-cast rtpi scans per station
// and photos per camera from a Scene, applying only the effects the scene lists, with exact ground
// truth.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "acquisition/scene.h"
#include "core/progress.h"
#include "core/result.h"
#include "image/image.h"
#include "io/rtpi.h"

namespace pw::prep::sim {

// Truth flags: which effects changed a sample.
enum TruthFlag : uint16_t {
  kFlagMixed = 1u << 0,
  kFlagBiased = 1u << 1,
  kFlagRangeNoise = 1u << 2,
  kFlagIntensityNoise = 1u << 3,
};

// Ground truth of one simulated sample: the exact first hit along the sample's ray.
struct TruthSample {
  double r = 0;      // true range (m): true position = pose * RtpiToLocal(r, theta, phi)
  double theta = 0;  // the sample's exact direction (identical to the rtpi sample's)
  double phi = 0;
  uint16_t object = 0;  // index into Scene::objects
  uint16_t flags = 0;
  uint8_t intensity = 0;  // true 8-bit reflectance
  Rgb8 color;             // true surface colour (what an exact photo shows there)
};

struct StationResult {
  io::RtpiScan scan;
  std::vector<std::vector<TruthSample>> truth;  // parallel to scan.strips[j].samples
  uint64_t rays = 0, hits = 0;                  // hits: first hit within the station's range limits
  uint64_t dropped = 0;                         // dropout effect
  uint64_t beyond_reach = 0;                    // range_limits effect
  uint64_t mixed = 0;                           // mixed_pixels effect
  uint64_t nonpositive = 0;                     // removed because effects made r <= 0
};

struct PhotoResult {
  image::Image image;
  Camera camera;  // as used: k1..k3 zero unless lens distortion was applied
  bool distorted = false;
  double vignetting = 0;    // strength applied (0: none)
  uint64_t unresolved = 0;  // pixels beyond the distortion's fold (drawn in the background colour)
};

struct SimulationResult {
  std::vector<StationResult> stations;
  std::vector<PhotoResult> photos;
  double scan_seconds = 0, photo_seconds = 0;
};

struct SimulateOptions {
  int threads = 0;  // 0: hardware concurrency (at most 16)
  bool photos = true;
  core::ProgressFn progress;
};

core::Result<SimulationResult> Simulate(const Scene& scene, const SimulateOptions& opt = {});

// Renders one photo (the ray-cast image of the scene through camera c, with the scene's photo
// effects that apply to it).
PhotoResult RenderPhoto(const Scene& scene, const Camera& c, int threads = 1);

core::Vec3d TruePosition(const io::Pose& pose, const TruthSample& t);

// Writes <station>.rtpi, <station>.truth, <camera>.png and ground-truth.json into dir
// (created if missing). docs/formats/ground-truth.md describes the files.
core::Status WriteSimulation(const Scene& scene, const SimulationResult& r, const std::string& dir);

// The per-station truth file (docs/formats/ground-truth.md).
core::Status WriteTruth(const std::string& path, const StationResult& s);
core::Result<std::vector<std::vector<TruthSample>>> ReadTruth(const std::string& path);

std::string GroundTruthJson(const Scene& scene, const SimulationResult& r);

}  // namespace pw::prep::sim
