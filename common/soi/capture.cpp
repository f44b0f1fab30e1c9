#include "soi/capture.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/file.h"

namespace pw::soi {
namespace {

using nlohmann::json;

// A capture is a few thousand views; a file far larger than that is not one.
constexpr std::uintmax_t kMaxFileBytes = 256u << 20;
constexpr size_t kMaxViews = 10'000'000;

bool Finite(const json& j) { return j.is_number() && std::isfinite(j.get<double>()); }

core::Result<core::Vec3d> Vec3(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3 || !Finite(j[0]) || !Finite(j[1]) || !Finite(j[2]))
    return core::Fail(where, ": must be 3 finite numbers");
  return core::Vec3d{j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

core::Result<double> Number(const json& obj, const char* key, const std::string& where) {
  if (!obj.contains(key) || !Finite(obj[key]))
    return core::Fail(where, ".", key, ": must be a finite number");
  return obj[key].get<double>();
}

core::Result<int> Integer(const json& obj, const char* key, const std::string& where) {
  if (!obj.contains(key) || !obj[key].is_number_integer())
    return core::Fail(where, ".", key, ": must be an integer");
  const int64_t v = obj[key].get<int64_t>();
  if (v < -(int64_t(1) << 30) || v > (int64_t(1) << 30))
    return core::Fail(where, ".", key, ": out of range");
  return int(v);
}

core::Result<std::string> String(const json& obj, const char* key, const std::string& where) {
  if (!obj.contains(key) || !obj[key].is_string())
    return core::Fail(where, ".", key, ": must be a string");
  return obj[key].get<std::string>();
}

core::Result<Capture> Parse(const json& root, const std::string& f) {
  if (!root.is_object()) return core::Fail(f, ": not a JSON object");
  PW_TRY_ASSIGN(const std::string format, String(root, "format", f + ": "));
  if (format != "pointwall-capture")
    return core::Fail(f, ": format is '", format, "', not pointwall-capture");
  PW_TRY_ASSIGN(const int version, Integer(root, "version", f + ": "));
  if (version != kCaptureVersion)
    return core::Fail(f, ": capture version ", std::to_string(version), " (this build reads ",
                      std::to_string(kCaptureVersion), ")");
  Capture c;
  if (!root.contains("camera") || !root["camera"].is_object())
    return core::Fail(f, ": camera must be an object");
  const json& cam = root["camera"];
  const std::string cw = f + ": camera";
  PW_TRY_ASSIGN(const std::string model, String(cam, "model", cw));
  auto m = ParseModel(model);
  if (!m) return core::Fail(cw, ": ", m.error().message);
  c.camera.model = *m;
  PW_TRY_ASSIGN(c.camera.width, Integer(cam, "width", cw));
  PW_TRY_ASSIGN(c.camera.height, Integer(cam, "height", cw));
  if (c.camera.model == OmniModel::kCatadioptric) {
    PW_TRY_ASSIGN(const double deg, Number(cam, "max_zenith_deg", cw));
    c.camera.max_zenith = deg * 3.14159265358979323846 / 180.0;
  }
  if (auto s = Validate(c.camera); !s) return core::Fail(cw, ": ", s.error().message);
  if (root.contains("proxy")) {
    PW_TRY_ASSIGN(c.proxy, String(root, "proxy", f + ": "));
  }
  std::set<int> ids;
  if (root.contains("fiducials")) {
    if (!root["fiducials"].is_array()) return core::Fail(f, ": fiducials must be an array");
    for (size_t i = 0; i < root["fiducials"].size(); ++i) {
      const json& fj = root["fiducials"][i];
      const std::string w = f + ": fiducials[" + std::to_string(i) + "]";
      if (!fj.is_object()) return core::Fail(w, ": must be an object");
      Fiducial fid;
      PW_TRY_ASSIGN(fid.id, Integer(fj, "id", w));
      if (!ids.insert(fid.id).second)
        return core::Fail(w, ": id ", std::to_string(fid.id), " repeats");
      if (!fj.contains("position")) return core::Fail(w, ".position: missing");
      PW_TRY_ASSIGN(fid.position, Vec3(fj["position"], w + ".position"));
      c.fiducials.push_back(fid);
    }
  }
  if (!root.contains("views") || !root["views"].is_array())
    return core::Fail(f, ": views must be an array");
  const json& views = root["views"];
  if (views.size() > kMaxViews)
    return core::Fail(f, ": more than ", std::to_string(kMaxViews), " views");
  c.views.reserve(views.size());
  for (size_t i = 0; i < views.size(); ++i) {
    const json& vj = views[i];
    const std::string w = f + ": views[" + std::to_string(i) + "]";
    if (!vj.is_object()) return core::Fail(w, ": must be an object");
    CaptureView v;
    PW_TRY_ASSIGN(v.image, String(vj, "image", w));
    if (v.image.empty()) return core::Fail(w, ".image: empty");
    if (!vj.contains("position")) return core::Fail(w, ".position: missing");
    PW_TRY_ASSIGN(v.position, Vec3(vj["position"], w + ".position"));
    PW_TRY_ASSIGN(v.heading, Number(vj, "heading", w));
    if (vj.contains("true_position") || vj.contains("true_heading")) {
      if (!vj.contains("true_position")) return core::Fail(w, ".true_position: missing");
      PW_TRY_ASSIGN(v.true_position, Vec3(vj["true_position"], w + ".true_position"));
      PW_TRY_ASSIGN(v.true_heading, Number(vj, "true_heading", w));
      v.has_truth = true;
    }
    if (vj.contains("observations")) {
      if (!vj["observations"].is_array()) return core::Fail(w, ".observations: must be an array");
      for (size_t k = 0; k < vj["observations"].size(); ++k) {
        const json& oj = vj["observations"][k];
        const std::string ow = w + ".observations[" + std::to_string(k) + "]";
        if (!oj.is_object()) return core::Fail(ow, ": must be an object");
        Observation o;
        PW_TRY_ASSIGN(o.fiducial, Integer(oj, "fiducial", ow));
        if (!ids.count(o.fiducial))
          return core::Fail(ow, ".fiducial: ", std::to_string(o.fiducial),
                            " is not a listed fiducial");
        PW_TRY_ASSIGN(o.pixel.u, Number(oj, "u", ow));
        PW_TRY_ASSIGN(o.pixel.v, Number(oj, "v", ow));
        v.observations.push_back(o);
      }
    }
    c.views.push_back(std::move(v));
  }
  return c;
}

json ToJson(const core::Vec3d& v) { return json::array({v.x, v.y, v.z}); }

}  // namespace

std::string ResolvePath(const std::string& capture_path, const std::string& relative) {
  const std::filesystem::path rel(relative);
  if (rel.is_absolute()) return relative;
  return (std::filesystem::path(capture_path).parent_path() / rel).string();
}

core::Result<Capture> ReadCapture(const std::string& path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return core::Fail(path, ": cannot read (", ec.message(), ")");
  if (size > kMaxFileBytes) return core::Fail(path, ": larger than 256 MiB, not a capture file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return core::Fail(path, ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseCapture(ss.str(), path);
}

core::Result<Capture> ParseCapture(const std::string& text, const std::string& name) {
  json root = json::parse(text, nullptr, false);
  if (root.is_discarded()) return core::Fail(name, ": not valid JSON");
  return Parse(root, name);
}

core::Status WriteCapture(const std::string& path, const Capture& c) {
  json root;
  root["format"] = "pointwall-capture";
  root["version"] = kCaptureVersion;
  json cam;
  cam["model"] = ModelName(c.camera.model);
  cam["width"] = c.camera.width;
  cam["height"] = c.camera.height;
  if (c.camera.model == OmniModel::kCatadioptric)
    cam["max_zenith_deg"] = c.camera.max_zenith * 180.0 / 3.14159265358979323846;
  root["camera"] = cam;
  if (!c.proxy.empty()) root["proxy"] = c.proxy;
  if (!c.fiducials.empty()) {
    json fs = json::array();
    for (const Fiducial& f : c.fiducials)
      fs.push_back({{"id", f.id}, {"position", ToJson(f.position)}});
    root["fiducials"] = fs;
  }
  json views = json::array();
  for (const CaptureView& v : c.views) {
    json vj;
    vj["image"] = v.image;
    vj["position"] = ToJson(v.position);
    vj["heading"] = v.heading;
    if (v.has_truth) {
      vj["true_position"] = ToJson(v.true_position);
      vj["true_heading"] = v.true_heading;
    }
    if (!v.observations.empty()) {
      json os = json::array();
      for (const Observation& o : v.observations)
        os.push_back({{"fiducial", o.fiducial}, {"u", o.pixel.u}, {"v", o.pixel.v}});
      vj["observations"] = os;
    }
    views.push_back(vj);
  }
  root["views"] = views;
  return core::WriteFileAtomic(path, {root.dump(1), "\n"});
}

}  // namespace pw::soi
