#include "acquisition/scene.h"

#include <toml++/toml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "io/mesh.h"

namespace pw::prep::sim {

using core::Vec3d;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr double kPi = 3.14159265358979323846;

// Reads one TOML table with type checks, remembers the keys it used and rejects the others.
class Fields {
 public:
  Fields(const toml::table& t, std::string where) : t_(t), where_(std::move(where)) {}

  core::Error Err(const std::string& key, const std::string& what) const {
    const toml::node* n = t_.get(key);
    auto src = n ? n->source() : t_.source();
    return core::Fail(where_, " (line ", std::to_string(src.begin.line),
                      "): ", key.empty() ? "" : "'" + key + "': ", what);
  }
  bool Has(const std::string& key) {
    used_.insert(key);
    return t_.get(key) != nullptr;
  }
  core::Status Double(const std::string& key, double& out) {
    if (!Has(key)) return core::Ok();
    auto v = t_.get(key)->value<double>();
    if (!v || !std::isfinite(*v)) return Err(key, "expected a finite number");
    out = *v;
    return core::Ok();
  }
  core::Status Int(const std::string& key, int64_t& out) {
    if (!Has(key)) return core::Ok();
    const toml::node* n = t_.get(key);
    if (!n->is_integer()) return Err(key, "expected an integer");
    out = n->value<int64_t>().value();
    return core::Ok();
  }
  core::Status Bool(const std::string& key, bool& out) {
    if (!Has(key)) return core::Ok();
    auto v = t_.get(key)->value<bool>();
    if (!v) return Err(key, "expected true or false");
    out = *v;
    return core::Ok();
  }
  core::Status String(const std::string& key, std::string& out) {
    if (!Has(key)) return core::Ok();
    auto v = t_.get(key)->value<std::string>();
    if (!v) return Err(key, "expected a string");
    out = *v;
    return core::Ok();
  }
  core::Status Numbers(const std::string& key, std::vector<double>& out, size_t n) {
    if (!Has(key)) return core::Ok();
    const toml::array* a = t_.get(key)->as_array();
    if (!a || (n && a->size() != n))
      return Err(key, "expected an array of " + std::to_string(n) + " numbers");
    out.clear();
    for (const auto& e : *a) {
      auto v = e.value<double>();
      if (!v || !std::isfinite(*v)) return Err(key, "expected finite numbers");
      out.push_back(*v);
    }
    return core::Ok();
  }
  core::Status Vec(const std::string& key, Vec3d& out) {
    std::vector<double> v;
    if (!Has(key)) return core::Ok();
    PW_TRY(Numbers(key, v, 3));
    out = {v[0], v[1], v[2]};
    return core::Ok();
  }
  core::Status Color(const std::string& key, Rgb8& out) {
    std::vector<double> v;
    if (!Has(key)) return core::Ok();
    PW_TRY(Numbers(key, v, 3));
    for (double x : v)
      if (x < 0 || x > 255 || x != std::floor(x))
        return Err(key, "colour channels are integers 0..255");
    out = {uint8_t(v[0]), uint8_t(v[1]), uint8_t(v[2])};
    return core::Ok();
  }
  core::Status Strings(const std::string& key, std::vector<std::string>& out) {
    if (!Has(key)) return core::Ok();
    const toml::array* a = t_.get(key)->as_array();
    if (!a) return Err(key, "expected an array of strings");
    for (const auto& e : *a) {
      auto v = e.value<std::string>();
      if (!v) return Err(key, "expected an array of strings");
      out.push_back(*v);
    }
    return core::Ok();
  }
  const toml::node* Node(const std::string& key) {
    used_.insert(key);
    return t_.get(key);
  }
  core::Status Require(const std::string& key) {
    if (!Has(key)) return Err("", "missing required key '" + key + "'");
    return core::Ok();
  }
  core::Status CheckUnknown() const {
    for (auto&& [k, v] : t_) {
      std::string ks(k.str());
      if (!used_.count(ks)) return Err(ks, "unknown key");
    }
    return core::Ok();
  }
  const std::string& where() const { return where_; }

 private:
  const toml::table& t_;
  std::string where_;
  std::set<std::string> used_;
};

bool IsOmniEffect(EffectType t) {
  return t == EffectType::kSensorNoise || t == EffectType::kPoseNoise ||
         t == EffectType::kExposure || t == EffectType::kFiducialNoise ||
         t == EffectType::kProxyError;
}

core::Quat QuatFromMatrixColumns(const Vec3d& c0, const Vec3d& c1, const Vec3d& c2) {
  double m00 = c0.x, m10 = c0.y, m20 = c0.z, m01 = c1.x, m11 = c1.y, m21 = c1.z, m02 = c2.x,
         m12 = c2.y, m22 = c2.z;
  double tr = m00 + m11 + m22;
  core::Quat q;
  if (tr > 0) {
    double s = std::sqrt(tr + 1.0) * 2;
    q = {0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s};
  } else if (m00 > m11 && m00 > m22) {
    double s = std::sqrt(1.0 + m00 - m11 - m22) * 2;
    q = {(m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s};
  } else if (m11 > m22) {
    double s = std::sqrt(1.0 + m11 - m00 - m22) * 2;
    q = {(m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s};
  } else {
    double s = std::sqrt(1.0 + m22 - m00 - m11) * 2;
    q = {(m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s};
  }
  return core::Normalized(q);
}

// Station and camera names become file names in the output directory.
core::Status CheckFileName(Fields& f, const std::string& name) {
  bool ok = !name.empty() && name.size() <= 128 && name[0] != '.';
  for (char c : name)
    ok &= (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
          c == '_' || c == '.';
  if (!ok)
    return f.Err("name", "'" + name +
                             "' must be 1-128 of [A-Za-z0-9._-], not starting with '.' "
                             "(it names the output files)");
  return core::Ok();
}

// yaw about z, then pitch about y, then roll about x (intrinsic z-y-x), or an explicit quaternion.
core::Status ReadOrientation(Fields& f, core::Quat& q) {
  double yaw = 0, pitch = 0, roll = 0;
  PW_TRY(f.Double("yaw_deg", yaw));
  PW_TRY(f.Double("pitch_deg", pitch));
  PW_TRY(f.Double("roll_deg", roll));
  q = core::Multiply(core::FromAxisAngle({0, 0, 1}, yaw * kDeg),
                     core::Multiply(core::FromAxisAngle({0, 1, 0}, pitch * kDeg),
                                    core::FromAxisAngle({1, 0, 0}, roll * kDeg)));
  if (f.Has("quaternion")) {
    if (yaw || pitch || roll)
      return f.Err("quaternion", "give a quaternion or yaw/pitch/roll, not both");
    std::vector<double> v;
    PW_TRY(f.Numbers("quaternion", v, 4));
    double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
    if (std::abs(n - 1) > 1e-6)
      return f.Err("quaternion", "must be a unit quaternion [w, x, y, z]");
    q = core::Normalized(core::Quat{v[0], v[1], v[2], v[3]});
  }
  return core::Ok();
}

core::Status ReadMaterial(Fields& f, Material& m, const std::string& base_dir) {
  PW_TRY(f.Color("color", m.color));
  int64_t inten = -1;
  PW_TRY(f.Int("intensity", inten));
  if (inten < -1 || inten > 255) return f.Err("intensity", "must be 0..255");
  m.intensity = int(inten);
  std::string pattern = "solid";
  PW_TRY(f.String("pattern", pattern));
  std::string tex;
  PW_TRY(f.String("texture", tex));
  if (!tex.empty()) pattern = pattern == "solid" ? "texture" : pattern;
  if (pattern == "solid") {
    m.pattern = Material::Pattern::kSolid;
  } else if (pattern == "checker") {
    m.pattern = Material::Pattern::kChecker;
    std::vector<double> cells;
    PW_TRY(f.Numbers("cells", cells, 2));
    if (!cells.empty()) {
      if (cells[0] < 1 || cells[1] < 1 || cells[0] > 1e6 || cells[1] > 1e6)
        return f.Err("cells", "must be two counts >= 1");
      m.cells_u = int(cells[0]);
      m.cells_v = int(cells[1]);
    }
    PW_TRY(f.Color("color2", m.color2));
    int64_t i2 = -1;
    PW_TRY(f.Int("intensity2", i2));
    if (i2 < -1 || i2 > 255) return f.Err("intensity2", "must be 0..255");
    m.intensity2 = int(i2);
  } else if (pattern == "texture") {
    if (tex.empty()) return f.Err("pattern", "'texture' needs a texture = \"file\"");
    std::filesystem::path p(tex);
    if (p.is_relative()) p = std::filesystem::path(base_dir) / p;
    auto img = image::ReadImage(p.string());
    if (!img.ok()) return f.Err("texture", img.error().message);
    if (img->width <= 0 || img->height <= 0) return f.Err("texture", "empty image");
    m.texture = std::make_shared<image::Image>(std::move(img).value());
    m.pattern = Material::Pattern::kTexture;
    std::vector<double> rep;
    PW_TRY(f.Numbers("repeat", rep, 2));
    if (!rep.empty()) {
      if (!(rep[0] > 0) || !(rep[1] > 0)) return f.Err("repeat", "must be positive");
      m.repeat_u = rep[0];
      m.repeat_v = rep[1];
    }
  } else {
    return f.Err("pattern", "unknown pattern '" + pattern + "' (solid, checker, texture)");
  }
  return core::Ok();
}

core::Status ReadObject(const toml::table& t, size_t index, const std::string& file,
                        const std::string& base_dir, Object& o) {
  Fields f(t, file + ": object " + std::to_string(index));
  PW_TRY(f.Require("type"));
  PW_TRY(f.String("name", o.name));
  PW_TRY(f.String("type", o.type));
  if (o.name.empty()) o.name = o.type + "-" + std::to_string(index);
  Fields g(t, file + ": object '" + o.name + "'");
  g.Has("name");
  g.Has("type");
  Fields& F = g;
  if (o.type == "plane" || o.type == "calibration_board") {
    PW_TRY(F.Require("origin"));
    PW_TRY(F.Require("u"));
    PW_TRY(F.Require("v"));
    Vec3d org, u, w;
    PW_TRY(F.Vec("origin", org));
    PW_TRY(F.Vec("u", u));
    PW_TRY(F.Vec("v", w));
    double nu = core::Norm(u), nw = core::Norm(w);
    if (!(nu > 0) || !(nw > 0)) return F.Err("u", "edge vectors u and v must be non-zero");
    if (std::abs(core::Dot(u, w)) > 1e-9 * nu * nw) return F.Err("v", "must be perpendicular to u");
    o.shape = MakeRect(org, u, w);
    if (o.type == "calibration_board") {
      o.material.pattern = Material::Pattern::kRamp;
      o.material.intensity = 250;
      int64_t inten = 250;
      PW_TRY(F.Int("intensity", inten));
      if (inten < 0 || inten > 255) return F.Err("intensity", "must be 0..255");
      o.material.intensity = int(inten);
      std::vector<double> mg, ramp;
      PW_TRY(F.Numbers("margin", mg, 2));
      if (!mg.empty()) {
        if (mg[0] < 0 || mg[0] >= 0.5 || mg[1] < 0 || mg[1] >= 0.5)
          return F.Err("margin", "fractions in [0, 0.5)");
        o.material.margin_u = mg[0];
        o.material.margin_v = mg[1];
      }
      PW_TRY(F.Numbers("ramp", ramp, 2));
      if (!ramp.empty()) {
        if (ramp[0] < 0 || ramp[1] > 255 || ramp[0] > 255 || ramp[1] < 0)
          return F.Err("ramp", "intensities 0..255");
        o.material.ramp_lo = ramp[0];
        o.material.ramp_hi = ramp[1];
      }
      return F.CheckUnknown();
    }
  } else if (o.type == "box") {
    PW_TRY(F.Require("min"));
    PW_TRY(F.Require("max"));
    Vec3d lo, hi;
    double yaw = 0;
    PW_TRY(F.Vec("min", lo));
    PW_TRY(F.Vec("max", hi));
    PW_TRY(F.Double("yaw_deg", yaw));
    if (!(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z))
      return F.Err("max", "must exceed min on every axis");
    o.shape = MakeBox(lo, hi, yaw * kDeg);
  } else if (o.type == "sphere") {
    PW_TRY(F.Require("center"));
    PW_TRY(F.Require("radius"));
    Vec3d c;
    double r = 0;
    PW_TRY(F.Vec("center", c));
    PW_TRY(F.Double("radius", r));
    if (!(r > 0)) return F.Err("radius", "must be positive");
    o.shape = MakeSphere(c, r);
  } else if (o.type == "cylinder") {
    PW_TRY(F.Require("base"));
    PW_TRY(F.Require("radius"));
    PW_TRY(F.Require("height"));
    Vec3d b, axis{0, 0, 1};
    double r = 0, h = 0;
    PW_TRY(F.Vec("base", b));
    PW_TRY(F.Vec("axis", axis));
    PW_TRY(F.Double("radius", r));
    PW_TRY(F.Double("height", h));
    if (!(r > 0) || !(h > 0)) return F.Err("radius", "radius and height must be positive");
    if (!(core::Norm(axis) > 0)) return F.Err("axis", "must be non-zero");
    o.shape = MakeCylinder(b, axis, r, h);
  } else if (o.type == "mesh") {
    PW_TRY(F.Require("file"));
    std::string file_name;
    PW_TRY(F.String("file", file_name));
    std::filesystem::path p(file_name);
    if (p.is_relative()) p = std::filesystem::path(base_dir) / p;
    std::vector<std::array<double, 6>> uv;
    auto tris = LoadMesh(p.string(), &uv);
    if (!tris.ok()) return F.Err("file", tris.error().message);
    Vec3d tr;
    double yaw = 0;
    std::vector<double> sc;
    PW_TRY(F.Vec("translate", tr));
    PW_TRY(F.Double("yaw_deg", yaw));
    Vec3d scale{1, 1, 1};
    if (F.Has("scale")) {
      const toml::node* n = F.Node("scale");
      if (n->is_number()) {
        double s = n->value<double>().value();
        scale = {s, s, s};
      } else {
        PW_TRY(F.Numbers("scale", sc, 3));
        scale = {sc[0], sc[1], sc[2]};
      }
      if (!(scale.x > 0 && scale.y > 0 && scale.z > 0) ||
          !std::isfinite(scale.x + scale.y + scale.z))
        return F.Err("scale", "must be positive");
    }
    double cy = std::cos(yaw * kDeg), sy = std::sin(yaw * kDeg);
    auto xf = [&](const Vec3d& v) {
      Vec3d s{v.x * scale.x, v.y * scale.y, v.z * scale.z};
      return Vec3d{cy * s.x - sy * s.y, sy * s.x + cy * s.y, s.z} + tr;
    };
    for (auto& t3 : *tris) {
      t3.a = xf(t3.a);
      t3.b = xf(t3.b);
      t3.c = xf(t3.c);
    }
    o.shape = MakeMesh(std::move(tris).value(), std::move(uv));
  } else {
    return f.Err("type", "unknown object type '" + o.type +
                             "' (plane, box, sphere, cylinder, mesh, calibration_board)");
  }
  PW_TRY(ReadMaterial(F, o.material, base_dir));
  return F.CheckUnknown();
}

core::Status ReadStation(const toml::table& t, size_t index, const std::string& file, Station& s) {
  Fields f(t, file + ": station " + std::to_string(index));
  PW_TRY(f.String("name", s.name));
  if (s.name.empty()) s.name = "station" + std::to_string(index);
  PW_TRY(CheckFileName(f, s.name));
  PW_TRY(f.String("preset", s.preset));
  if (s.preset == "deltasphere3000") {
    // DeltaSphere-3000 (paper 000): 360 x 150 degrees, about 12 m range, about 13 mm (0.5 in)
    // accuracy. The default step is coarser than the real scanner's to keep demos small.
    s.hfov_deg = 360;
    s.vfov_deg = 150;
    s.min_range = 0.3;
    s.max_range = 12.0;
    s.accuracy = 0.0127;
    s.h_step_deg = 0.5;
    s.v_step_deg = 0.5;
  } else if (!s.preset.empty()) {
    return f.Err("preset", "unknown preset '" + s.preset + "' (deltasphere3000)");
  }
  PW_TRY(f.Require("position"));
  PW_TRY(f.Vec("position", s.pose.t));
  core::Quat q;
  PW_TRY(ReadOrientation(f, q));
  s.pose.qw = q.w;
  s.pose.qx = q.x;
  s.pose.qy = q.y;
  s.pose.qz = q.z;
  PW_TRY(f.Double("hfov_deg", s.hfov_deg));
  PW_TRY(f.Double("vfov_deg", s.vfov_deg));
  PW_TRY(f.Double("theta_center_deg", s.theta_center_deg));
  PW_TRY(f.Double("phi_center_deg", s.phi_center_deg));
  PW_TRY(f.Double("h_step_deg", s.h_step_deg));
  PW_TRY(f.Double("v_step_deg", s.v_step_deg));
  PW_TRY(f.Double("min_range", s.min_range));
  PW_TRY(f.Double("max_range", s.max_range));
  PW_TRY(f.Double("accuracy", s.accuracy));
  if (!(s.hfov_deg > 0 && s.hfov_deg <= 360)) return f.Err("hfov_deg", "must be in (0, 360]");
  if (!(s.vfov_deg > 0 && s.vfov_deg <= 180)) return f.Err("vfov_deg", "must be in (0, 180]");
  if (std::abs(s.phi_center_deg) + s.vfov_deg / 2 > 90 + 1e-9)
    return f.Err("vfov_deg", "phi_center_deg +- vfov_deg / 2 must stay within +-90");
  if (!(s.h_step_deg >= 1e-3) || !(s.v_step_deg >= 1e-3))
    return f.Err("h_step_deg", "angular steps must be >= 0.001 degrees");
  if (!(s.min_range >= 0 && s.max_range > s.min_range))
    return f.Err("max_range", "need 0 <= min_range < max_range");
  if (!(s.accuracy >= 0)) return f.Err("accuracy", "must be >= 0");
  if (double(s.strips()) * s.samples_per_strip() > 2e8)
    return f.Err("h_step_deg", "more than 2e8 samples: steps too fine");
  return f.CheckUnknown();
}

core::Status ReadCamera(const toml::table& t, size_t index, const std::string& file, Camera& c) {
  Fields f(t, file + ": camera " + std::to_string(index));
  PW_TRY(f.String("name", c.name));
  if (c.name.empty()) c.name = "camera" + std::to_string(index);
  PW_TRY(CheckFileName(f, c.name));
  PW_TRY(f.Require("position"));
  PW_TRY(f.Vec("position", c.position));
  int64_t w = c.width, h = c.height;
  PW_TRY(f.Int("width", w));
  PW_TRY(f.Int("height", h));
  if (w < 1 || h < 1 || w > 16384 || h > 16384)
    return f.Err("width", "image size must be 1..16384");
  c.width = int(w);
  c.height = int(h);
  c.cx = (c.width - 1) / 2.0;
  c.cy = (c.height - 1) / 2.0;
  double hfov = 60;
  PW_TRY(f.Double("hfov_deg", hfov));
  if (!(hfov > 0 && hfov < 179)) return f.Err("hfov_deg", "must be in (0, 179)");
  c.fx = c.fy = (c.width / 2.0) / std::tan(hfov * kDeg / 2);
  if (f.Has("fx") && f.Has("hfov_deg")) return f.Err("fx", "give fx/fy or hfov_deg, not both");
  PW_TRY(f.Double("fx", c.fx));
  c.fy = c.fx;
  PW_TRY(f.Double("fy", c.fy));
  PW_TRY(f.Double("cx", c.cx));
  PW_TRY(f.Double("cy", c.cy));
  PW_TRY(f.Double("k1", c.k1));
  PW_TRY(f.Double("k2", c.k2));
  PW_TRY(f.Double("k3", c.k3));
  if (!(c.fx > 0 && c.fy > 0)) return f.Err("fx", "focal lengths must be positive");
  if (f.Has("look_at")) {
    Vec3d at, up{0, 0, 1};
    PW_TRY(f.Vec("look_at", at));
    PW_TRY(f.Vec("up", up));
    Vec3d fwd = at - c.position;
    if (!(core::Norm(fwd) > 0)) return f.Err("look_at", "equals the position");
    fwd = core::Normalized(fwd);
    Vec3d right = core::Cross(fwd, up);
    if (!(core::Norm(right) > 1e-9)) return f.Err("up", "is parallel to the view direction");
    right = core::Normalized(right);
    Vec3d down = core::Cross(fwd, right);
    c.orientation = QuatFromMatrixColumns(right, down, fwd);
    if (f.Has("quaternion")) return f.Err("quaternion", "give look_at or quaternion, not both");
  } else if (f.Has("quaternion")) {
    std::vector<double> v;
    PW_TRY(f.Numbers("quaternion", v, 4));
    double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
    if (std::abs(n - 1) > 1e-6)
      return f.Err("quaternion", "must be a unit quaternion [w, x, y, z]");
    c.orientation = core::Normalized(core::Quat{v[0], v[1], v[2], v[3]});
  } else {
    return f.Err("", "needs look_at or quaternion");
  }
  return f.CheckUnknown();
}

core::Status ReadEffect(const toml::table& t, size_t index, const std::string& file, Effect& e) {
  Fields f(t, file + ": effect " + std::to_string(index));
  PW_TRY(f.Require("type"));
  std::string type;
  PW_TRY(f.String("type", type));
  Fields g(t, file + ": effect " + std::to_string(index) + " (" + type + ")");
  g.Has("type");
  PW_TRY(g.Strings("objects", e.objects));
  PW_TRY(g.Strings("stations", e.stations));
  PW_TRY(g.Strings("cameras", e.cameras));
  if (type == "range_noise") {
    e.type = EffectType::kRangeNoise;
    PW_TRY(g.Double("sigma", e.sigma));
    PW_TRY(g.Double("sigma_per_m", e.sigma_per_m));
    if (g.Has("sigma") && e.sigma < 0) return g.Err("sigma", "must be >= 0");
    if (e.sigma_per_m < 0) return g.Err("sigma_per_m", "must be >= 0");
  } else if (type == "intensity_bias") {
    e.type = EffectType::kIntensityBias;
    std::string kind = "linear";
    PW_TRY(g.String("kind", kind));
    if (kind == "linear") {
      PW_TRY(g.Double("b0", e.b0));
      PW_TRY(g.Double("slope", e.slope));
    } else if (kind == "table") {
      PW_TRY(g.Require("points"));
      const toml::array* a = g.Node("points")->as_array();
      if (!a || a->empty()) return g.Err("points", "expected [[intensity, metres], ...]");
      for (const auto& row : *a) {
        const toml::array* r = row.as_array();
        std::optional<double> x, y;
        if (r && r->size() == 2) {
          x = (*r)[0].value<double>();
          y = (*r)[1].value<double>();
        }
        if (!x || !y || !std::isfinite(*x) || !std::isfinite(*y) || *x < 0 || *x > 255)
          return g.Err("points", "each row is [intensity 0..255, finite metres]");
        e.table.emplace_back(*x, *y);
      }
      std::sort(e.table.begin(), e.table.end());
    } else {
      return g.Err("kind", "unknown kind '" + kind + "' (linear, table)");
    }
  } else if (type == "intensity_noise") {
    e.type = EffectType::kIntensityNoise;
    PW_TRY(g.Require("sigma"));
    PW_TRY(g.Double("sigma", e.sigma));
    if (e.sigma < 0) return g.Err("sigma", "must be >= 0");
  } else if (type == "mixed_pixels") {
    e.type = EffectType::kMixedPixels;
    PW_TRY(g.Double("probability", e.probability));
    PW_TRY(g.Double("min_gap", e.min_gap));
    PW_TRY(g.Double("max_weight", e.max_weight));
    if (!(e.probability >= 0 && e.probability <= 1))
      return g.Err("probability", "must be in [0, 1]");
    if (!(e.min_gap > 0)) return g.Err("min_gap", "must be positive");
    if (!(e.max_weight > 0 && e.max_weight <= 1)) return g.Err("max_weight", "must be in (0, 1]");
  } else if (type == "dropout") {
    e.type = EffectType::kDropout;
    PW_TRY(g.Double("rate", e.rate));
    PW_TRY(g.Double("below_intensity", e.below_intensity));
    if (!(e.rate >= 0 && e.rate <= 1)) return g.Err("rate", "must be in [0, 1]");
  } else if (type == "range_limits") {
    e.type = EffectType::kRangeLimits;
    PW_TRY(g.Require("dark_max_range"));
    PW_TRY(g.Double("dark_max_range", e.dark_max_range));
    if (!(e.dark_max_range > 0)) return g.Err("dark_max_range", "must be positive");
  } else if (type == "lens_distortion") {
    e.type = EffectType::kLensDistortion;
    e.override_k = g.Has("k1") || g.Has("k2") || g.Has("k3");
    PW_TRY(g.Double("k1", e.k1));
    PW_TRY(g.Double("k2", e.k2));
    PW_TRY(g.Double("k3", e.k3));
  } else if (type == "vignetting") {
    e.type = EffectType::kVignetting;
    PW_TRY(g.Double("strength", e.strength));
    if (!(e.strength >= 0 && e.strength <= 1)) return g.Err("strength", "must be in [0, 1]");
  } else if (type == "sensor_noise") {
    e.type = EffectType::kSensorNoise;
    PW_TRY(g.Require("sigma"));
    const toml::node* n = g.Node("sigma");
    if (n->is_number()) {
      double v = 0;
      PW_TRY(g.Double("sigma", v));
      e.sigma_rgb = {v, v, v};
    } else {
      std::vector<double> v;
      PW_TRY(g.Numbers("sigma", v, 3));
      e.sigma_rgb = {v[0], v[1], v[2]};
    }
    for (double v : e.sigma_rgb)
      if (!(v >= 0 && v <= 255)) return g.Err("sigma", "8-bit units in [0, 255]");
  } else if (type == "pose_noise") {
    e.type = EffectType::kPoseNoise;
    PW_TRY(g.Double("sigma_x", e.sigma_x));
    PW_TRY(g.Double("sigma_y", e.sigma_y));
    PW_TRY(g.Double("sigma_heading_deg", e.sigma_heading_deg));
    if (!(e.sigma_x >= 0 && e.sigma_y >= 0 && e.sigma_heading_deg >= 0))
      return g.Err("sigma_x", "sigmas must be >= 0");
    if (e.sigma_x > 10 || e.sigma_y > 10 || e.sigma_heading_deg > 180)
      return g.Err("sigma_x", "sigmas beyond 10 m or 180 degrees");
  } else if (type == "exposure") {
    e.type = EffectType::kExposure;
    PW_TRY(g.Double("gain_min", e.gain_min));
    PW_TRY(g.Double("gain_max", e.gain_max));
    if (!(e.gain_min > 0 && e.gain_max >= e.gain_min && e.gain_max <= 100))
      return g.Err("gain_min", "need 0 < gain_min <= gain_max <= 100");
  } else if (type == "fiducial_noise") {
    e.type = EffectType::kFiducialNoise;
    PW_TRY(g.Require("sigma"));
    PW_TRY(g.Double("sigma", e.sigma));
    if (!(e.sigma >= 0 && e.sigma <= 1000)) return g.Err("sigma", "pixels in [0, 1000]");
  } else if (type == "proxy_error") {
    e.type = EffectType::kProxyError;
    PW_TRY(g.Require("offset"));
    PW_TRY(g.Double("offset", e.offset));
    if (!(std::abs(e.offset) <= 10)) return g.Err("offset", "metres in [-10, 10]");
  } else {
    return f.Err("type", "unknown effect '" + type +
                             "' (range_noise, intensity_bias, intensity_noise, mixed_pixels, "
                             "dropout, range_limits, lens_distortion, vignetting, sensor_noise, "
                             "pose_noise, exposure, fiducial_noise, proxy_error)");
  }
  if (IsOmniEffect(e.type) && (!e.objects.empty() || !e.stations.empty() || !e.cameras.empty()))
    return g.Err("objects",
                 "omnidirectional capture effects apply to the whole capture (no "
                 "objects, stations or cameras filter)");
  return g.CheckUnknown();
}

core::Status ReadOmniCapture(const toml::table& t, const std::string& file, OmniCaptureSpec& o) {
  Fields f(t, file + ": [omni_capture]");
  std::string model = "catadioptric";
  PW_TRY(f.String("model", model));
  auto m = soi::ParseModel(model);
  if (!m.ok())
    return f.Err("model", "unknown camera model '" + model + "' (equirectangular, catadioptric)");
  o.camera.model = *m;
  int64_t w = o.camera.width, h = o.camera.height;
  PW_TRY(f.Int("width", w));
  PW_TRY(f.Int("height", h));
  if (w < 2 || h < 2 || w > 16384 || h > 16384)
    return f.Err("width", "image size must be 2..16384");
  o.camera.width = int(w);
  o.camera.height = int(h);
  double zen = o.camera.max_zenith / kDeg;
  if (f.Has("max_zenith_deg") && o.camera.model != soi::OmniModel::kCatadioptric)
    return f.Err("max_zenith_deg", "only the catadioptric model has a maximum zenith angle");
  PW_TRY(f.Double("max_zenith_deg", zen));
  o.camera.max_zenith = zen * kDeg;
  if (auto st = soi::Validate(o.camera); !st.ok())
    return f.Err("max_zenith_deg", st.error().message);
  PW_TRY(f.Require("area_min"));
  PW_TRY(f.Require("area_max"));
  std::vector<double> lo, hi;
  PW_TRY(f.Numbers("area_min", lo, 2));
  PW_TRY(f.Numbers("area_max", hi, 2));
  if (!(lo[0] <= hi[0] && lo[1] <= hi[1]))
    return f.Err("area_max", "must be >= area_min in x and y");
  o.area_min[0] = lo[0];
  o.area_min[1] = lo[1];
  o.area_max[0] = hi[0];
  o.area_max[1] = hi[1];
  PW_TRY(f.Double("row_spacing", o.row_spacing));
  PW_TRY(f.Double("step", o.step));
  PW_TRY(f.Double("eye_height", o.eye_height));
  PW_TRY(f.Double("heading_deg", o.heading_deg));
  if (!(o.row_spacing >= 1e-3) || !(o.step >= 1e-3))
    return f.Err("step", "row_spacing and step must be >= 0.001 m");
  double rows = std::floor((hi[1] - lo[1]) / o.row_spacing + 1e-9) + 1;
  double cols = std::floor((hi[0] - lo[0]) / o.step + 1e-9) + 1;
  if (rows * cols > 1e6) return f.Err("step", "more than 1e6 viewpoints: spacing too fine");
  if (!(std::abs(o.heading_deg) <= 360)) return f.Err("heading_deg", "must be within +-360");
  int64_t seg = o.proxy_segments;
  PW_TRY(f.Int("proxy_segments", seg));
  if (seg < 3 || seg > 1024) return f.Err("proxy_segments", "must be 3..1024");
  o.proxy_segments = int(seg);
  return f.CheckUnknown();
}

core::Status ReadFiducial(const toml::table& t, size_t index, const std::string& file,
                          soi::Fiducial& fd) {
  Fields f(t, file + ": fiducial " + std::to_string(index));
  PW_TRY(f.Require("id"));
  PW_TRY(f.Require("position"));
  int64_t id = 0;
  PW_TRY(f.Int("id", id));
  if (id < 0 || id > 1000000000) return f.Err("id", "must be 0..1e9");
  fd.id = int(id);
  PW_TRY(f.Vec("position", fd.position));
  return f.CheckUnknown();
}

const toml::array* ArrayOfTables(const toml::table& root, const char* key, const std::string& file,
                                 core::Status& st) {
  const toml::node* n = root.get(key);
  if (!n) return nullptr;
  const toml::array* a = n->as_array();
  if (!a || !a->is_array_of_tables())
    st = core::Fail(file, " (line ", std::to_string(n->source().begin.line), "): '", key,
                    "' must be written as [[", key, "]] tables");
  return a;
}

}  // namespace

const char* ToString(EffectType t) {
  switch (t) {
    case EffectType::kRangeNoise:
      return "range_noise";
    case EffectType::kIntensityBias:
      return "intensity_bias";
    case EffectType::kIntensityNoise:
      return "intensity_noise";
    case EffectType::kMixedPixels:
      return "mixed_pixels";
    case EffectType::kDropout:
      return "dropout";
    case EffectType::kRangeLimits:
      return "range_limits";
    case EffectType::kLensDistortion:
      return "lens_distortion";
    case EffectType::kVignetting:
      return "vignetting";
    case EffectType::kSensorNoise:
      return "sensor_noise";
    case EffectType::kPoseNoise:
      return "pose_noise";
    case EffectType::kExposure:
      return "exposure";
    case EffectType::kFiducialNoise:
      return "fiducial_noise";
    case EffectType::kProxyError:
      return "proxy_error";
  }
  return "?";
}

bool Effect::AppliesTo(const std::vector<std::string>& names, const std::string& name) const {
  return names.empty() || std::find(names.begin(), names.end(), name) != names.end();
}

double Effect::Bias(int i) const {
  if (table.empty()) return b0 + slope * i;
  if (i <= table.front().first) return table.front().second;
  if (i >= table.back().first) return table.back().second;
  for (size_t k = 1; k < table.size(); ++k)
    if (i <= table[k].first) {
      double x0 = table[k - 1].first, x1 = table[k].first;
      double w = x1 > x0 ? (i - x0) / (x1 - x0) : 1.0;
      return (1 - w) * table[k - 1].second + w * table[k].second;
    }
  return table.back().second;
}

const Effect* Scene::Find(EffectType t) const {
  for (const auto& e : effects)
    if (e.type == t) return &e;
  return nullptr;
}

int Station::strips() const { return std::max(1, int(std::floor(hfov_deg / h_step_deg + 1e-9))); }
int Station::samples_per_strip() const {
  return std::max(1, int(std::floor(vfov_deg / v_step_deg + 1e-9)));
}
double Station::Theta(int j) const {
  double deg = theta_center_deg + (j - (strips() - 1) / 2.0) * h_step_deg;
  double r = std::remainder(deg * kDeg, 2 * kPi);  // (-pi, pi]
  if (r <= -kPi) r += 2 * kPi;
  return r;
}
double Station::Phi(int k) const {
  return (phi_center_deg + (k - (samples_per_strip() - 1) / 2.0) * v_step_deg) * kDeg;
}

core::Result<Scene> ParseScene(const std::string& text, const std::string& name,
                               const std::string& base_dir) {
  toml::table root;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    return core::Fail(name, " (line ", std::to_string(e.source().begin.line), ", column ",
                      std::to_string(e.source().begin.column), "): ", std::string(e.description()));
  }
  Scene s;
  s.path = name;
  for (auto&& [k, v] : root) {
    std::string ks(k.str());
    if (ks != "scene" && ks != "object" && ks != "station" && ks != "camera" && ks != "effect" &&
        ks != "omni_capture" && ks != "fiducial")
      return core::Fail(name, " (line ", std::to_string(v.source().begin.line),
                        "): unknown top-level key '", ks,
                        "' (scene, object, station, camera, effect, omni_capture, fiducial)");
  }
  if (const toml::node* sn = root.get("scene")) {
    const toml::table* st = sn->as_table();
    if (!st) return core::Fail(name, ": 'scene' must be a table");
    Fields f(*st, name + ": [scene]");
    PW_TRY(f.String("name", s.name));
    int64_t version = 1;
    PW_TRY(f.Int("version", version));
    if (version != 1)
      return f.Err("version", "scene format version " + std::to_string(version) +
                                  " is not supported (this build reads version 1)");
    int64_t seed = 1;
    PW_TRY(f.Int("seed", seed));
    if (seed < 0) return f.Err("seed", "must be >= 0");
    s.seed = uint64_t(seed);
    PW_TRY(f.Color("background", s.background));
    PW_TRY(f.CheckUnknown());
  }
  if (s.name.empty()) s.name = std::filesystem::path(name).stem().string();
  core::Status st = core::Ok();
  std::set<std::string> names;
  if (auto* a = ArrayOfTables(root, "object", name, st); a && st.ok())
    for (size_t i = 0; i < a->size(); ++i) {
      Object o;
      PW_TRY(ReadObject(*(*a)[i].as_table(), i, name, base_dir, o));
      if (!names.insert(o.name).second)
        return core::Fail(name, ": object name '", o.name, "' used twice");
      o.bounds = o.shape->Bounds();
      double pad = 1e-9 * std::max(o.bounds.max_extent(), 1.0);
      o.bounds.min -= Vec3d{pad, pad, pad};
      o.bounds.max += Vec3d{pad, pad, pad};
      s.objects.push_back(std::move(o));
    }
  PW_TRY(st);
  if (s.objects.size() > 65535) return core::Fail(name, ": more than 65535 objects");
  names.clear();
  if (auto* a = ArrayOfTables(root, "station", name, st); a && st.ok())
    for (size_t i = 0; i < a->size(); ++i) {
      Station x;
      PW_TRY(ReadStation(*(*a)[i].as_table(), i, name, x));
      if (!names.insert(x.name).second)
        return core::Fail(name, ": station name '", x.name, "' used twice");
      s.stations.push_back(std::move(x));
    }
  PW_TRY(st);
  names.clear();
  if (auto* a = ArrayOfTables(root, "camera", name, st); a && st.ok())
    for (size_t i = 0; i < a->size(); ++i) {
      Camera x;
      PW_TRY(ReadCamera(*(*a)[i].as_table(), i, name, x));
      if (!names.insert(x.name).second)
        return core::Fail(name, ": camera name '", x.name, "' used twice");
      s.cameras.push_back(std::move(x));
    }
  PW_TRY(st);
  if (const toml::node* on = root.get("omni_capture")) {
    const toml::table* ot = on->as_table();
    if (!ot) return core::Fail(name, ": 'omni_capture' must be a table");
    PW_TRY(ReadOmniCapture(*ot, name, s.omni));
    s.has_omni = true;
  }
  if (auto* a = ArrayOfTables(root, "fiducial", name, st); a && st.ok()) {
    std::set<int> ids;
    for (size_t i = 0; i < a->size(); ++i) {
      soi::Fiducial x;
      PW_TRY(ReadFiducial(*(*a)[i].as_table(), i, name, x));
      if (!ids.insert(x.id).second)
        return core::Fail(name, ": fiducial id ", std::to_string(x.id), " used twice");
      s.fiducials.push_back(x);
    }
  }
  PW_TRY(st);
  if (auto* a = ArrayOfTables(root, "effect", name, st); a && st.ok())
    for (size_t i = 0; i < a->size(); ++i) {
      Effect x;
      PW_TRY(ReadEffect(*(*a)[i].as_table(), i, name, x));
      s.effects.push_back(std::move(x));
    }
  PW_TRY(st);
  if (s.effects.size() > 16) return core::Fail(name, ": more than 16 effects");
  for (size_t i = 0; i < s.effects.size(); ++i) {
    if (IsOmniEffect(s.effects[i].type) && !s.has_omni)
      return core::Fail(name, ": effect ", std::to_string(i), " (", ToString(s.effects[i].type),
                        "): needs an [omni_capture] section");
    if (s.effects[i].type == EffectType::kFiducialNoise && s.fiducials.empty())
      return core::Fail(name, ": effect ", std::to_string(i),
                        " (fiducial_noise): the scene lists no [[fiducial]]");
  }
  // Names in effect filters must exist (a typo would silently disable an effect).
  for (size_t i = 0; i < s.effects.size(); ++i) {
    const Effect& e = s.effects[i];
    auto check = [&](const std::vector<std::string>& list, const char* what,
                     auto exists) -> core::Status {
      for (const auto& n : list)
        if (!exists(n))
          return core::Fail(name, ": effect ", std::to_string(i), " (", ToString(e.type), "): no ",
                            what, " named '", n, "'");
      return core::Ok();
    };
    PW_TRY(check(e.objects, "object", [&](const std::string& n) {
      return std::any_of(s.objects.begin(), s.objects.end(),
                         [&](const Object& o) { return o.name == n; });
    }));
    PW_TRY(check(e.stations, "station", [&](const std::string& n) {
      return std::any_of(s.stations.begin(), s.stations.end(),
                         [&](const Station& o) { return o.name == n; });
    }));
    PW_TRY(check(e.cameras, "camera", [&](const std::string& n) {
      return std::any_of(s.cameras.begin(), s.cameras.end(),
                         [&](const Camera& o) { return o.name == n; });
    }));
  }
  return s;
}

core::Result<Scene> LoadScene(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return core::Fail(path, ": cannot open scene file");
  std::ostringstream ss;
  ss << f.rdbuf();
  std::string base = std::filesystem::path(path).parent_path().string();
  if (base.empty()) base = ".";
  return ParseScene(ss.str(), path, base);
}

// ---- Cameras ----

core::Vec3d CameraToWorldDir(const Camera& c, double xn, double yn) {
  return core::Normalized(core::Rotate(c.orientation, Vec3d{xn, yn, 1.0}));
}

bool ProjectToPixel(const Camera& c, const Vec3d& world, bool distort, double& u, double& v) {
  core::Quat inv{c.orientation.w, -c.orientation.x, -c.orientation.y, -c.orientation.z};
  Vec3d p = core::Rotate(inv, world - c.position);
  if (!(p.z > 0)) return false;
  double x = p.x / p.z, y = p.y / p.z;
  if (distort) {
    double r2 = x * x + y * y;
    double f = 1 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
    x *= f;
    y *= f;
  }
  u = c.fx * x + c.cx;
  v = c.fy * y + c.cy;
  return true;
}

bool Undistort(double k1, double k2, double k3, double xd, double yd, double& xu, double& yu) {
  double rd = std::hypot(xd, yd);
  if (rd == 0) {
    xu = xd;
    yu = yd;
    return true;
  }
  double r = rd;
  for (int it = 0; it < 50; ++it) {
    double r2 = r * r;
    double f = r * (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) - rd;
    double df = 1 + r2 * (3 * k1 + r2 * (5 * k2 + r2 * 7 * k3));
    if (!(df > 1e-12)) return false;  // past the fold of the distortion curve
    double step = f / df;
    r -= step;
    if (!(r > 0)) return false;
    if (std::abs(step) <= 1e-15 * r) break;
  }
  double r2 = r * r;
  if (std::abs(r * (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) - rd) > 1e-12 * std::max(rd, 1.0))
    return false;
  xu = xd * r / rd;
  yu = yd * r / rd;
  return true;
}

// ---- Meshes ----

// The one mesh reader of the project (io/mesh.h), as triangles with optional corner uv.
core::Result<std::vector<Triangle>> LoadMesh(const std::string& path,
                                             std::vector<std::array<double, 6>>* uv) {
  if (uv) uv->clear();
  PW_TRY_ASSIGN(io::Mesh m, io::ReadMesh(path));
  std::vector<Triangle> tris;
  tris.reserve(m.faces.size());
  for (const auto& f : m.faces)
    tris.push_back({m.vertices[f[0]], m.vertices[f[1]], m.vertices[f[2]]});
  if (uv) *uv = std::move(m.corner_uv);
  return tris;
}

}  // namespace pw::prep::sim
