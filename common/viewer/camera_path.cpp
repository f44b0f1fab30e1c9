#include "viewer/camera_path.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "core/file.h"
#include "core/format.h"

namespace pw::viewer {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

}  // namespace

PathKey CameraPath::Sample(double t) const {
  if (keys.size() == 1 || !(t > keys.front().time)) return keys.front();
  if (t >= keys.back().time) return keys.back();
  size_t lo = 0, hi = keys.size() - 1;
  while (hi - lo > 1) {
    size_t mid = (lo + hi) / 2;
    (keys[mid].time <= t ? lo : hi) = mid;
  }
  const PathKey& a = keys[lo];
  const PathKey& b = keys[hi];
  double u = (t - a.time) / (b.time - a.time);
  PathKey k;
  k.time = t;
  k.position = a.position + (b.position - a.position) * u;
  k.orientation = core::Slerp(a.orientation, b.orientation, u);
  k.fov_y = a.fov_y + (b.fov_y - a.fov_y) * u;
  return k;
}

core::View CameraPath::ViewAt(double t, double aspect, double near_plane, double far_plane) const {
  PathKey k = Sample(t);
  core::View v;
  v.position = k.position;
  v.orientation = k.orientation;
  v.fov_y = k.fov_y;
  v.aspect = aspect;
  v.near_plane = near_plane;
  v.far_plane = far_plane;
  return v;
}

std::vector<double> CameraPath::FrameTimes(double fps) const {
  std::vector<double> out;
  if (keys.empty() || !(fps > 0)) return out;
  double t0 = keys.front().time, d = duration();
  size_t n = size_t(std::floor(d * fps + 1e-9));
  for (size_t i = 0; i <= n; ++i) out.push_back(t0 + double(i) / fps);
  if (out.back() < keys.back().time - 1e-9) out.push_back(keys.back().time);
  return out;
}

core::Status Validate(CameraPath& path, const std::string& name) {
  if (path.keys.empty()) return core::Fail(name, ": the path has no keys");
  for (size_t i = 0; i < path.keys.size(); ++i) {
    PathKey& k = path.keys[i];
    std::string where = name + ": key " + std::to_string(i) + ": ";
    if (!std::isfinite(k.time)) return core::Fail(where, "time is not finite");
    if (i > 0 && !(k.time > path.keys[i - 1].time))
      return core::Fail(where, "time ", core::FormatNumber(k.time),
                        " is not after the previous key's ",
                        core::FormatNumber(path.keys[i - 1].time));
    if (!core::IsFinite(k.position)) return core::Fail(where, "position is not finite");
    const core::Quat& q = k.orientation;
    double n2 = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
    if (!std::isfinite(n2) || n2 < 1e-12)
      return core::Fail(where, "orientation is zero or not finite");
    k.orientation = core::Normalized(q);
    if (!(k.fov_y > 0 && k.fov_y < std::numbers::pi))
      return core::Fail(where, "field of view ", core::FormatNumber(k.fov_y / kDeg),
                        " degrees is outside (0, 180)");
  }
  return core::Ok();
}

core::Result<CameraPath> ParseCameraPath(const std::string& text, const std::string& name) {
  CameraPath path;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    // Split on spaces and tabs.
    std::vector<std::string> tok;
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      size_t j = i;
      while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
      if (j > i) tok.push_back(line.substr(i, j - i));
      i = j;
    }
    if (tok.empty()) continue;
    std::string where = name + ":" + std::to_string(lineno) + ": ";
    if (!header) {
      if (tok.size() != 2 || tok[0] != kCameraPathMagic)
        return core::Fail(where, "not a camera path (expected \"", kCameraPathMagic, " ",
                          std::to_string(kCameraPathVersion), "\" first)");
      if (tok[1] != std::to_string(kCameraPathVersion))
        return core::Fail(where, "camera path version ", tok[1], " is not supported (only ",
                          std::to_string(kCameraPathVersion), ")");
      header = true;
      continue;
    }
    if (tok.size() != 9)
      return core::Fail(where, "expected 9 numbers (t px py pz qw qx qy qz fov_deg), found ",
                        std::to_string(tok.size()));
    double v[9];
    for (int k = 0; k < 9; ++k) {
      const char* b = tok[size_t(k)].data();
      const char* e = b + tok[size_t(k)].size();
      auto r = std::from_chars(b, e, v[k]);
      if (r.ec != std::errc() || r.ptr != e)
        return core::Fail(where, "field ", std::to_string(k + 1), " \"", tok[size_t(k)],
                          "\" is not a number");
    }
    PathKey key;
    key.time = v[0];
    key.position = {v[1], v[2], v[3]};
    key.orientation = {v[4], v[5], v[6], v[7]};
    key.fov_y = v[8] * kDeg;
    path.keys.push_back(key);
  }
  if (!header) return core::Fail(name, ": empty file (not a camera path)");
  PW_TRY(Validate(path, name));
  return path;
}

std::string FormatCameraPath(const CameraPath& path) {
  std::string s = std::string(kCameraPathMagic) + " " + std::to_string(kCameraPathVersion) + "\n";
  s += "# time_s px py pz qw qx qy qz fov_y_deg\n";
  for (const PathKey& k : path.keys) {
    const double f[9] = {k.time,          k.position.x,    k.position.y,
                         k.position.z,    k.orientation.w, k.orientation.x,
                         k.orientation.y, k.orientation.z, k.fov_y / kDeg};
    for (int i = 0; i < 9; ++i) {
      if (i) s += ' ';
      s += core::FormatNumber(f[i]);
    }
    s += '\n';
  }
  return s;
}

core::Result<CameraPath> ReadCameraPath(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return core::Fail(file, ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return core::Fail(file, ": read error");
  return ParseCameraPath(ss.str(), file);
}

core::Status WriteCameraPath(const std::string& file, const CameraPath& path) {
  return core::WriteFileAtomic(file, FormatCameraPath(path));
}

PathKey OrbitKey(const core::Vec3d& center, double radius, double height, double angle,
                 double fov_y) {
  PathKey k;
  k.position = center + core::Vec3d{radius * std::cos(angle), radius * std::sin(angle), height};
  k.orientation = core::LookRotation(center - k.position, {0, 0, 1});
  k.fov_y = fov_y;
  return k;
}

core::Result<CameraPath> OrbitPath(const core::Box3d& bounds, int frames, double fps,
                                   double fov_y) {
  if (frames < 1)
    return core::Fail("orbit: frame count ", std::to_string(frames), " must be at least 1");
  if (!(fps > 0)) return core::Fail("orbit: frame rate must be positive");
  if (bounds.empty() || !core::IsFinite(bounds.min) || !core::IsFinite(bounds.max))
    return core::Fail("orbit: the model bounds are empty");
  core::Vec3d c = bounds.center(), s = bounds.size();
  double radius = 1.25 * 0.5 * std::hypot(s.x, s.y);
  if (!(radius > 0)) radius = std::max(1.0, s.z);
  double z = bounds.min.z + std::min(1.7, 0.5 * s.z);
  CameraPath p;
  for (int i = 0; i <= frames; ++i) {
    double a = 2 * std::numbers::pi * double(i % frames) / double(frames);
    PathKey k = OrbitKey({c.x, c.y, z}, radius, 0, a, fov_y);
    k.time = double(i) / fps;
    p.keys.push_back(k);
  }
  return p;
}

void PathRecorder::Add(double time, const core::View& view) {
  if (!path_.keys.empty() && !(time > path_.keys.back().time)) return;
  if (!std::isfinite(time) || !core::IsFinite(view.position)) return;
  PathKey k;
  k.time = time;
  k.position = view.position;
  k.orientation = core::Normalized(view.orientation);
  k.fov_y = view.fov_y;
  path_.keys.push_back(k);
}

}  // namespace pw::viewer
