// Ray-casting geometry for the simulated acquisition: rectangles (planes), oriented boxes,
// spheres, capped cylinders and triangle meshes (BVH), with materials giving a colour (photos)
// and an 8-bit reflectance (scanner intensity) at every surface point. All in double.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/box.h"
#include "core/vec.h"
#include "image/image.h"

namespace pw::prep::sim {

struct Rgb8 {
  uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb8&) const = default;
};

struct Ray {
  core::Vec3d origin;
  core::Vec3d dir;  // unit
};

struct Hit {
  double t = 0;
  double s = 0, v = 0;  // surface parameters (texture coordinates) in [0, 1]
  int face = 0;         // box face 0..5, cylinder 0 side / 1 bottom / 2 top, mesh triangle
  int object = -1;
};

// Colour and reflectance of a surface point.
struct Material {
  enum class Pattern { kSolid, kChecker, kTexture, kRamp };
  Pattern pattern = Pattern::kSolid;
  Rgb8 color{200, 200, 200};
  int intensity = -1;  // 0..255; -1: the luminance of the colour at that point
  // kChecker: cells_u x cells_v cells over (s, v), alternating color / color2.
  int cells_u = 8, cells_v = 8;
  Rgb8 color2{40, 40, 40};
  int intensity2 = -1;
  // kTexture: nearest texel of `texture` at (s * repeat_u, v * repeat_v) (wrapped); v = 0 is
  // the bottom row of the image.
  std::shared_ptr<const image::Image> texture;
  double repeat_u = 1, repeat_v = 1;
  // kRamp (calibration board): inside [margin, 1 - margin]^2 of (s, v), intensity goes
  // linearly from ramp_lo at s = margin to ramp_hi at s = 1 - margin (rounded to 8 bits);
  // outside it is `intensity` (the white surround). The colour is the grey of the intensity.
  double margin_u = 0.15, margin_v = 0.15;
  double ramp_lo = 0, ramp_hi = 255;

  Rgb8 ColorAt(const Hit& h) const;
  int IntensityAt(const Hit& h) const;  // 0..255
};

int Luminance(Rgb8 c);  // round(0.2126 R + 0.7152 G + 0.0722 B)

struct Triangle {
  core::Vec3d a, b, c;
};

class Shape {
 public:
  virtual ~Shape() = default;
  // Nearest intersection with tmin < t < tmax; fills t, s, v, face.
  virtual bool Intersect(const Ray& r, double tmin, double tmax, Hit& h) const = 0;
  // Unsigned distance from p to the surface (for tests and ground truth checks).
  virtual double Distance(const core::Vec3d& p) const = 0;
  virtual core::Box3d Bounds() const = 0;
  // The surface as triangles (a proxy mesh): exact for rectangles, boxes and meshes; spheres and
  // cylinders with `segments` steps around (vertices on the surface).
  virtual std::vector<Triangle> Tessellate(int segments) const = 0;
};

// Rectangle origin + s * u + v * w, s, v in [0, 1]; u and w must be perpendicular.
std::unique_ptr<Shape> MakeRect(core::Vec3d origin, core::Vec3d u, core::Vec3d w);
// Box [lo, hi] rotated by yaw (radians) about the vertical axis through its centre.
std::unique_ptr<Shape> MakeBox(core::Vec3d lo, core::Vec3d hi, double yaw);
std::unique_ptr<Shape> MakeSphere(core::Vec3d center, double radius);
// Capped cylinder from `base` along unit `axis` for `height`.
std::unique_ptr<Shape> MakeCylinder(core::Vec3d base, core::Vec3d axis, double radius,
                                    double height);

// uv per triangle corner (optional: empty means s = v = barycentric coordinates).
std::unique_ptr<Shape> MakeMesh(std::vector<Triangle> tris, std::vector<std::array<double, 6>> uv);

struct Object {
  std::string name;
  std::string type;  // "plane", "box", "sphere", "cylinder", "mesh", "calibration_board"
  std::unique_ptr<Shape> shape;
  Material material;
  core::Box3d bounds;
};

// Casts against every object (bounding boxes first); returns the nearest hit in (tmin, tmax).
bool CastRay(const std::vector<Object>& objects, const Ray& r, double tmin, double tmax, Hit& h);

// Distance from p to the closest point of triangle (a, b, c).
double PointTriangleDistance(const core::Vec3d& p, const Triangle& t);

}  // namespace pw::prep::sim
