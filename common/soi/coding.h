// Warping through the proxy and the coding of Sea of Images frames (docs/formats/soi.md): I-frames
// are JPEG (lossless mode: deflate of the RGB bytes); P-frames code the residual against the
// decoded I-frame ancestor warped to their viewpoint, lossy as JPEG of r / s + 128 (s the residual
// scale: 2 keeps the whole -255..255 range, 1 clamps it to -128..127), lossless as deflate of
// 16-bit residuals. docs/algorithms.md section 8.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/result.h"
#include "core/vec.h"
#include "image/jpeg.h"
#include "soi/omni_camera.h"
#include "soi/proxy.h"

namespace pw::soi {

using image::Pixels8;  // RGB, 3 channels

struct Pose {
  core::Vec3d position;
  double heading = 0;
};

// World-space proxy hit of every pixel centre's ray (NaN where the ray misses the proxy or the
// pixel is outside the camera's image).
std::vector<core::Vec3d> ProxyPoints(const OmniCamera& cam, const Pose& pose, const Proxy& proxy);

// Bilinear RGB lookup at image coordinates (pixel centres at i + 0.5); equirectangular images
// wrap in u, everything else clamps to the edge.
void Sample(const OmniCamera& cam, const Pixels8& img, double u, double v, double rgb[3]);

// `ref` (seen from ref_pose) warped to the view from target_pose: each target pixel's proxy
// point is projected into the reference camera. Pixels without a proxy point look along their
// ray as if the scene were at infinity; pixels outside the image copy the reference pixel.
Pixels8 Warp(const OmniCamera& cam, const Pixels8& ref, const Pose& ref_pose,
             const Pose& target_pose, const std::vector<core::Vec3d>& target_points);

struct CodingOptions {
  int quality = 75;        // JPEG quality of I-frames and residuals
  bool lossless = false;   // deflate instead of JPEG
  int residual_scale = 2;  // lossy residuals: stored as r / scale + 128 (1 or 2)
  bool subsample = true;   // 4:2:0 chroma
};

core::Result<std::vector<uint8_t>> EncodeIntra(const Pixels8& img, const CodingOptions& o);
core::Result<Pixels8> DecodeIntra(const uint8_t* data, size_t size, int width, int height,
                                  const CodingOptions& o, const std::string& name);
core::Result<std::vector<uint8_t>> EncodeResidual(const Pixels8& img, const Pixels8& prediction,
                                                  const CodingOptions& o);
core::Result<Pixels8> DecodeResidual(const uint8_t* data, size_t size, const Pixels8& prediction,
                                     const CodingOptions& o, const std::string& name);

// Peak signal-to-noise ratio over all RGB samples (infinity for identical images).
double Psnr(const Pixels8& a, const Pixels8& b);
// Mean squared RGB difference (0..65025).
double Mse(const Pixels8& a, const Pixels8& b);
// Box-filtered copy at w x h (the energy priority works at 128 x 128).
Pixels8 Downsample(const Pixels8& img, int w, int h);

}  // namespace pw::soi
