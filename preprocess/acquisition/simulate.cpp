#include "acquisition/simulate.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <thread>

#include "acquisition/parallel.h"
#include "acquisition/rng.h"

namespace pw::prep::sim {

using core::Vec3d;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Vec3d RotatePose(const io::Pose& p, const Vec3d& v) {
  return core::Rotate(core::Quat{p.qw, p.qx, p.qy, p.qz}, v);
}

// Stream keys: effect index and purpose keep streams independent of each other.
Rng StreamFor(const Scene& s, size_t effect, size_t station, int strip) {
  return Rng(HashKeys(s.seed, 0x5EED0000ull + effect, station, uint64_t(strip)));
}

struct GridCell {
  double t = kNaN;  // true range; NaN: no sample
  uint16_t object = 0;
  uint8_t intensity = 0;
  Rgb8 color;
};

}  // namespace

Vec3d TruePosition(const io::Pose& pose, const TruthSample& t) {
  io::RtpiSample s;
  s.r = t.r;
  s.theta = t.theta;
  s.phi = t.phi;
  return io::PoseApply(pose, io::RtpiToLocal(s));
}

static StationResult ScanStation(const Scene& scene, size_t si, int threads,
                                 const core::ProgressFn& progress) {
  const Station& st = scene.stations[si];
  StationResult out;
  const int nh = st.strips(), nv = st.samples_per_strip();
  out.scan.name = st.name;
  out.scan.pose = st.pose;
  out.scan.strips.resize(size_t(nh));
  out.truth.resize(size_t(nh));
  out.rays = uint64_t(nh) * uint64_t(nv);
  std::vector<GridCell> grid(size_t(nh) * size_t(nv));
  std::vector<double> phis(static_cast<size_t>(nv));
  for (int k = 0; k < nv; ++k) phis[size_t(k)] = st.Phi(k);

  // Pass 1: the exact first hit of every ray.
  auto tick1 = [&](uint64_t d) {
    if (progress) progress({"scanning " + st.name, d * uint64_t(nv), out.rays, "rays"});
  };
  ParallelFor(
      nh, threads,
      [&](int j) {
        const double theta = st.Theta(j);
        for (int k = 0; k < nv; ++k) {
          io::RtpiSample unit;
          unit.r = 1;
          unit.theta = theta;
          unit.phi = phis[size_t(k)];
          Ray ray{st.pose.t, RotatePose(st.pose, io::RtpiToLocal(unit))};
          Hit h;
          if (!CastRay(scene.objects, ray, 0.0, std::numeric_limits<double>::infinity(), h))
            continue;
          if (h.t < st.min_range || h.t > st.max_range) continue;
          GridCell& c = grid[size_t(j) * nv + k];
          c.t = h.t;
          c.object = uint16_t(h.object);
          c.intensity = uint8_t(scene.objects[size_t(h.object)].material.IntensityAt(h));
          c.color = scene.objects[size_t(h.object)].material.ColorAt(h);
        }
      },
      tick1);

  // Effects in a fixed order (docs/formats/scene.md): range_limits, dropout, mixed_pixels,
  // intensity_bias, range_noise, intensity_noise.
  const EffectType order[] = {EffectType::kRangeLimits, EffectType::kDropout,
                              EffectType::kMixedPixels, EffectType::kIntensityBias,
                              EffectType::kRangeNoise,  EffectType::kIntensityNoise};
  std::vector<size_t> active;  // effect indices in application order
  for (EffectType t : order)
    for (size_t e = 0; e < scene.effects.size(); ++e)
      if (scene.effects[e].type == t &&
          scene.effects[e].AppliesTo(scene.effects[e].stations, st.name))
        active.push_back(e);
  const bool wrap = st.hfov_deg >= 360 - 0.5 * st.h_step_deg;
  const size_t nhs = static_cast<size_t>(nh);
  std::vector<uint64_t> dropped(nhs), beyond(nhs), mixed(nhs), nonpos(nhs);

  ParallelFor(nh, threads,
              [&](int j) {
                std::vector<Rng> rngs;
                rngs.reserve(active.size());
                for (size_t e : active) rngs.push_back(StreamFor(scene, e, si, j));
                const double theta = st.Theta(j);
                auto& samples = out.scan.strips[size_t(j)].samples;
                auto& truth = out.truth[size_t(j)];
                for (int k = 0; k < nv; ++k) {
                  const GridCell& c = grid[size_t(j) * nv + k];
                  // Every stream draws the same number of values per ray whatever happens, so that
                  // one effect's outcome never shifts another's random numbers.
                  double u_drop[16] = {}, u_mix[16] = {}, u_w[16] = {}, g[16] = {};
                  for (size_t a = 0; a < active.size() && a < 16; ++a) {
                    u_drop[a] = rngs[a].Uniform();
                    u_mix[a] = rngs[a].Uniform();
                    u_w[a] = rngs[a].Uniform();
                    g[a] = rngs[a].Gauss();
                  }
                  if (std::isnan(c.t)) continue;
                  const std::string& obj = scene.objects[c.object].name;
                  double r = c.t;
                  int inten = c.intensity;
                  uint16_t flags = 0;
                  bool keep = true;
                  for (size_t a = 0; a < active.size() && keep; ++a) {
                    const Effect& e = scene.effects[active[a]];
                    if (!e.AppliesTo(e.objects, obj)) continue;
                    switch (e.type) {
                      case EffectType::kRangeLimits: {
                        double reach = e.dark_max_range +
                                       (st.max_range - e.dark_max_range) * c.intensity / 255.0;
                        if (c.t > reach) {
                          keep = false;
                          ++beyond[size_t(j)];
                        }
                        break;
                      }
                      case EffectType::kDropout:
                        if (u_drop[a] < e.rate ||
                            (e.below_intensity >= 0 && c.intensity < e.below_intensity)) {
                          keep = false;
                          ++dropped[size_t(j)];
                        }
                        break;
                      case EffectType::kMixedPixels: {
                        // The neighbour (in the scan grid) with the largest range jump.
                        double best = 0, rn = 0;
                        auto consider = [&](int jj, int kk) {
                          if (kk < 0 || kk >= nv) return;
                          if (jj < 0 || jj >= nh) {
                            if (!wrap) return;
                            jj = (jj + nh) % nh;
                          }
                          double t2 = grid[size_t(jj) * nv + kk].t;
                          if (std::isnan(t2)) return;
                          if (std::abs(t2 - c.t) > best) {
                            best = std::abs(t2 - c.t);
                            rn = t2;
                          }
                        };
                        consider(j - 1, k);
                        consider(j + 1, k);
                        consider(j, k - 1);
                        consider(j, k + 1);
                        if (best > e.min_gap && u_mix[a] < e.probability) {
                          r += u_w[a] * e.max_weight * (rn - c.t);
                          flags |= kFlagMixed;
                          ++mixed[size_t(j)];
                        }
                        break;
                      }
                      case EffectType::kIntensityBias:
                        r += e.Bias(c.intensity);
                        flags |= kFlagBiased;
                        break;
                      case EffectType::kRangeNoise: {
                        double sigma = (e.sigma >= 0 ? e.sigma : st.accuracy) + e.sigma_per_m * c.t;
                        r += sigma * g[a];
                        flags |= kFlagRangeNoise;
                        break;
                      }
                      case EffectType::kIntensityNoise:
                        inten = std::clamp(int(std::lround(inten + e.sigma * g[a])), 0, 255);
                        flags |= kFlagIntensityNoise;
                        break;
                      default:
                        break;
                    }
                  }
                  if (!keep) continue;
                  if (!(r > 0)) {
                    ++nonpos[size_t(j)];
                    continue;
                  }
                  io::RtpiSample s;
                  s.r = r;
                  s.theta = theta;
                  s.phi = phis[size_t(k)];
                  s.intensity = float(inten) / 255.0f;
                  samples.push_back(s);
                  TruthSample t;
                  t.r = c.t;
                  t.theta = theta;
                  t.phi = phis[size_t(k)];
                  t.object = c.object;
                  t.flags = flags;
                  t.intensity = c.intensity;
                  t.color = c.color;
                  truth.push_back(t);
                }
              },
              {});
  for (int j = 0; j < nh; ++j) {
    out.dropped += dropped[size_t(j)];
    out.beyond_reach += beyond[size_t(j)];
    out.mixed += mixed[size_t(j)];
    out.nonpositive += nonpos[size_t(j)];
  }
  for (const auto& c : grid)
    if (!std::isnan(c.t)) ++out.hits;
  return out;
}

PhotoResult RenderPhoto(const Scene& scene, const Camera& cam, int threads) {
  PhotoResult p;
  p.camera = cam;
  const Effect* dist = nullptr;
  const Effect* vig = nullptr;
  for (const auto& e : scene.effects) {
    if (!e.AppliesTo(e.cameras, cam.name)) continue;
    if (e.type == EffectType::kLensDistortion && !dist) dist = &e;
    if (e.type == EffectType::kVignetting && !vig) vig = &e;
  }
  if (dist) {
    if (dist->override_k) {
      p.camera.k1 = dist->k1;
      p.camera.k2 = dist->k2;
      p.camera.k3 = dist->k3;
    }
    p.distorted = p.camera.k1 != 0 || p.camera.k2 != 0 || p.camera.k3 != 0;
  }
  if (!p.distorted) p.camera.k1 = p.camera.k2 = p.camera.k3 = 0;
  p.vignetting = vig ? vig->strength : 0.0;
  const Camera& c = p.camera;
  p.image = image::Image(c.width, c.height);
  double rho2_max = 0;
  for (double x : {0.0, double(c.width - 1)})
    for (double y : {0.0, double(c.height - 1)})
      rho2_max = std::max(rho2_max, (x - c.cx) * (x - c.cx) + (y - c.cy) * (y - c.cy));
  std::vector<uint64_t> unresolved(size_t(c.height));
  ParallelFor(
      c.height, ThreadCount(threads),
      [&](int y) {
        for (int x = 0; x < c.width; ++x) {
          uint8_t* px = p.image.at(x, y);
          double xn = (x - c.cx) / c.fx, yn = (y - c.cy) / c.fy;
          Rgb8 col = scene.background;
          bool ok = true;
          if (p.distorted) ok = Undistort(c.k1, c.k2, c.k3, xn, yn, xn, yn);
          if (ok) {
            Ray ray{c.position, CameraToWorldDir(c, xn, yn)};
            Hit h;
            if (CastRay(scene.objects, ray, 0.0, std::numeric_limits<double>::infinity(), h))
              col = scene.objects[size_t(h.object)].material.ColorAt(h);
          } else {
            ++unresolved[size_t(y)];
          }
          if (p.vignetting > 0 && rho2_max > 0) {
            double f =
                1 - p.vignetting * ((x - c.cx) * (x - c.cx) + (y - c.cy) * (y - c.cy)) / rho2_max;
            col = {uint8_t(std::lround(col.r * f)), uint8_t(std::lround(col.g * f)),
                   uint8_t(std::lround(col.b * f))};
          }
          px[0] = col.r;
          px[1] = col.g;
          px[2] = col.b;
          px[3] = 255;
        }
      },
      {});
  for (auto u : unresolved) p.unresolved += u;
  return p;
}

core::Result<SimulationResult> Simulate(const Scene& scene, const SimulateOptions& opt) {
  SimulationResult r;
  const int threads = ThreadCount(opt.threads);
  auto t0 = std::chrono::steady_clock::now();
  for (size_t s = 0; s < scene.stations.size(); ++s)
    r.stations.push_back(ScanStation(scene, s, threads, opt.progress));
  auto t1 = std::chrono::steady_clock::now();
  if (opt.photos)
    for (size_t c = 0; c < scene.cameras.size(); ++c) {
      if (opt.progress) opt.progress({"photographing", c, scene.cameras.size(), "photos"});
      r.photos.push_back(RenderPhoto(scene, scene.cameras[c], threads));
    }
  if (opt.progress && opt.photos && !scene.cameras.empty())
    opt.progress({"photographing", scene.cameras.size(), scene.cameras.size(), "photos"});
  auto t2 = std::chrono::steady_clock::now();
  r.scan_seconds = std::chrono::duration<double>(t1 - t0).count();
  r.photo_seconds = std::chrono::duration<double>(t2 - t1).count();
  return r;
}

// ---- Truth file ----

namespace {

constexpr char kTruthMagic[8] = {'P', 'W', 'T', 'R', 'U', 'T', 'H', '\0'};
constexpr uint32_t kTruthVersion = 1;
constexpr uint32_t kTruthRecord = 32;

template <class T>
void Put(std::string& b, T v) {
  char tmp[sizeof(T)];
  std::memcpy(tmp, &v, sizeof(T));
  b.append(tmp, sizeof(T));
}

template <class T>
T Get(const std::string& b, size_t off) {
  T v;
  std::memcpy(&v, b.data() + off, sizeof(T));
  return v;
}

}  // namespace

core::Status WriteTruth(const std::string& path, const StationResult& s) {
  static_assert(std::endian::native == std::endian::little, "truth files are little-endian");
  std::string b;
  b.append(kTruthMagic, 8);
  Put<uint32_t>(b, kTruthVersion);
  Put<uint32_t>(b, kTruthRecord);
  uint64_t total = 0;
  for (const auto& t : s.truth) total += t.size();
  Put<uint64_t>(b, uint64_t(s.truth.size()));
  Put<uint64_t>(b, total);
  for (const auto& t : s.truth) Put<uint32_t>(b, uint32_t(t.size()));
  for (const auto& strip : s.truth)
    for (const auto& t : strip) {
      Put<double>(b, t.r);
      Put<double>(b, t.theta);
      Put<double>(b, t.phi);
      Put<uint16_t>(b, t.object);
      Put<uint16_t>(b, t.flags);
      Put<uint8_t>(b, t.intensity);
      Put<uint8_t>(b, t.color.r);
      Put<uint8_t>(b, t.color.g);
      Put<uint8_t>(b, t.color.b);
    }
  std::ofstream f(path, std::ios::binary);
  if (!f) return core::Fail(path, ": cannot open for writing");
  f.write(b.data(), std::streamsize(b.size()));
  f.close();
  if (!f) return core::Fail(path, ": write failed");
  return core::Ok();
}

core::Result<std::vector<std::vector<TruthSample>>> ReadTruth(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return core::Fail(path, ": cannot open");
  std::string b((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (b.size() < 32)
    return core::Fail(path, ": offset 0: truncated header (", std::to_string(b.size()), " bytes)");
  if (std::memcmp(b.data(), kTruthMagic, 8) != 0)
    return core::Fail(path, ": offset 0: not a truth file (bad magic)");
  uint32_t ver = Get<uint32_t>(b, 8), rec = Get<uint32_t>(b, 12);
  if (ver != kTruthVersion)
    return core::Fail(path, ": offset 8: unsupported version ", std::to_string(ver));
  if (rec != kTruthRecord)
    return core::Fail(path, ": offset 12: record size ", std::to_string(rec), ", expected 32");
  uint64_t strips = Get<uint64_t>(b, 16), total = Get<uint64_t>(b, 24);
  if (strips > (b.size() - 32) / 4)
    return core::Fail(path, ": offset 16: ", std::to_string(strips),
                      " strips do not fit in the file");
  size_t off = 32;
  std::vector<uint32_t> counts(strips);
  uint64_t sum = 0;
  for (auto& c : counts) {
    c = Get<uint32_t>(b, off);
    off += 4;
    sum += c;
  }
  if (sum != total)
    return core::Fail(path, ": strip counts sum to ", std::to_string(sum), " but the header says ",
                      std::to_string(total));
  if (total > (b.size() - off) / kTruthRecord || off + total * kTruthRecord != b.size())
    return core::Fail(path, ": ", std::to_string(total), " records need ",
                      std::to_string(off + total * kTruthRecord), " bytes, the file has ",
                      std::to_string(b.size()));
  std::vector<std::vector<TruthSample>> out(strips);
  for (size_t j = 0; j < strips; ++j) {
    out[j].resize(counts[j]);
    for (auto& t : out[j]) {
      t.r = Get<double>(b, off);
      t.theta = Get<double>(b, off + 8);
      t.phi = Get<double>(b, off + 16);
      t.object = Get<uint16_t>(b, off + 24);
      t.flags = Get<uint16_t>(b, off + 26);
      t.intensity = Get<uint8_t>(b, off + 28);
      t.color = {Get<uint8_t>(b, off + 29), Get<uint8_t>(b, off + 30), Get<uint8_t>(b, off + 31)};
      if (!std::isfinite(t.r) || !std::isfinite(t.theta) || !std::isfinite(t.phi))
        return core::Fail(path, ": offset ", std::to_string(off), ": non-finite value");
      off += kTruthRecord;
    }
  }
  return out;
}

// ---- Ground truth JSON ----

std::string GroundTruthJson(const Scene& scene, const SimulationResult& r) {
  using nlohmann::json;
  json j;
  j["format"] = "pointwall-ground-truth";
  j["version"] = 1;
  j["scene"] = scene.name;
  j["scene_file"] = std::filesystem::path(scene.path).filename().string();
  j["seed"] = scene.seed;
  json effects = json::array();
  for (const auto& e : scene.effects) {
    json x;
    x["type"] = ToString(e.type);
    if (!e.objects.empty()) x["objects"] = e.objects;
    if (!e.stations.empty()) x["stations"] = e.stations;
    if (!e.cameras.empty()) x["cameras"] = e.cameras;
    switch (e.type) {
      case EffectType::kRangeNoise:
        x["sigma"] = e.sigma;
        x["sigma_per_m"] = e.sigma_per_m;
        break;
      case EffectType::kIntensityBias: {
        json tab = json::array();
        for (int i = 0; i < 256; ++i) tab.push_back(e.Bias(i));
        x["bias_per_intensity"] = tab;
        break;
      }
      case EffectType::kIntensityNoise:
        x["sigma"] = e.sigma;
        break;
      case EffectType::kMixedPixels:
        x["probability"] = e.probability;
        x["min_gap"] = e.min_gap;
        x["max_weight"] = e.max_weight;
        break;
      case EffectType::kDropout:
        x["rate"] = e.rate;
        x["below_intensity"] = e.below_intensity;
        break;
      case EffectType::kRangeLimits:
        x["dark_max_range"] = e.dark_max_range;
        break;
      case EffectType::kLensDistortion:
        break;
      case EffectType::kVignetting:
        x["strength"] = e.strength;
        break;
      case EffectType::kSensorNoise:
        x["sigma"] = {e.sigma_rgb[0], e.sigma_rgb[1], e.sigma_rgb[2]};
        break;
      case EffectType::kPoseNoise:
        x["sigma_x"] = e.sigma_x;
        x["sigma_y"] = e.sigma_y;
        x["sigma_heading_deg"] = e.sigma_heading_deg;
        break;
      case EffectType::kExposure:
        x["gain_min"] = e.gain_min;
        x["gain_max"] = e.gain_max;
        break;
      case EffectType::kFiducialNoise:
        x["sigma"] = e.sigma;
        break;
      case EffectType::kProxyError:
        x["offset"] = e.offset;
        break;
    }
    effects.push_back(x);
  }
  j["effects"] = effects;
  json objs = json::array();
  for (size_t i = 0; i < scene.objects.size(); ++i)
    objs.push_back({{"id", i}, {"name", scene.objects[i].name}, {"type", scene.objects[i].type}});
  j["objects"] = objs;
  json stations = json::array();
  for (size_t i = 0; i < r.stations.size(); ++i) {
    const Station& s = scene.stations[i];
    const StationResult& sr = r.stations[i];
    json x;
    x["name"] = s.name;
    x["scan_file"] = s.name + ".rtpi";
    x["truth_file"] = s.name + ".truth";
    x["pose"] = {{"position", {s.pose.t.x, s.pose.t.y, s.pose.t.z}},
                 {"quaternion_wxyz", {s.pose.qw, s.pose.qx, s.pose.qy, s.pose.qz}}};
    x["preset"] = s.preset;
    x["hfov_deg"] = s.hfov_deg;
    x["vfov_deg"] = s.vfov_deg;
    x["theta_center_deg"] = s.theta_center_deg;
    x["phi_center_deg"] = s.phi_center_deg;
    x["h_step_deg"] = s.h_step_deg;
    x["v_step_deg"] = s.v_step_deg;
    x["strips"] = s.strips();
    x["samples_per_strip"] = s.samples_per_strip();
    x["min_range"] = s.min_range;
    x["max_range"] = s.max_range;
    x["accuracy"] = s.accuracy;
    x["rays"] = sr.rays;
    x["hits"] = sr.hits;
    x["points"] = sr.scan.point_count();
    x["dropped"] = sr.dropped;
    x["beyond_reach"] = sr.beyond_reach;
    x["mixed"] = sr.mixed;
    x["nonpositive"] = sr.nonpositive;
    stations.push_back(x);
  }
  j["stations"] = stations;
  json cams = json::array();
  for (const auto& p : r.photos) {
    const Camera& c = p.camera;
    json x;
    x["name"] = c.name;
    x["image_file"] = c.name + ".png";
    x["width"] = c.width;
    x["height"] = c.height;
    x["fx"] = c.fx;
    x["fy"] = c.fy;
    x["cx"] = c.cx;
    x["cy"] = c.cy;
    x["k1"] = c.k1;
    x["k2"] = c.k2;
    x["k3"] = c.k3;
    x["distortion_applied"] = p.distorted;
    x["vignetting_strength"] = p.vignetting;
    x["unresolved_pixels"] = p.unresolved;
    x["camera_to_world"] = {
        {"position", {c.position.x, c.position.y, c.position.z}},
        {"quaternion_wxyz", {c.orientation.w, c.orientation.x, c.orientation.y, c.orientation.z}}};
    // World -> camera (OpenCV): X_cam = R * X_world + t.
    core::Quat inv{c.orientation.w, -c.orientation.x, -c.orientation.y, -c.orientation.z};
    Vec3d e[3] = {core::Rotate(inv, {1, 0, 0}), core::Rotate(inv, {0, 1, 0}),
                  core::Rotate(inv, {0, 0, 1})};
    json R = json::array();
    for (int row = 0; row < 3; ++row) R.push_back({e[0][row], e[1][row], e[2][row]});
    Vec3d t = -core::Rotate(inv, c.position);
    x["world_to_camera"] = {{"R", R}, {"t", {t.x, t.y, t.z}}};
    cams.push_back(x);
  }
  j["cameras"] = cams;
  j["timing"] = {{"scan_seconds", r.scan_seconds}, {"photo_seconds", r.photo_seconds}};
  return j.dump(2) + "\n";
}

core::Status WriteSimulation(const Scene& scene, const SimulationResult& r,
                             const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return core::Fail(dir, ": cannot create directory: ", ec.message());
  auto path = [&](const std::string& f) { return (std::filesystem::path(dir) / f).string(); };
  for (const auto& s : r.stations) {
    PW_TRY(io::WriteRtpi(path(s.scan.name + ".rtpi"), s.scan));
    PW_TRY(WriteTruth(path(s.scan.name + ".truth"), s));
  }
  for (const auto& p : r.photos) PW_TRY(image::WritePng(path(p.camera.name + ".png"), p.image));
  std::ofstream f(path("ground-truth.json"), std::ios::binary);
  if (!f) return core::Fail(path("ground-truth.json"), ": cannot open for writing");
  std::string js = GroundTruthJson(scene, r);
  f.write(js.data(), std::streamsize(js.size()));
  f.close();
  if (!f) return core::Fail(path("ground-truth.json"), ": write failed");
  return core::Ok();
}

}  // namespace pw::prep::sim
