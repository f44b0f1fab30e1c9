#include "acquisition/omni_capture.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include <time.h>

#include "acquisition/parallel.h"
#include "acquisition/rng.h"
#include "core/file.h"

namespace pw::prep::sim {

using core::Vec3d;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr double kInf = std::numeric_limits<double>::infinity();
// Stream tag of the capture effects (the scanner effects use 0x5EED0000 + effect index).
constexpr uint64_t kOmniTag = 0x50C10000ull;

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// CPU time of the calling thread, nanoseconds (wall time is no measure on a shared machine).
int64_t ThreadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// The first effect of type t and its index (the stream key), or null.
const Effect* FindEffect(const Scene& s, EffectType t, size_t& index) {
  for (size_t e = 0; e < s.effects.size(); ++e)
    if (s.effects[e].type == t) {
      index = e;
      return &s.effects[e];
    }
  return nullptr;
}

Rng ViewStream(const Scene& s, size_t effect, uint64_t view, uint64_t purpose) {
  return Rng(HashKeys(s.seed, kOmniTag + effect, view, purpose));
}

uint8_t ToByte(double v) { return uint8_t(std::clamp(std::lround(v), 0L, 255L)); }

}  // namespace

std::vector<PathPose> CapturePath(const OmniCaptureSpec& spec) {
  const int rows =
      int(std::floor((spec.area_max[1] - spec.area_min[1]) / spec.row_spacing + 1e-9)) + 1;
  const int cols = int(std::floor((spec.area_max[0] - spec.area_min[0]) / spec.step + 1e-9)) + 1;
  std::vector<PathPose> out;
  out.reserve(size_t(rows) * size_t(cols));
  for (int r = 0; r < rows; ++r)
    for (int k = 0; k < cols; ++k) {
      int c = (r % 2 == 0) ? k : cols - 1 - k;
      PathPose p;
      p.position = {spec.area_min[0] + c * spec.step, spec.area_min[1] + r * spec.row_spacing,
                    spec.eye_height};
      p.heading = spec.heading_deg * kDeg;
      p.row = r;
      out.push_back(p);
    }
  return out;
}

double MeanNearestDistance(const std::vector<Vec3d>& positions) {
  const size_t n = positions.size();
  if (n < 2) return 0;
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return positions[a].x < positions[b].x; });
  double sum = 0;
  for (size_t i = 0; i < n; ++i) {
    const Vec3d& p = positions[order[i]];
    double best = kInf;
    // Sweep outwards in x until the x gap alone exceeds the best distance.
    for (size_t j = i + 1; j < n; ++j) {
      const Vec3d& q = positions[order[j]];
      if (q.x - p.x >= best) break;
      best = std::min(best, std::hypot(q.x - p.x, q.y - p.y));
    }
    for (size_t j = i; j-- > 0;) {
      const Vec3d& q = positions[order[j]];
      if (p.x - q.x >= best) break;
      best = std::min(best, std::hypot(q.x - p.x, q.y - p.y));
    }
    sum += best;
  }
  return sum / double(n);
}

OmniImage RenderOmni(const Scene& scene, const soi::OmniCamera& cam, const Vec3d& position,
                     double heading, int64_t view) {
  OmniImage out;
  out.image = image::Image(cam.width, cam.height);
  size_t ie = 0, ne = 0;
  const Effect* exposure = view >= 0 ? FindEffect(scene, EffectType::kExposure, ie) : nullptr;
  const Effect* noise = view >= 0 ? FindEffect(scene, EffectType::kSensorNoise, ne) : nullptr;
  if (exposure) {
    Rng g = ViewStream(scene, ie, uint64_t(view), 0);
    out.gain = exposure->gain_min + (exposure->gain_max - exposure->gain_min) * g.Uniform();
  }
  Rng rng = ViewStream(scene, ne, uint64_t(view < 0 ? 0 : view), 1);
  const Rgb8 bg = scene.background;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      uint8_t* px = out.image.at(x, y);
      px[3] = 255;
      auto dir = soi::Unproject(cam, {x + 0.5, y + 0.5});
      if (!dir) {
        px[0] = bg.r;
        px[1] = bg.g;
        px[2] = bg.b;
        continue;
      }
      Ray ray{position, soi::CameraToWorld(heading, *dir)};
      Hit h;
      Rgb8 c = bg;
      if (CastRay(scene.objects, ray, 0.0, kInf, h))
        c = scene.objects[size_t(h.object)].material.ColorAt(h);
      if (!exposure && !noise) {
        px[0] = c.r;
        px[1] = c.g;
        px[2] = c.b;
        continue;
      }
      double v[3] = {double(c.r), double(c.g), double(c.b)};
      for (int k = 0; k < 3; ++k) {
        v[k] *= out.gain;
        if (noise) v[k] += noise->sigma_rgb[size_t(k)] * rng.Gauss();
        px[k] = ToByte(v[k]);
      }
    }
  return out;
}

soi::Capture PlanCapture(const Scene& scene, const soi::OmniCamera& cam, size_t max_views) {
  soi::Capture cap;
  cap.camera = cam;
  cap.proxy = "proxy.ply";
  cap.fiducials = scene.fiducials;
  std::vector<PathPose> path = CapturePath(scene.omni);
  if (max_views > 0 && path.size() > max_views) path.resize(max_views);
  size_t ip = 0, ifd = 0;
  const Effect* pose_noise = FindEffect(scene, EffectType::kPoseNoise, ip);
  const Effect* fid_noise = FindEffect(scene, EffectType::kFiducialNoise, ifd);
  cap.views.resize(path.size());
  for (size_t i = 0; i < path.size(); ++i) {
    soi::CaptureView& v = cap.views[i];
    char name[32];
    std::snprintf(name, sizeof name, "images/%06zu.png", i);
    v.image = name;
    v.has_truth = true;
    v.true_position = path[i].position;
    v.true_heading = path[i].heading;
    v.position = v.true_position;
    v.heading = v.true_heading;
    if (pose_noise) {
      Rng g = ViewStream(scene, ip, i, 0);
      double nx = g.Gauss(), ny = g.Gauss(), nh = g.Gauss();
      v.position.x += pose_noise->sigma_x * nx;
      v.position.y += pose_noise->sigma_y * ny;
      v.heading += pose_noise->sigma_heading_deg * kDeg * nh;
    }
    Rng fg = ViewStream(scene, ifd, i, 0);
    for (const soi::Fiducial& f : scene.fiducials) {
      Vec3d d = f.position - v.true_position;
      double dist = core::Norm(d);
      if (!(dist > 1e-9)) continue;
      Vec3d dw = d / dist;
      auto px = soi::Project(cam, soi::WorldToCamera(v.true_heading, dw));
      if (!px) continue;
      // Occluded when a surface lies in front of the marker (markers sit on surfaces: 0.1 mm).
      Hit h;
      if (CastRay(scene.objects, Ray{v.true_position, dw}, 0.0, dist - 1e-4, h)) continue;
      soi::Observation o;
      o.fiducial = f.id;
      o.pixel = *px;
      if (fid_noise) {
        double gu = fg.Gauss(), gv = fg.Gauss();
        o.pixel.u += fid_noise->sigma * gu;
        o.pixel.v += fid_noise->sigma * gv;
      }
      v.observations.push_back(o);
    }
  }
  return cap;
}

std::vector<Triangle> ProxyTriangles(const Scene& scene, bool apply_error) {
  std::vector<Triangle> out;
  for (const Object& o : scene.objects) {
    auto t = o.shape->Tessellate(scene.omni.proxy_segments);
    out.insert(out.end(), t.begin(), t.end());
  }
  size_t ie = 0;
  const Effect* err = apply_error ? FindEffect(scene, EffectType::kProxyError, ie) : nullptr;
  if (!err || err->offset == 0) return out;
  const Vec3d centre{(scene.omni.area_min[0] + scene.omni.area_max[0]) / 2,
                     (scene.omni.area_min[1] + scene.omni.area_max[1]) / 2, scene.omni.eye_height};
  for (Triangle& t : out) {
    Vec3d n = core::Cross(t.b - t.a, t.c - t.a);
    double len = core::Norm(n);
    if (!(len > 0)) continue;  // degenerate: nothing to offset along
    n = n / len;
    if (core::Dot(n, centre - (t.a + t.b + t.c) / 3.0) < 0) n = n * -1.0;
    Vec3d off = n * err->offset;
    t.a += off;
    t.b += off;
    t.c += off;
  }
  return out;
}

core::Status WriteProxyPly(const std::string& path, const std::vector<Triangle>& tris) {
  static_assert(std::endian::native == std::endian::little, "PLY written little-endian");
  std::string b = "ply\nformat binary_little_endian 1.0\ncomment pointwall proxy mesh\n";
  b += "element vertex " + std::to_string(3 * tris.size()) + "\n";
  b += "property double x\nproperty double y\nproperty double z\n";
  b += "element face " + std::to_string(tris.size()) + "\n";
  b += "property list uchar int vertex_indices\nend_header\n";
  auto put = [&](const void* p, size_t n) { b.append(static_cast<const char*>(p), n); };
  for (const Triangle& t : tris)
    for (const Vec3d* v : {&t.a, &t.b, &t.c}) {
      double xyz[3] = {v->x, v->y, v->z};
      put(xyz, sizeof xyz);
    }
  for (size_t i = 0; i < tris.size(); ++i) {
    uint8_t three = 3;
    put(&three, 1);
    int32_t idx[3] = {int32_t(3 * i), int32_t(3 * i + 1), int32_t(3 * i + 2)};
    put(idx, sizeof idx);
  }
  return core::WriteFileAtomic(path, std::string_view(b.data(), b.size()));
}

core::Result<CaptureStats> SimulateCapture(const Scene& scene, const std::string& dir,
                                           const CaptureOptions& opt) {
  if (!scene.has_omni) return core::Fail(scene.path, ": no [omni_capture] section");
  CaptureStats st;
  st.camera = scene.omni.camera;
  if (opt.size > 0) st.camera.width = st.camera.height = opt.size;
  PW_TRY(soi::Validate(st.camera));
  st.threads = ThreadCount(opt.threads);
  auto t0 = Clock::now();
  soi::Capture cap = PlanCapture(scene, st.camera, opt.max_views);
  st.views = cap.views.size();
  if (st.views == 0) return core::Fail(scene.path, ": the capture path has no views");
  std::vector<Vec3d> truth;
  truth.reserve(st.views);
  for (const auto& v : cap.views) {
    truth.push_back(v.true_position);
    st.observations += v.observations.size();
  }
  st.mean_nearest_m = MeanNearestDistance(truth);
  st.area_m2 = (scene.omni.area_max[0] - scene.omni.area_min[0]) *
               (scene.omni.area_max[1] - scene.omni.area_min[1]);
  auto t1 = Clock::now();
  st.plan_seconds = Seconds(t0, t1);

  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "images", ec);
  if (ec) return core::Fail(dir, ": cannot create directory: ", ec.message());
  std::atomic<int64_t> render_ns{0}, write_ns{0};
  std::atomic<bool> failed{false};
  std::vector<core::Status> errors(st.views, core::Ok());
  const int n = int(st.views);
  ParallelFor(
      n, st.threads,
      [&](int i) {
        if (failed.load()) return;
        const soi::CaptureView& v = cap.views[size_t(i)];
        const int64_t a = ThreadCpuNs();
        OmniImage img = RenderOmni(scene, st.camera, v.true_position, v.true_heading, i);
        const int64_t b = ThreadCpuNs();
        auto s = image::WritePng((fs::path(dir) / v.image).string(), img.image);
        const int64_t c = ThreadCpuNs();
        render_ns += b - a;
        write_ns += c - b;
        if (!s.ok()) {
          errors[size_t(i)] = s;
          failed = true;
        }
      },
      [&](uint64_t d) {
        if (opt.progress) opt.progress({"rendering omnidirectional images", d, st.views, "images"});
      });
  for (const auto& e : errors) PW_TRY(e);
  auto t2 = Clock::now();
  st.image_seconds = Seconds(t1, t2);
  st.render_cpu_seconds = double(render_ns.load()) * 1e-9;
  st.write_cpu_seconds = double(write_ns.load()) * 1e-9;
  uint64_t per_image = 0;
  for (int y = 0; y < st.camera.height; ++y)
    for (int x = 0; x < st.camera.width; ++x)
      if (soi::Unproject(st.camera, {x + 0.5, y + 0.5})) ++per_image;
  st.rays = per_image * st.views;

  std::vector<Triangle> proxy = ProxyTriangles(scene, true);
  st.proxy_triangles = proxy.size();
  PW_TRY(WriteProxyPly((fs::path(dir) / cap.proxy).string(), proxy));
  auto t3 = Clock::now();
  st.proxy_seconds = Seconds(t2, t3);
  PW_TRY(soi::WriteCapture((fs::path(dir) / "capture.json").string(), cap));
  st.capture_file_seconds = Seconds(t3, Clock::now());
  return st;
}

}  // namespace pw::prep::sim
