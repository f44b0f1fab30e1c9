// The views file (views.h, docs/formats/views.md).
#include "mesh_color/views.h"

#include <Eigen/LU>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/file.h"

namespace pw::mesh_color {
namespace {

using nlohmann::json;

constexpr int kMaxImageSide = 1 << 16;

bool Number(const json& j, const char* key, double& out) {
  if (!j.contains(key) || !j[key].is_number()) return false;
  out = j[key].get<double>();
  return std::isfinite(out);
}

core::Result<reg::Intrinsics> InlineIntrinsics(const json& j, const std::string& where) {
  if (!j.is_object()) return core::Fail(where, "intrinsics must be an object or a file name");
  reg::Intrinsics k;
  for (const char* key : {"width", "height"}) {
    if (!j.contains(key) || !j[key].is_number_integer())
      return core::Fail(where, "intrinsics: \"", key, "\" must be an integer");
    const int64_t v = j[key].get<int64_t>();
    if (v <= 0 || v > kMaxImageSide)
      return core::Fail(where, "intrinsics: \"", key, "\" must be in 1..",
                        std::to_string(kMaxImageSide));
    (key[0] == 'w' ? k.width : k.height) = int(v);
  }
  for (auto [key, dst] : {std::pair{"fx", &k.fx}, {"fy", &k.fy}, {"cx", &k.cx}, {"cy", &k.cy}})
    if (!Number(j, key, *dst))
      return core::Fail(where, "intrinsics: \"", key, "\" must be a finite number");
  if (j.contains("distortion")) {
    const json& d = j["distortion"];
    if (!d.is_array() || d.size() != 5)
      return core::Fail(where, "intrinsics: distortion must hold 5 numbers (k1 k2 p1 p2 k3)");
    double* dst[5] = {&k.k1, &k.k2, &k.p1, &k.p2, &k.k3};
    for (size_t i = 0; i < 5; ++i) {
      if (!d[i].is_number() || !std::isfinite(d[i].get<double>()))
        return core::Fail(where, "intrinsics: distortion[", std::to_string(i),
                          "] is not a finite number");
      *dst[i] = d[i].get<double>();
    }
  }
  return k;
}

core::Result<reg::CameraPose> InlinePose(const json& j, const std::string& where) {
  if (!j.is_object()) return core::Fail(where, "pose must be an object or a file name");
  if (!j.contains("R") || !j["R"].is_array() || j["R"].size() != 9 || !j.contains("t") ||
      !j["t"].is_array() || j["t"].size() != 3)
    return core::Fail(where, "pose needs \"R\" (9 numbers, row-major) and \"t\" (3 numbers)");
  reg::CameraPose p;
  for (int i = 0; i < 9; ++i) {
    const json& v = j["R"][size_t(i)];
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      return core::Fail(where, "pose: R[", std::to_string(i), "] is not a finite number");
    p.R(i / 3, i % 3) = v.get<double>();
  }
  for (int i = 0; i < 3; ++i) {
    const json& v = j["t"][size_t(i)];
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      return core::Fail(where, "pose: t[", std::to_string(i), "] is not a finite number");
    p.t(i) = v.get<double>();
  }
  if ((p.R.transpose() * p.R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || p.R.determinant() < 0)
    return core::Fail(where, "pose: R is not a rotation");
  return p;
}

std::string Join(const std::string& base, const std::string& p) {
  if (base.empty() || std::filesystem::path(p).is_absolute()) return p;
  return (std::filesystem::path(base) / p).string();
}

}  // namespace

core::Result<std::vector<View>> ParseViews(const std::string& text, const std::string& name,
                                           const std::string& base_dir,
                                           const ParseOptions& options) {
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return core::Fail(name, ": not a JSON object");
  if (!j.contains("format") || !j["format"].is_string() || j["format"] != "pw-views")
    return core::Fail(name, ": format is not \"pw-views\"");
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1)
    return core::Fail(name, ": unsupported version (expected 1)");
  if (!j.contains("views") || !j["views"].is_array() || j["views"].empty())
    return core::Fail(name, ": \"views\" must be a non-empty array");
  std::vector<View> out;
  for (size_t i = 0; i < j["views"].size(); ++i) {
    const json& v = j["views"][i];
    std::string where = name + ": view " + std::to_string(i) + ": ";
    if (!v.is_object()) return core::Fail(where, "not an object");
    View view;
    if (!v.contains("image") || !v["image"].is_string() || v["image"].get<std::string>().empty())
      return core::Fail(where, "\"image\" must be a non-empty string");
    view.image = v["image"].get<std::string>();
    if (v.contains("name")) {
      if (!v["name"].is_string()) return core::Fail(where, "\"name\" must be a string");
      view.name = v["name"].get<std::string>();
    } else {
      view.name = std::filesystem::path(view.image).stem().string();
    }
    where = name + ": view " + std::to_string(i) + " (\"" + view.name + "\"): ";
    if (!v.contains("intrinsics")) return core::Fail(where, "no \"intrinsics\"");
    if (!v.contains("pose")) return core::Fail(where, "no \"pose\"");
    const json& k = v["intrinsics"];
    if (k.is_string()) {
      if (!options.read_files)
        return core::Fail(where, "intrinsics file references are not allowed here");
      auto r = reg::ReadIntrinsics(Join(base_dir, k.get<std::string>()));
      if (!r.ok()) return core::Fail(where, r.error().message);
      view.intrinsics = *r;
    } else {
      PW_TRY_ASSIGN(view.intrinsics, InlineIntrinsics(k, where));
    }
    const json& p = v["pose"];
    if (p.is_string()) {
      if (!options.read_files)
        return core::Fail(where, "pose file references are not allowed here");
      auto r = reg::ReadCameraPose(Join(base_dir, p.get<std::string>()));
      if (!r.ok()) return core::Fail(where, r.error().message);
      view.pose = *r;
    } else {
      PW_TRY_ASSIGN(view.pose, InlinePose(p, where));
    }
    const reg::Intrinsics& ki = view.intrinsics;
    if (ki.has_distortion())
      return core::Fail(where,
                        "lens distortion is not supported; undistort the image first "
                        "(distortion must be zero)");
    if (!(ki.fx > 0 && ki.fy > 0)) return core::Fail(where, "fx and fy must be positive");
    if (ki.width <= 0 || ki.height <= 0 || ki.width > kMaxImageSide || ki.height > kMaxImageSide)
      return core::Fail(where, "image size out of range");
    out.push_back(std::move(view));
  }
  return out;
}

core::Result<std::vector<View>> ReadViews(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return core::Fail(path, ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  return ParseViews(ss.str(), path, std::filesystem::path(path).parent_path().string());
}

std::string FormatViews(const std::vector<View>& views) {
  json j;
  j["format"] = "pw-views";
  j["version"] = 1;
  j["views"] = json::array();
  for (const View& v : views) {
    const reg::Intrinsics& k = v.intrinsics;
    json R = json::array(), t = json::array();
    for (int i = 0; i < 9; ++i) R.push_back(v.pose.R(i / 3, i % 3));
    for (int i = 0; i < 3; ++i) t.push_back(v.pose.t(i));
    j["views"].push_back({{"name", v.name},
                          {"image", v.image},
                          {"intrinsics",
                           {{"width", k.width},
                            {"height", k.height},
                            {"fx", k.fx},
                            {"fy", k.fy},
                            {"cx", k.cx},
                            {"cy", k.cy},
                            {"distortion", {k.k1, k.k2, k.p1, k.p2, k.k3}}}},
                          {"pose", {{"R", R}, {"t", t}}}});
  }
  return j.dump(2) + "\n";
}

core::Status WriteViews(const std::string& path, const std::vector<View>& views) {
  return core::WriteFileAtomic(path, FormatViews(views));
}

std::string ResolveImage(const std::string& views_path, const View& v) {
  return Join(std::filesystem::path(views_path).parent_path().string(), v.image);
}

raster::Camera ToRasterCamera(const View& v) {
  raster::Camera c;
  c.width = v.intrinsics.width;
  c.height = v.intrinsics.height;
  c.fx = v.intrinsics.fx;
  c.fy = v.intrinsics.fy;
  c.cx = v.intrinsics.cx;
  c.cy = v.intrinsics.cy;
  for (int i = 0; i < 9; ++i) c.R[size_t(i)] = v.pose.R(i / 3, i % 3);
  c.t = {v.pose.t(0), v.pose.t(1), v.pose.t(2)};
  return c;
}

}  // namespace pw::mesh_color
