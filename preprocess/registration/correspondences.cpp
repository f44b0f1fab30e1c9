#include "correspondences.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>

namespace pw::reg {

namespace {

core::Result<std::string> Slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return core::Fail(path, ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

bool IsJson(const std::string& t) {
  const size_t p = t.find_first_not_of(" \t\r\n");
  return p != std::string::npos && t[p] == '{';
}

// Reads the numbers of one text line; false on a malformed token.
bool Numbers(const std::string& line, std::vector<double>& v, std::string& bad) {
  v.clear();
  std::istringstream ls(line);
  std::string tok;
  while (ls >> tok) {
    char* end = nullptr;
    errno = 0;
    const double x = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(x)) {
      bad = tok;
      return false;
    }
    v.push_back(x);
  }
  return true;
}

// Shared text parser: header "<magic> 1", then rows of `min_cols`..`max_cols` numbers.
core::Status ParseText(const std::string& text, const std::string& path, const char* magic,
                       size_t min_cols, size_t max_cols,
                       const std::function<void(const std::vector<double>&)>& row) {
  std::istringstream in(text);
  std::string line;
  size_t lineno = 0;
  bool header = false;
  std::vector<double> v;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string where = path + ": line " + std::to_string(lineno) + ": ";
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    if (!header) {
      std::istringstream ls(line);
      std::string m;
      int version = 0;
      ls >> m;
      if (m != magic) return core::Fail(where, "expected the \"", magic, " 1\" header");
      if (!(ls >> version) || version != 1) return core::Fail(where, "unsupported version");
      header = true;
      continue;
    }
    std::string bad;
    if (!Numbers(line, v, bad)) return core::Fail(where, "\"", bad, "\" is not a finite number");
    if (v.size() < min_cols || v.size() > max_cols)
      return core::Fail(where, "expected ", std::to_string(min_cols),
                        min_cols == max_cols ? "" : (" or " + std::to_string(max_cols)),
                        " numbers, got ", std::to_string(v.size()));
    row(v);
  }
  if (!header) return core::Fail(path, ": empty file (no \"", magic, " 1\" header)");
  return core::Ok();
}

core::Status CheckJsonHeader(const nlohmann::json& j, const std::string& path, const char* magic) {
  if (!j.is_object()) return core::Fail(path, ": not a JSON object");
  // json::value throws when the key holds another type: test the type first.
  if (!j.contains("format") || !j["format"].is_string() || j["format"].get<std::string>() != magic)
    return core::Fail(path, ": format is not \"", magic, "\"");
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1)
    return core::Fail(path, ": unsupported version (expected 1)");
  if (!j.contains("pairs") || !j["pairs"].is_array())
    return core::Fail(path, ": no \"pairs\" array");
  return core::Ok();
}

core::Result<std::vector<double>> JsonVec(const nlohmann::json& p, const char* key, size_t n,
                                          const std::string& where) {
  if (!p.contains(key) || !p[key].is_array() || p[key].size() != n)
    return core::Fail(where, "\"", key, "\" must be an array of ", std::to_string(n), " numbers");
  std::vector<double> v;
  for (const auto& x : p[key]) {
    if (!x.is_number()) return core::Fail(where, "\"", key, "\" holds a non-number");
    v.push_back(x.get<double>());
    if (!std::isfinite(v.back())) return core::Fail(where, "\"", key, "\" is not finite");
  }
  return v;
}

}  // namespace

core::Result<PointPairs> ParsePointPairs(const std::string& text, const std::string& path) {
  PointPairs pp;
  if (!IsJson(text)) {
    PW_TRY(ParseText(text, path, "pw-correspondences", 6, 7, [&](const std::vector<double>& v) {
      pp.a.emplace_back(v[0], v[1], v[2]);
      pp.b.emplace_back(v[3], v[4], v[5]);
      pp.w.push_back(v.size() == 7 ? v[6] : 1.0);
    }));
  } else {
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded()) return core::Fail(path, ": malformed JSON");
    PW_TRY(CheckJsonHeader(j, path, "pw-correspondences"));
    for (size_t i = 0; i < j["pairs"].size(); ++i) {
      const auto& p = j["pairs"][i];
      const std::string where = path + ": pair " + std::to_string(i) + ": ";
      PW_TRY_ASSIGN(auto a, JsonVec(p, "a", 3, where));
      PW_TRY_ASSIGN(auto b, JsonVec(p, "b", 3, where));
      double w = 1;
      if (p.contains("w")) {
        if (!p["w"].is_number()) return core::Fail(where, "\"w\" is not a number");
        w = p["w"].get<double>();
      }
      pp.a.emplace_back(a[0], a[1], a[2]);
      pp.b.emplace_back(b[0], b[1], b[2]);
      pp.w.push_back(w);
    }
  }
  for (size_t i = 0; i < pp.w.size(); ++i)
    if (!(pp.w[i] >= 0) || !std::isfinite(pp.w[i]))
      return core::Fail(path, ": pair ", std::to_string(i), ": weight must be finite and >= 0");
  return pp;
}

core::Result<PointPairs> ReadPointPairs(const std::string& path) {
  PW_TRY_ASSIGN(std::string t, Slurp(path));
  return ParsePointPairs(t, path);
}

core::Result<ImagePairs> ParseImagePairs(const std::string& text, const std::string& path) {
  ImagePairs ip;
  if (!IsJson(text)) {
    PW_TRY(
        ParseText(text, path, "pw-image-correspondences", 5, 5, [&](const std::vector<double>& v) {
          ip.pixel.emplace_back(v[0], v[1]);
          ip.point.emplace_back(v[2], v[3], v[4]);
        }));
  } else {
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded()) return core::Fail(path, ": malformed JSON");
    PW_TRY(CheckJsonHeader(j, path, "pw-image-correspondences"));
    for (size_t i = 0; i < j["pairs"].size(); ++i) {
      const auto& p = j["pairs"][i];
      const std::string where = path + ": pair " + std::to_string(i) + ": ";
      PW_TRY_ASSIGN(auto px, JsonVec(p, "pixel", 2, where));
      PW_TRY_ASSIGN(auto pt, JsonVec(p, "point", 3, where));
      ip.pixel.emplace_back(px[0], px[1]);
      ip.point.emplace_back(pt[0], pt[1], pt[2]);
    }
  }
  return ip;
}

core::Result<ImagePairs> ReadImagePairs(const std::string& path) {
  PW_TRY_ASSIGN(std::string t, Slurp(path));
  return ParseImagePairs(t, path);
}

}  // namespace pw::reg
