#include "colorize.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "kdtree.h"

namespace pw::reg {

std::vector<double> PointSpacing(const std::vector<core::Vec3d>& points, int k) {
  std::vector<double> s(points.size(), 0);
  if (points.size() < 2) return s;
  const KdTree tree(points);
  std::vector<Neighbor> nb;
  const size_t kk = size_t(std::max(1, k)) + 1;  // the point itself is the first neighbour
  for (size_t i = 0; i < points.size(); ++i) {
    tree.KnnSearch(points[i], kk, nb);
    s[i] = std::sqrt(nb.back().sqr_distance);
  }
  return s;
}

std::vector<core::Vec3d> PcaNormals(const std::vector<core::Vec3d>& points, int k) {
  std::vector<core::Vec3d> n(points.size());
  if (points.size() < 3) return n;
  const KdTree tree(points);
  std::vector<Neighbor> nb;
  for (size_t i = 0; i < points.size(); ++i) {
    tree.KnnSearch(points[i], size_t(std::max(3, k)), nb);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& q : nb) {
      const core::Vec3d d = points[q.index] - points[i];
      c += Eigen::Vector3d(d.x, d.y, d.z);
    }
    c /= double(nb.size());
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (const auto& q : nb) {
      const core::Vec3d d = points[q.index] - points[i];
      const Eigen::Vector3d e = Eigen::Vector3d(d.x, d.y, d.z) - c;
      C += e * e.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    if (!(es.eigenvalues()(2) > 0) || es.eigenvalues()(1) <= 1e-12 * es.eigenvalues()(2)) continue;
    const Eigen::Vector3d v = es.eigenvectors().col(0);
    n[i] = {v.x(), v.y(), v.z()};
  }
  return n;
}

bool SampleBilinear(const image::Image& img, double u, double v, double rgb[3]) {
  if (img.width <= 0 || img.height <= 0) return false;
  if (!(u >= -0.5 && u < img.width - 0.5 && v >= -0.5 && v < img.height - 0.5)) return false;
  const double uc = std::clamp(u, 0.0, double(img.width - 1));
  const double vc = std::clamp(v, 0.0, double(img.height - 1));
  const int x0 = std::min(int(uc), img.width - 1), y0 = std::min(int(vc), img.height - 1);
  const int x1 = std::min(x0 + 1, img.width - 1), y1 = std::min(y0 + 1, img.height - 1);
  const double fx = uc - x0, fy = vc - y0;
  for (int c = 0; c < 3; ++c) {
    const double a = img.at(x0, y0)[c], b = img.at(x1, y0)[c];
    const double d = img.at(x0, y1)[c], e = img.at(x1, y1)[c];
    rgb[c] = (a * (1 - fx) + b * fx) * (1 - fy) + (d * (1 - fx) + e * fx) * fy;
  }
  return true;
}

DepthImage RenderDepth(const std::vector<core::Vec3d>& points, const std::vector<double>& spacing,
                       const Intrinsics& k, const CameraPose& pose, const ColorizeOptions& o) {
  DepthImage d;
  d.width = k.width;
  d.height = k.height;
  d.z.assign(size_t(std::max(0, k.width)) * size_t(std::max(0, k.height)),
             std::numeric_limits<float>::infinity());
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d xc =
        pose.R * Eigen::Vector3d(points[i].x, points[i].y, points[i].z) + pose.t;
    const auto px = ProjectToPixel(k, xc);
    if (!px) continue;
    const double z = xc.z();
    const long cu = std::lround(px->x()), cv = std::lround(px->y());
    int r = 0;
    if (!spacing.empty() && spacing[i] > 0)
      r = int(
          std::min<double>(o.max_splat_radius, std::round(o.splat_scale * k.fx * spacing[i] / z)));
    if (cu + r < 0 || cv + r < 0 || cu - r >= k.width || cv - r >= k.height) continue;
    const float zf = float(z);
    for (long y = std::max<long>(0, cv - r); y <= std::min<long>(k.height - 1, cv + r); ++y)
      for (long x = std::max<long>(0, cu - r); x <= std::min<long>(k.width - 1, cu + r); ++x) {
        if ((x - cu) * (x - cu) + (y - cv) * (y - cv) > long(r) * r) continue;
        float& dst = d.z[size_t(y) * size_t(k.width) + size_t(x)];
        dst = std::min(dst, zf);
      }
  }
  return d;
}

core::Result<ColorizeResult> ColorizePoints(const std::vector<core::Vec3d>& points,
                                            const std::vector<core::Vec3d>& normals_in,
                                            const std::vector<Photo>& photos,
                                            const ColorizeOptions& o,
                                            const core::ProgressFn& progress) {
  if (!normals_in.empty() && normals_in.size() != points.size())
    return core::Fail("colorize: ", std::to_string(normals_in.size()), " normals for ",
                      std::to_string(points.size()), " points");
  for (size_t p = 0; p < photos.size(); ++p) {
    const Photo& ph = photos[p];
    if (!ph.image || ph.image->width <= 0 || ph.image->height <= 0)
      return core::Fail("colorize: photo ", ph.name, ": empty image");
    if (ph.image->width != ph.intrinsics.width || ph.image->height != ph.intrinsics.height)
      return core::Fail("colorize: photo ", ph.name, ": image is ", std::to_string(ph.image->width),
                        "x", std::to_string(ph.image->height), " but its intrinsics say ",
                        std::to_string(ph.intrinsics.width), "x",
                        std::to_string(ph.intrinsics.height));
  }
  for (size_t i = 0; i < points.size(); ++i)
    if (!core::IsFinite(points[i]))
      return core::Fail("colorize: point ", std::to_string(i), ": non-finite coordinate");
  const auto t0 = std::chrono::steady_clock::now();
  const size_t n = points.size();
  if (progress) progress({"point spacing", 0, n});
  const std::vector<double> spacing = PointSpacing(points, o.spacing_k);
  std::vector<core::Vec3d> normals = normals_in;
  const bool pca = normals.empty();
  if (pca) {
    if (progress) progress({"normals", 0, n});
    normals = PcaNormals(points, o.normal_k);
  }
  std::vector<std::vector<ColorSample>> samples(n);
  ColorizeResult res;
  res.photos.resize(photos.size());
  for (size_t p = 0; p < photos.size(); ++p) {
    const Photo& ph = photos[p];
    if (progress) progress({"photo " + ph.name, p, photos.size(), "photos"});
    const DepthImage depth = RenderDepth(points, spacing, ph.intrinsics, ph.pose, o);
    const Eigen::Vector3d centre = ph.pose.Center();
    PhotoStats& st = res.photos[p];
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d X(points[i].x, points[i].y, points[i].z);
      const Eigen::Vector3d xc = ph.pose.R * X + ph.pose.t;
      const auto px = ProjectToPixel(ph.intrinsics, xc);
      if (!px) continue;
      ++st.in_front;
      const long u = std::lround(px->x()), v = std::lround(px->y());
      if (u < 0 || v < 0 || u >= depth.width || v >= depth.height) continue;
      ++st.in_image;
      const double z = xc.z();
      // Relative tolerance plus a few point spacings (neighbours' splats on a slanted surface lie
      // nearer), the latter capped so that an isolated point cannot see through a wall.
      const double tol = o.depth_tolerance * z +
                         std::min(o.spacing_tolerance * spacing[i], o.max_spacing_tolerance * z);
      if (!(z <= double(depth.at(int(u), int(v))) + tol)) continue;
      ColorSample s;
      if (!SampleBilinear(*ph.image, px->x(), px->y(), s.rgb)) continue;
      ++st.visible;
      const Eigen::Vector3d to_cam = centre - X;
      s.distance = to_cam.norm();
      const Eigen::Vector3d nrm(normals[i].x, normals[i].y, normals[i].z);
      if (nrm.squaredNorm() > 0 && s.distance > 0) {
        s.cos_theta = nrm.normalized().dot(to_cam / s.distance);
      } else {
        s.cos_theta = 1;  // unknown normal: distance weighting only
      }
      samples[i].push_back(s);
    }
  }
  res.rgb.assign(3 * n, 0);
  res.colored.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    if (samples[i].empty()) continue;
    BlendOptions bo = o.blend;
    if (pca) bo.negative_cos = BlendOptions::NegativeCos::kOrient;  // PCA normals have no sign
    const BlendResult b = BlendColors(samples[i], bo);
    if (!b.valid) continue;
    for (int c = 0; c < 3; ++c)
      res.rgb[3 * i + c] = uint8_t(std::clamp(std::lround(b.rgb[c]), 0L, 255L));
    res.colored[i] = 1;
    ++res.colored_count;
    if (b.fallback) ++res.fallback_count;
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace pw::reg
