// Colour blending of several photo samples of one surface point (paper 003,
// docs/algorithms.md section 9): per-channel median baseline, rejection of samples with d_C > d_T
// (Chebyshev distance on the 0-255 scale), then a cos(theta)/d weighted mean of the survivors.
// Reusable: point colouring uses it now, the mesh-colour pipeline later.
#pragma once

#include <cstddef>
#include <optional>
#include <string_view>
#include <vector>

namespace pw::reg {

struct ColorSample {
  double rgb[3] = {0, 0, 0};  // 0-255 scale
  double cos_theta = 1;       // between the surface normal and the direction to the camera
  double distance = 1;        // from the point to the camera centre (> 0)
};

struct BlendOptions {
  double reject_threshold = 50;  // d_T on the 0-255 scale
  // A negative cosine means the normal faces away from the camera. kClamp: max(cos, 0), for
  // normals with a meaningful sign (e.g. MLS normals towards the scanner). kOrient: |cos|, i.e.
  // the normal is oriented towards each camera (PCA normals carry a random sign).
  enum class NegativeCos { kClamp, kOrient } negative_cos = NegativeCos::kClamp;
  // kBlend is the rule above. The others are the single-rule baselines that the blend is measured
  // against (no rejection): kClosest takes the sample of the nearest camera, kSmallestAngle the
  // one with the largest cosine (after negative_cos), kMean the unweighted mean. Ties: the first.
  enum class Method { kBlend, kClosest, kSmallestAngle, kMean } method = Method::kBlend;
};

// "blend", "closest", "angle", "mean"; nullopt for anything else.
std::optional<BlendOptions::Method> ParseBlendMethod(std::string_view name);

struct BlendResult {
  bool valid = false;  // false only when there were no usable samples
  double rgb[3] = {0, 0, 0};
  double median[3] = {0, 0, 0};
  size_t used = 0;  // samples that survived the rejection and carry weight
  size_t rejected = 0;
  bool fallback = false;  // every sample rejected (or weightless): the one nearest the median
};

// Samples with non-finite values or distance <= 0 are ignored.
BlendResult BlendColors(const std::vector<ColorSample>& samples, const BlendOptions& options = {});

}  // namespace pw::reg
