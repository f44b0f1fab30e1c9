// Mesh colouring benchmark (docs/benchmarks-mesh-color.md, written by mesh_color_bench.sh): a
// textured room corner with a box, photographed at 640x480 by the simulator's ray caster from
// several views, coloured by mesh_color::ColorMesh with vertices only (the baseline), adaptive
// upsampling K = 1 and K = 2, and uniform R with about the same point counts. Prints a markdown
// table: points, PUR, PRR, colour error against the known surface colour, times (medians).
// With --accuracy: the colour accuracy of the blend against the single-rule baselines (closest
// view, smallest angle, plain mean) under exposure, pose and mesh errors (markdown and JSON).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "acquisition/geometry.h"
#include "mesh_color/mesh_color.h"

namespace {

using pw::core::Vec3d;
namespace mc = pw::mesh_color;
namespace sim = pw::prep::sim;

// The surface colour at p: stripes and a checker of 0.25 m with soft edges, so that the photos
// hold more detail than the mesh vertices.
std::array<double, 3> TrueColor(const Vec3d& p) {
  const double s = std::sin(9 * p.x + 2 * p.z) * std::cos(7 * p.y - p.z);
  const double c = std::tanh(4 * std::sin(12.566 * p.x) * std::sin(12.566 * p.y + 12.566 * p.z));
  return {128 + 90 * s, 128 + 70 * c, 128 + 50 * std::sin(5 * (p.x + p.y + p.z))};
}

// One planar rectangle of the scene, o + s u + t v for s, t in [0, 1]: the true surface.
struct Rect {
  Vec3d o, u, v;
};

struct Scene {
  pw::io::Mesh mesh;
  std::vector<sim::Object> objects;
  std::vector<Rect> rects;
};

void AddGrid(Scene& s, Vec3d o, Vec3d u, Vec3d v, int nu, int nv) {
  s.rects.push_back({o, u, v});
  const uint32_t base = uint32_t(s.mesh.vertices.size());
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i)
      s.mesh.vertices.push_back(o + u * (double(i) / nu) + v * (double(j) / nv));
  std::vector<sim::Triangle> tris;
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const uint32_t a = base + uint32_t(j * (nu + 1) + i), b = a + 1, c = a + uint32_t(nu + 1) + 1,
                     d = a + uint32_t(nu + 1);
      for (const auto& f : {std::array<uint32_t, 3>{a, b, c}, std::array<uint32_t, 3>{a, c, d}}) {
        s.mesh.faces.push_back(f);
        tris.push_back({s.mesh.vertices[f[0]], s.mesh.vertices[f[1]], s.mesh.vertices[f[2]]});
      }
    }
  sim::Object obj;
  obj.type = "mesh";
  obj.shape = sim::MakeMesh(tris, {});
  obj.bounds = obj.shape->Bounds();
  s.objects.push_back(std::move(obj));
}

Scene MakeScene(int n) {
  Scene s;
  AddGrid(s, {-2, 0, -2}, {4, 0, 0}, {0, 0, 4}, n, n);        // floor (y up)
  AddGrid(s, {-2, 0, -2}, {4, 0, 0}, {0, 2.5, 0}, n, n / 2);  // back wall
  AddGrid(s, {-2, 0, -2}, {0, 0, 4}, {0, 2.5, 0}, n, n / 2);  // left wall
  // A box 0.8 x 0.6 x 0.8 (five faces, 4 x 4 quads each).
  const Vec3d lo{-0.2, 0, -0.6};
  AddGrid(s, lo + Vec3d{0, 0, 0.8}, {0.8, 0, 0}, {0, 0.6, 0}, 4, 4);
  AddGrid(s, lo + Vec3d{0.8, 0, 0}, {0, 0, 0.8}, {0, 0.6, 0}, 4, 4);
  AddGrid(s, lo, {0, 0, 0.8}, {0, 0.6, 0}, 4, 4);
  AddGrid(s, lo, {0.8, 0, 0}, {0, 0.6, 0}, 4, 4);
  AddGrid(s, lo + Vec3d{0, 0.6, 0}, {0.8, 0, 0}, {0, 0, 0.8}, 4, 4);
  return s;
}

mc::View LookAt(const std::string& name, Vec3d eye, Vec3d target) {
  mc::View v;
  v.name = name;
  v.image = name + ".png";
  v.intrinsics.width = 640;
  v.intrinsics.height = 480;
  v.intrinsics.fx = v.intrinsics.fy = 525;
  v.intrinsics.cx = 319.5;
  v.intrinsics.cy = 239.5;
  const Vec3d z = pw::core::Normalized(target - eye);
  const Vec3d x = pw::core::Normalized(pw::core::Cross(Vec3d{0, -1, 0}, z));
  const Vec3d y = pw::core::Cross(z, x);
  for (int c = 0; c < 3; ++c) {
    v.pose.R(0, c) = x[c];
    v.pose.R(1, c) = y[c];
    v.pose.R(2, c) = z[c];
  }
  v.pose.t = -(v.pose.R * Eigen::Vector3d(eye.x, eye.y, eye.z));
  return v;
}

pw::image::Image Photograph(const Scene& s, const mc::View& v) {
  const pw::raster::Camera cam = mc::ToRasterCamera(v);
  const Vec3d eye = pw::raster::Centre(cam);
  pw::image::Image img(cam.width, cam.height);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const Vec3d dir = pw::core::Normalized(pw::raster::BackProject(cam, x, y, 1) - eye);
      sim::Hit h;
      uint8_t* p = img.at(x, y);
      p[3] = 255;
      if (!sim::CastRay(s.objects, {eye, dir}, 1e-9, 1e9, h)) continue;
      const auto c = TrueColor(eye + dir * h.t);
      for (int k = 0; k < 3; ++k) p[k] = uint8_t(std::lround(std::clamp(c[k], 0.0, 255.0)));
    }
  return img;
}

double MeanError(const mc::Output& o) {
  double sum = 0;
  size_t n = 0;
  for (size_t i = 0; i < o.points.size(); ++i) {
    if (!o.colored[i]) continue;
    const auto t = TrueColor(o.points.position[i]);
    const auto& c = o.points.color[i];
    sum += std::max(
        {std::abs(c.r / 257.0 - t[0]), std::abs(c.g / 257.0 - t[1]), std::abs(c.b / 257.0 - t[2])});
    ++n;
  }
  return n ? sum / double(n) : 0;
}

// CPU time of this thread (the machine may be shared: wall-clock times depend on its load).
double ThreadSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty()
             ? 0
             : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

// The nearest point of the true surface (the scene's rectangles) to p.
Vec3d OnSurface(const Scene& s, const Vec3d& p) {
  Vec3d best = p;
  double bd = HUGE_VAL;
  for (const Rect& r : s.rects) {
    const double a = std::clamp(pw::core::Dot(p - r.o, r.u) / pw::core::Dot(r.u, r.u), 0.0, 1.0);
    const double b = std::clamp(pw::core::Dot(p - r.o, r.v) / pw::core::Dot(r.v, r.v), 0.0, 1.0);
    const Vec3d q = r.o + r.u * a + r.v * b;
    const double d = pw::core::Norm(q - p);
    if (d < bd) bd = d, best = q;
  }
  return best;
}

double ChebyshevError(const pw::io::Rgb16& c, const std::array<double, 3>& t) {
  return std::max(
      {std::abs(c.r / 257.0 - t[0]), std::abs(c.g / 257.0 - t[1]), std::abs(c.b / 257.0 - t[2])});
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5))];
}

// A rotation by `deg` about a random axis and a shift of `metres` in a random direction,
// applied to the camera's pose (the world-to-camera R, t: the centre moves by the shift).
mc::View Perturb(mc::View v, double deg, double metres, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  Eigen::Vector3d axis(g(rng), g(rng), g(rng)), shift(g(rng), g(rng), g(rng));
  axis.normalize();
  shift.normalize();
  const Eigen::Matrix3d dR = Eigen::AngleAxisd(deg * M_PI / 180, axis).toRotationMatrix();
  const Eigen::Vector3d c = -(v.pose.R.transpose() * v.pose.t) + metres * shift;
  v.pose.R = v.pose.R * dR;
  v.pose.t = -(v.pose.R * c);
  return v;
}

// The colour-accuracy comparison: photos taken from the true poses with a per-view exposure
// factor, coloured from perturbed poses onto a noisy copy of the mesh, by each blending method.
// Errors are Chebyshev distances (0-255) against the true colour at the nearest true surface
// point. The seam metric is measured on the vertices-only colouring: over the mesh edges whose
// two vertices have different best views (the nearest camera that sees the vertex, by a depth
// test against that view's depth image of the true mesh), the mean Chebyshev distance between
// the colour step along the edge and the true step; a method that switches views there shows the
// views' exposure and pose differences as a jump.
int RunAccuracy(const Scene& scene, const std::vector<mc::View>& views, uint64_t seed,
                const std::string& json_path) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ex(0.85, 1.15);
  std::vector<double> exposure;
  std::vector<pw::image::Image> photos;
  for (const auto& v : views) {
    exposure.push_back(ex(rng));
    pw::image::Image img = Photograph(scene, v);
    for (size_t i = 0; i < img.rgba.size(); i += 4)
      for (int k = 0; k < 3; ++k)
        img.rgba[i + size_t(k)] =
            uint8_t(std::clamp(std::lround(img.rgba[i + size_t(k)] * exposure.back()), 0l, 255l));
    photos.push_back(std::move(img));
  }
  // Mesh noise: every vertex moves by N(0, 3 mm) per axis.
  pw::io::Mesh noisy = scene.mesh;
  std::normal_distribution<double> mn(0, 0.003);
  for (auto& p : noisy.vertices) p += Vec3d{mn(rng), mn(rng), mn(rng)};
  // Output order of the vertices-only colouring: first appearance in the faces (Upsample).
  std::vector<uint32_t> out_index(noisy.vertices.size(), UINT32_MAX);
  uint32_t next = 0;
  for (const auto& f : noisy.faces)
    for (uint32_t v : f)
      if (out_index[v] == UINT32_MAX) out_index[v] = next++;
  // Best view per (true) vertex.
  std::vector<int> best(scene.mesh.vertices.size(), -1);
  {
    std::vector<double> best_d(best.size(), HUGE_VAL);
    for (size_t k = 0; k < views.size(); ++k) {
      const pw::raster::Camera cam = mc::ToRasterCamera(views[k]);
      pw::raster::DepthBuffer buf;
      (void)pw::raster::RenderDepth(cam, scene.mesh.vertices, scene.mesh.faces, {}, buf);
      const Vec3d c = pw::raster::Centre(cam);
      for (size_t i = 0; i < best.size(); ++i) {
        double u, v, z;
        if (!pw::raster::Project(cam, scene.mesh.vertices[i], u, v, z)) continue;
        const int x = int(std::lround(u)), y = int(std::lround(v));
        if (x < 0 || y < 0 || x >= cam.width || y >= cam.height) continue;
        if (!(z <= buf.depth(x, y) * 1.01 + 1e-9)) continue;
        const double d = pw::core::Norm(scene.mesh.vertices[i] - c);
        if (d < best_d[i]) best_d[i] = d, best[i] = int(k);
      }
    }
  }
  using M = pw::reg::BlendOptions::Method;
  const std::pair<const char*, M> methods[] = {{"blend (median, reject, cos/d)", M::kBlend},
                                               {"closest view", M::kClosest},
                                               {"smallest angle", M::kSmallestAngle},
                                               {"plain mean", M::kMean}};
  nlohmann::json out = nlohmann::json::array();
  auto measure = [&](const std::vector<mc::View>& used, M m, bool upsample, double& median,
                     double& p95, double& above50, size_t& points, double& seam) {
    mc::Options o;
    o.upsample = upsample;
    o.blend.method = m;
    auto res = mc::ColorMesh(noisy, used, photos, o);
    if (!res.ok()) {
      std::fprintf(stderr, "mesh_color_bench: %s\n", res.error().message.c_str());
      std::exit(1);
    }
    std::vector<double> err;
    for (size_t i = 0; i < res->points.size(); ++i)
      if (res->colored[i])
        err.push_back(ChebyshevError(res->points.color[i],
                                     TrueColor(OnSurface(scene, res->points.position[i]))));
    median = Percentile(err, 0.5);
    p95 = Percentile(err, 0.95);
    above50 = double(std::count_if(err.begin(), err.end(), [](double e) { return e > 50; }));
    points = err.size();
    seam = 0;
    if (upsample) return;
    double sum = 0;
    size_t n = 0;
    for (const auto& f : noisy.faces)
      for (int e = 0; e < 3; ++e) {
        const uint32_t a = f[size_t(e)], b = f[size_t((e + 1) % 3)];
        if (best[a] < 0 || best[b] < 0 || best[a] == best[b]) continue;
        const size_t ia = out_index[a], ib = out_index[b];
        if (!res->colored[ia] || !res->colored[ib]) continue;
        const auto ta = TrueColor(OnSurface(scene, noisy.vertices[a]));
        const auto tb = TrueColor(OnSurface(scene, noisy.vertices[b]));
        const auto &ca = res->points.color[ia], &cb = res->points.color[ib];
        const double step[3] = {(ca.r - cb.r) / 257.0, (ca.g - cb.g) / 257.0,
                                (ca.b - cb.b) / 257.0};
        sum += std::max({std::abs(step[0] - (ta[0] - tb[0])), std::abs(step[1] - (ta[1] - tb[1])),
                         std::abs(step[2] - (ta[2] - tb[2]))});
        ++n;
      }
    seam = n ? sum / double(n) : 0;
  };
  std::printf(
      "| method | points | median error | p95 error | points with error > 50 | seam (vertices "
      "only) |\n|---|---|---|---|---|---|\n");
  std::mt19937_64 pose_rng(seed + 1);
  std::vector<mc::View> perturbed;
  for (const auto& v : views) perturbed.push_back(Perturb(v, 0.5, 0.01, pose_rng));
  for (const auto& [name, m] : methods) {
    double med, p95, above, seam, vmed, vp95, vabove;
    size_t n, vn;
    measure(perturbed, m, true, med, p95, above, n, seam);
    measure(perturbed, m, false, vmed, vp95, vabove, vn, seam);
    std::printf("| %s | %zu | %.2f | %.2f | %.0f (%.2f%%) | %.2f |\n", name, n, med, p95, above,
                100 * above / double(std::max<size_t>(n, 1)), seam);
    std::fflush(stdout);
    out.push_back({{"method", name},
                   {"pose_deg", 0.5},
                   {"pose_m", 0.01},
                   {"points", n},
                   {"median", med},
                   {"p95", p95},
                   {"above50", above},
                   {"seam", seam}});
  }
  // Error against pose noise (adaptive K = 1): 0 to 2 degrees with 2 cm per degree.
  std::printf("\nMedian error (0-255) against pose noise, adaptive K = 1:\n\n| pose noise |");
  for (const auto& [name, m] : methods) std::printf(" %s |", name);
  std::printf("\n|---|---|---|---|---|\n");
  for (double deg : {0.0, 0.25, 0.5, 1.0, 2.0}) {
    std::mt19937_64 r2(seed + 2);
    std::vector<mc::View> pv;
    for (const auto& v : views) pv.push_back(Perturb(v, deg, 0.02 * deg, r2));
    std::printf("| %.2f deg / %.1f cm |", deg, 2 * deg);
    for (const auto& [name, m] : methods) {
      double med, p95, above, seam;
      size_t n;
      measure(pv, m, true, med, p95, above, n, seam);
      std::printf(" %.2f |", med);
      out.push_back({{"method", name},
                     {"pose_deg", deg},
                     {"pose_m", 0.02 * deg},
                     {"points", n},
                     {"median", med},
                     {"p95", p95},
                     {"above50", above}});
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  std::printf("\nExposure factors per view:");
  for (double e : exposure) std::printf(" %.3f", e);
  std::printf("; mesh noise N(0, 3 mm) per axis; %zu faces, %zu views; seed %llu.\n",
              scene.mesh.faces.size(), views.size(), (unsigned long long)seed);
  if (!json_path.empty()) std::ofstream(json_path) << out.dump(1) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "mesh_color_bench: PUR/PRR and time of mesh colouring variants (markdown on stdout)"};
  int reps = 3, grid = 24, nviews = 6;
  std::string write_dir, json_path;
  bool accuracy = false;
  uint64_t seed = 7;
  app.add_option("--reps", reps, "repetitions (times are medians)")->capture_default_str();
  app.add_option("--grid", grid, "quads along a 4 m side of the room")->capture_default_str();
  app.add_option("--views", nviews, "views (2..8)")->capture_default_str();
  app.add_option("--write", write_dir,
                 "instead of benchmarking, write the scene to this folder: room.ply, the photos "
                 "(PNG) and views.json, the inputs of pw-prep mesh-color");
  app.add_flag("--accuracy", accuracy,
               "compare the blend with the closest-view, smallest-angle and mean baselines under "
               "exposure +-15%, pose error 0.5 deg / 1 cm and mesh noise 3 mm");
  app.add_option("--json", json_path, "--accuracy: also write the measurements as JSON here");
  app.add_option("--seed", seed, "--accuracy: random seed")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  nviews = std::clamp(nviews, 2, 8);
  const Scene scene = MakeScene(grid);
  const std::vector<mc::View> all = {LookAt("v0", {1.6, 1.5, 2.2}, {-0.5, 0.4, -1}),
                                     LookAt("v1", {-0.5, 1.2, 2.5}, {0, 0.3, -1}),
                                     LookAt("v2", {2.2, 0.8, 0.5}, {-1, 0.5, -1}),
                                     LookAt("v3", {0.8, 2.2, 1.8}, {0, 0, -0.5}),
                                     LookAt("v4", {-1.2, 1.6, 1.6}, {0.5, 0.3, -1}),
                                     LookAt("v5", {1.5, 0.5, 1.5}, {0, 0.3, -0.2}),
                                     LookAt("v6", {0.2, 1.9, 0.9}, {-0.5, 0.2, -1.5}),
                                     LookAt("v7", {-1.5, 0.9, 0.2}, {1, 0.5, -0.5})};
  const std::vector<mc::View> views(all.begin(), all.begin() + nviews);
  if (accuracy) return RunAccuracy(scene, views, seed, json_path);
  std::vector<pw::image::Image> imgs;
  const auto tp = std::chrono::steady_clock::now();
  for (const auto& v : views) imgs.push_back(Photograph(scene, v));
  const double photo_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - tp).count();
  std::fprintf(stderr, "mesh_color_bench: %zu faces, %zu views photographed in %.1f s\n",
               scene.mesh.faces.size(), views.size(), photo_s);

  if (!write_dir.empty()) {
    std::filesystem::create_directories(write_dir);
    std::FILE* f = std::fopen((write_dir + "/room.ply").c_str(), "w");
    if (!f)
      return std::fprintf(stderr, "mesh_color_bench: cannot write %s\n", write_dir.c_str()), 1;
    std::fprintf(f,
                 "ply\nformat ascii 1.0\nelement vertex %zu\nproperty double x\nproperty double y\n"
                 "property double z\nelement face %zu\nproperty list uchar int vertex_indices\n"
                 "end_header\n",
                 scene.mesh.vertices.size(), scene.mesh.faces.size());
    for (const auto& v : scene.mesh.vertices) std::fprintf(f, "%.17g %.17g %.17g\n", v.x, v.y, v.z);
    for (const auto& t : scene.mesh.faces) std::fprintf(f, "3 %u %u %u\n", t[0], t[1], t[2]);
    std::fclose(f);
    for (size_t k = 0; k < views.size(); ++k)
      if (auto st = pw::image::WritePng(write_dir + "/" + views[k].image, imgs[k]); !st.ok())
        return std::fprintf(stderr, "mesh_color_bench: %s\n", st.error().message.c_str()), 1;
    if (auto st = mc::WriteViews(write_dir + "/views.json", views); !st.ok())
      return std::fprintf(stderr, "mesh_color_bench: %s\n", st.error().message.c_str()), 1;
    std::fprintf(stderr, "mesh_color_bench: wrote %s/room.ply, views.json and %zu photos\n",
                 write_dir.c_str(), views.size());
    return 0;
  }
  struct Variant {
    std::string name;
    mc::Options o;
  };
  // CPU time of one 640x480 depth image of the whole mesh (median over views and repetitions).
  std::vector<double> depth_cpu;
  for (int r = 0; r < reps; ++r)
    for (const auto& v : views) {
      pw::raster::DepthBuffer buf;
      const double t = ThreadSeconds();
      (void)pw::raster::RenderDepth(mc::ToRasterCamera(v), scene.mesh.vertices, scene.mesh.faces,
                                    {}, buf);
      depth_cpu.push_back(1e3 * (ThreadSeconds() - t));
    }
  struct Times {
    double cpu_s = 0, wall_s = 0, depth_wall_ms = 0;
  };
  auto run = [&](const mc::Options& o, Times& t, mc::Output& keep) {
    std::vector<double> cpu, tot, dep;
    for (int r = 0; r < reps; ++r) {
      const double c0 = ThreadSeconds();
      auto res = mc::ColorMesh(scene.mesh, views, imgs, o);
      cpu.push_back(ThreadSeconds() - c0);
      if (!res.ok()) {
        std::fprintf(stderr, "mesh_color_bench: %s\n", res.error().message.c_str());
        std::exit(1);
      }
      tot.push_back(res->report.seconds);
      std::vector<double> per;
      for (const auto& v : res->report.views) per.push_back(v.depth_seconds * 1e3);
      dep.push_back(Median(per));
      keep = std::move(*res);
    }
    t.cpu_s = Median(cpu);
    t.wall_s = Median(tot);
    t.depth_wall_ms = Median(dep);
  };
  // Uniform R whose point count is nearest `target` (the mesh's own V, E, F give the count).
  auto uniform_for = [&](uint64_t target) {
    int best = 1;
    uint64_t best_d = UINT64_MAX;
    for (int r = 1; r <= 64; ++r) {
      mc::Options o;
      o.uniform_resolution = r;
      std::vector<int> res(scene.mesh.faces.size(), r);
      const auto s = mc::Upsample(scene.mesh.vertices, scene.mesh.faces, res);
      const uint64_t n = s.position.size();
      const uint64_t d = n > target ? n - target : target - n;
      if (d < best_d) best_d = d, best = r;
      if (n > target) break;  // counts grow with R: a finer R is only farther (and huge)
    }
    return best;
  };
  std::vector<Variant> variants;
  {
    mc::Options o;
    o.upsample = false;
    variants.push_back({"vertices only (baseline)", o});
    o.upsample = true;
    variants.push_back({"adaptive K = 1", o});
    o.density = 2;
    variants.push_back({"adaptive K = 2", o});
  }
  std::printf(
      "| variant | points | PUR | PRR | mean colour error (0-255) | CPU ms per view | wall ms per "
      "view | wall ms per depth image | R |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  std::vector<uint64_t> counts;
  auto row = [&](const std::string& name, const mc::Options& o) {
    Times t;
    mc::Output out;
    run(o, t, out);
    const auto& r = out.report;
    const std::string res = o.uniform_resolution > 0 ? std::to_string(o.uniform_resolution)
                                                     : "<= " + std::to_string(r.max_r);
    const double nv = double(views.size());
    std::printf("| %s | %zu | %.4f | %.4f | %.2f | %.1f | %.1f | %.1f | %s |\n", name.c_str(),
                out.points.size(), r.overall.pur(), r.overall.prr(), MeanError(out),
                1e3 * t.cpu_s / nv, 1e3 * t.wall_s / nv, t.depth_wall_ms, res.c_str());
    std::fflush(stdout);
    return uint64_t(out.points.size());
  };
  for (const auto& v : variants) counts.push_back(row(v.name, v.o));
  for (int k : {1, 2}) {
    mc::Options o;
    o.uniform_resolution = uniform_for(counts[size_t(k)]);
    row("uniform R, about the points of K = " + std::to_string(k), o);
  }
  std::printf(
      "\n%zu faces, %zu vertices, %zu views of 640x480, %d repetitions (times are medians).\n",
      scene.mesh.faces.size(), scene.mesh.vertices.size(), views.size(), reps);
  std::printf(
      "One 640x480 depth image of the whole mesh (`pw::raster::RenderDepth`): %.2f ms CPU.\n",
      Median(depth_cpu));
  return 0;
}
