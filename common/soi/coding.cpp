#include "soi/coding.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "soi/deflate.h"

namespace pw::soi {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

uint8_t Clamp8(double v) { return uint8_t(std::clamp(std::lround(v), 0L, 255L)); }

core::Status CheckSize(const Pixels8& img, const std::string& what) {
  if (img.width <= 0 || img.height <= 0 || img.channels != 3 ||
      img.data.size() != size_t(img.width) * size_t(img.height) * 3)
    return core::Fail(what, ": expected a non-empty RGB image");
  return core::Ok();
}

}  // namespace

std::vector<core::Vec3d> ProxyPoints(const OmniCamera& cam, const Pose& pose, const Proxy& proxy) {
  std::vector<core::Vec3d> out(size_t(cam.width) * size_t(cam.height), {kNaN, kNaN, kNaN});
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const auto d = Unproject(cam, {x + 0.5, y + 0.5});
      if (!d) continue;
      const core::Vec3d w = CameraToWorld(pose.heading, *d);
      const auto t = proxy.Intersect(pose.position, w);
      if (t) out[size_t(y) * size_t(cam.width) + size_t(x)] = pose.position + w * *t;
    }
  return out;
}

void Sample(const OmniCamera& cam, const Pixels8& img, double u, double v, double rgb[3]) {
  const int w = img.width, h = img.height;
  const double fx = u - 0.5, fy = v - 0.5;
  const double x0f = std::floor(fx), y0f = std::floor(fy);
  const double ax = fx - x0f, ay = fy - y0f;
  int x0 = int(x0f), y0 = int(y0f), x1 = x0 + 1, y1 = y0 + 1;
  if (cam.model == OmniModel::kEquirectangular) {
    x0 = ((x0 % w) + w) % w;
    x1 = ((x1 % w) + w) % w;
  } else {
    x0 = std::clamp(x0, 0, w - 1);
    x1 = std::clamp(x1, 0, w - 1);
  }
  y0 = std::clamp(y0, 0, h - 1);
  y1 = std::clamp(y1, 0, h - 1);
  const uint8_t* p00 = &img.data[(size_t(y0) * size_t(w) + size_t(x0)) * 3];
  const uint8_t* p10 = &img.data[(size_t(y0) * size_t(w) + size_t(x1)) * 3];
  const uint8_t* p01 = &img.data[(size_t(y1) * size_t(w) + size_t(x0)) * 3];
  const uint8_t* p11 = &img.data[(size_t(y1) * size_t(w) + size_t(x1)) * 3];
  for (int c = 0; c < 3; ++c)
    rgb[c] = (1 - ay) * ((1 - ax) * p00[c] + ax * p10[c]) + ay * ((1 - ax) * p01[c] + ax * p11[c]);
}

Pixels8 Warp(const OmniCamera& cam, const Pixels8& ref, const Pose& ref_pose,
             const Pose& target_pose, const std::vector<core::Vec3d>& target_points) {
  Pixels8 out;
  out.width = cam.width;
  out.height = cam.height;
  out.channels = 3;
  out.data.assign(size_t(cam.width) * size_t(cam.height) * 3, 0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const size_t i = size_t(y) * size_t(cam.width) + size_t(x);
      uint8_t* o = &out.data[i * 3];
      const core::Vec3d& p = target_points[i];
      std::optional<Pixel> px;
      if (std::isfinite(p.x)) {
        px = Project(cam, WorldToCamera(ref_pose.heading, p - ref_pose.position));
      } else if (const auto d = Unproject(cam, {x + 0.5, y + 0.5})) {
        px = Project(cam, WorldToCamera(ref_pose.heading, CameraToWorld(target_pose.heading, *d)));
      }
      if (!px) {
        std::copy_n(&ref.data[i * 3], 3, o);
        continue;
      }
      double rgb[3];
      Sample(cam, ref, px->u, px->v, rgb);
      for (int c = 0; c < 3; ++c) o[c] = Clamp8(rgb[c]);
    }
  return out;
}

core::Result<std::vector<uint8_t>> EncodeIntra(const Pixels8& img, const CodingOptions& o) {
  PW_TRY(CheckSize(img, "I-frame"));
  if (o.lossless) return Deflate(img.data);
  return image::EncodeJpeg(img, {o.quality, o.subsample});
}

core::Result<Pixels8> DecodeIntra(const uint8_t* data, size_t size, int width, int height,
                                  const CodingOptions& o, const std::string& name) {
  Pixels8 img;
  if (o.lossless) {
    PW_TRY_ASSIGN(img.data, Inflate(data, size, size_t(width) * size_t(height) * 3, name));
    img.width = width;
    img.height = height;
    img.channels = 3;
    return img;
  }
  PW_TRY_ASSIGN(img, image::DecodeJpeg(data, size, 3, name));
  if (img.width != width || img.height != height)
    return core::Fail(name, ": JPEG is ", std::to_string(img.width), "x",
                      std::to_string(img.height), ", expected ", std::to_string(width), "x",
                      std::to_string(height));
  return img;
}

core::Result<std::vector<uint8_t>> EncodeResidual(const Pixels8& img, const Pixels8& prediction,
                                                  const CodingOptions& o) {
  PW_TRY(CheckSize(img, "P-frame"));
  PW_TRY(CheckSize(prediction, "P-frame prediction"));
  if (img.width != prediction.width || img.height != prediction.height)
    return core::Fail("P-frame: prediction size differs from the image");
  const size_t n = img.data.size();
  if (o.lossless) {
    // Zig-zag coded 16-bit residuals as two byte planes (low bytes, then high bytes).
    std::vector<uint8_t> planes(2 * n);
    for (size_t i = 0; i < n; ++i) {
      const int r = int(img.data[i]) - int(prediction.data[i]);
      const unsigned z = r >= 0 ? unsigned(2 * r) : unsigned(-2 * r - 1);
      planes[i] = uint8_t(z & 0xff);
      planes[n + i] = uint8_t(z >> 8);
    }
    return Deflate(planes);
  }
  if (o.residual_scale != 1 && o.residual_scale != 2)
    return core::Fail("P-frame: residual scale must be 1 or 2");
  Pixels8 r = img;
  for (size_t i = 0; i < n; ++i)
    r.data[i] =
        Clamp8((int(img.data[i]) - int(prediction.data[i])) / double(o.residual_scale) + 128);
  return image::EncodeJpeg(r, {o.quality, o.subsample});
}

core::Result<Pixels8> DecodeResidual(const uint8_t* data, size_t size, const Pixels8& prediction,
                                     const CodingOptions& o, const std::string& name) {
  Pixels8 out = prediction;
  const size_t n = prediction.data.size();
  if (o.lossless) {
    PW_TRY_ASSIGN(auto planes, Inflate(data, size, 2 * n, name));
    for (size_t i = 0; i < n; ++i) {
      const unsigned z = unsigned(planes[i]) | (unsigned(planes[n + i]) << 8);
      const int r = (z & 1) ? -int((z + 1) / 2) : int(z / 2);
      const int v = int(prediction.data[i]) + r;
      if (v < 0 || v > 255) return core::Fail(name, ": residual leaves the 0..255 range");
      out.data[i] = uint8_t(v);
    }
    return out;
  }
  PW_TRY_ASSIGN(auto r, image::DecodeJpeg(data, size, 3, name));
  if (r.width != prediction.width || r.height != prediction.height)
    return core::Fail(name, ": residual JPEG is ", std::to_string(r.width), "x",
                      std::to_string(r.height), ", expected ", std::to_string(prediction.width),
                      "x", std::to_string(prediction.height));
  for (size_t i = 0; i < n; ++i)
    out.data[i] = Clamp8(prediction.data[i] + o.residual_scale * (double(r.data[i]) - 128));
  return out;
}

double Mse(const Pixels8& a, const Pixels8& b) {
  if (a.data.size() != b.data.size() || a.data.empty())
    return std::numeric_limits<double>::infinity();
  double s = 0;
  for (size_t i = 0; i < a.data.size(); ++i) {
    const double d = double(a.data[i]) - double(b.data[i]);
    s += d * d;
  }
  return s / double(a.data.size());
}

double Psnr(const Pixels8& a, const Pixels8& b) {
  const double mse = Mse(a, b);
  if (mse == 0) return std::numeric_limits<double>::infinity();
  return 10 * std::log10(255.0 * 255.0 / mse);
}

Pixels8 Downsample(const Pixels8& img, int w, int h) {
  Pixels8 out;
  out.width = w;
  out.height = h;
  out.channels = 3;
  out.data.assign(size_t(w) * size_t(h) * 3, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int x0 = x * img.width / w, x1 = std::max(x0 + 1, (x + 1) * img.width / w);
      const int y0 = y * img.height / h, y1 = std::max(y0 + 1, (y + 1) * img.height / h);
      double s[3] = {0, 0, 0};
      for (int yy = y0; yy < y1; ++yy)
        for (int xx = x0; xx < x1; ++xx)
          for (int c = 0; c < 3; ++c)
            s[c] += img.data[(size_t(yy) * size_t(img.width) + size_t(xx)) * 3 + size_t(c)];
      const double k = 1.0 / double((x1 - x0) * (y1 - y0));
      for (int c = 0; c < 3; ++c)
        out.data[(size_t(y) * size_t(w) + size_t(x)) * 3 + size_t(c)] = Clamp8(s[c] * k);
    }
  return out;
}

}  // namespace pw::soi
