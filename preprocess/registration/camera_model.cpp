#include "camera_model.h"

#include <Eigen/LU>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace pw::reg {

Eigen::Matrix3d Intrinsics::K() const {
  Eigen::Matrix3d m;
  m << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return m;
}

Eigen::Vector2d Distort(const Intrinsics& k, const Eigen::Vector2d& xu) {
  const double x = xu.x(), y = xu.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k.k1 + r2 * (k.k2 + r2 * k.k3));
  return {x * radial + 2 * k.p1 * x * y + k.p2 * (r2 + 2 * x * x),
          y * radial + k.p1 * (r2 + 2 * y * y) + 2 * k.p2 * x * y};
}

std::optional<Eigen::Vector2d> ProjectToPixel(const Intrinsics& k, const Eigen::Vector3d& xc) {
  if (!(xc.z() > 0)) return std::nullopt;
  Eigen::Vector2d xn(xc.x() / xc.z(), xc.y() / xc.z());
  if (k.has_distortion()) xn = Distort(k, xn);
  return Eigen::Vector2d(k.fx * xn.x() + k.cx, k.fy * xn.y() + k.cy);
}

core::Status WriteIntrinsics(const std::string& path, const Intrinsics& k) {
  nlohmann::json j;
  j["format"] = "pw-intrinsics";
  j["version"] = 1;
  j["width"] = k.width;
  j["height"] = k.height;
  j["fx"] = k.fx;
  j["fy"] = k.fy;
  j["cx"] = k.cx;
  j["cy"] = k.cy;
  j["distortion"] = {k.k1, k.k2, k.p1, k.p2, k.k3};
  j["rms_px"] = k.rms;
  std::ofstream f(path);
  if (!f) return core::Fail(path, ": cannot open for writing");
  f << j.dump(2) << "\n";
  if (!f) return core::Fail(path, ": write failed");
  return core::Ok();
}

namespace {

// json::value throws when the key holds another type: test the type first.
bool HasFormat(const nlohmann::json& j, const char* format) {
  return j.contains("format") && j["format"].is_string() &&
         j["format"].get<std::string>() == format;
}

}  // namespace

core::Result<Intrinsics> ReadIntrinsics(const std::string& path) {
  std::ifstream f(path);
  if (!f) return core::Fail(path, ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  nlohmann::json j = nlohmann::json::parse(ss.str(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) return core::Fail(path, ": not a JSON object");
  if (!HasFormat(j, "pw-intrinsics")) return core::Fail(path, ": format is not \"pw-intrinsics\"");
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1)
    return core::Fail(path, ": unsupported version (expected 1)");
  Intrinsics k;
  try {
    k.width = j.at("width").get<int>();
    k.height = j.at("height").get<int>();
    k.fx = j.at("fx").get<double>();
    k.fy = j.at("fy").get<double>();
    k.cx = j.at("cx").get<double>();
    k.cy = j.at("cy").get<double>();
    if (j.contains("distortion")) {
      const auto& d = j["distortion"];
      if (!d.is_array() || d.size() != 5)
        return core::Fail(path, ": distortion must hold 5 numbers (k1 k2 p1 p2 k3)");
      k.k1 = d[0].get<double>();
      k.k2 = d[1].get<double>();
      k.p1 = d[2].get<double>();
      k.p2 = d[3].get<double>();
      k.k3 = d[4].get<double>();
    }
    k.rms = j.value("rms_px", 0.0);
  } catch (const std::exception& e) {
    return core::Fail(path, ": ", e.what());
  }
  const double v[] = {k.fx, k.fy, k.cx, k.cy, k.k1, k.k2, k.p1, k.p2, k.k3};
  for (double x : v)
    if (!std::isfinite(x)) return core::Fail(path, ": non-finite intrinsic value");
  if (!(k.fx > 0 && k.fy > 0) || k.width <= 0 || k.height <= 0)
    return core::Fail(path, ": focal lengths and image size must be positive");
  return k;
}

core::Status WriteCameraPose(const std::string& path, const CameraPose& p) {
  nlohmann::json j;
  j["format"] = "pw-camera-pose";
  j["version"] = 1;
  j["R"] = nlohmann::json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) j["R"].push_back(p.R(r, c));
  j["t"] = {p.t.x(), p.t.y(), p.t.z()};
  std::ofstream f(path);
  if (!f) return core::Fail(path, ": cannot open for writing");
  f << j.dump(2) << "\n";
  if (!f) return core::Fail(path, ": write failed");
  return core::Ok();
}

core::Result<CameraPose> ReadCameraPose(const std::string& path) {
  std::ifstream f(path);
  if (!f) return core::Fail(path, ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  nlohmann::json j = nlohmann::json::parse(ss.str(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) return core::Fail(path, ": not a JSON object");
  if (!HasFormat(j, "pw-camera-pose"))
    return core::Fail(path, ": format is not \"pw-camera-pose\"");
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1)
    return core::Fail(path, ": unsupported version (expected 1)");
  if (!j.contains("R") || !j["R"].is_array() || j["R"].size() != 9 || !j.contains("t") ||
      !j["t"].is_array() || j["t"].size() != 3)
    return core::Fail(path, ": needs \"R\" (9 numbers) and \"t\" (3 numbers)");
  CameraPose p;
  for (int i = 0; i < 9; ++i) {
    if (!j["R"][i].is_number())
      return core::Fail(path, ": R[", std::to_string(i), "] is not a number");
    p.R(i / 3, i % 3) = j["R"][i].get<double>();
  }
  for (int i = 0; i < 3; ++i) {
    if (!j["t"][i].is_number())
      return core::Fail(path, ": t[", std::to_string(i), "] is not a number");
    p.t(i) = j["t"][i].get<double>();
  }
  if (!p.R.allFinite() || !p.t.allFinite()) return core::Fail(path, ": non-finite pose");
  if ((p.R.transpose() * p.R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || p.R.determinant() < 0)
    return core::Fail(path, ": R is not a rotation");
  return p;
}

core::Result<Eigen::Vector2d> TsaiUndistort(double kappa1, const Eigen::Vector2d& xd) {
  if (!std::isfinite(kappa1) || !xd.allFinite()) return core::Fail("tsai: non-finite input");
  const double rd2 = xd.squaredNorm();
  if (kappa1 < 0 && rd2 >= -1.0 / (3.0 * kappa1))
    return core::Fail("tsai: distorted radius ", std::to_string(std::sqrt(rd2)),
                      " is outside the invertible range sqrt(-1/(3 kappa1)) = ",
                      std::to_string(std::sqrt(-1.0 / (3.0 * kappa1))));
  return Eigen::Vector2d(xd * (1 + kappa1 * rd2));
}

core::Result<Eigen::Vector2d> TsaiDistort(double kappa1, const Eigen::Vector2d& xu) {
  if (!std::isfinite(kappa1) || !xu.allFinite()) return core::Fail("tsai: non-finite input");
  const double ru = xu.norm();
  if (ru == 0 || kappa1 == 0) return xu;
  // Solve f(R) = kappa1 R^3 + R - ru = 0 for R in [0, hi] by safeguarded Newton.
  double hi;
  if (kappa1 < 0) {
    hi = std::sqrt(-1.0 / (3.0 * kappa1));
    const double ru_max = hi * (1 + kappa1 * hi * hi);  // = 2/3 hi
    if (ru >= ru_max)
      return core::Fail("tsai: undistorted radius ", std::to_string(ru),
                        " has no distorted radius below sqrt(-1/(3 kappa1)) (largest ",
                        std::to_string(ru_max), ")");
  } else {
    hi = ru;  // f(ru) = kappa1 ru^3 >= 0
  }
  double lo = 0, R = std::min(ru, hi);
  for (int it = 0; it < 200; ++it) {
    const double f = kappa1 * R * R * R + R - ru;
    if (f > 0)
      hi = R;
    else
      lo = R;
    const double df = 3 * kappa1 * R * R + 1;
    double next = R - f / df;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - R) <= 1e-17 * std::max(1.0, ru)) {
      R = next;
      break;
    }
    R = next;
  }
  return Eigen::Vector2d(xu * (R / ru));
}

}  // namespace pw::reg
