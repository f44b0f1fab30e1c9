#include "transforms_file.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include "core/file.h"
#include "core/format.h"

namespace pw::reg {

const ScanTransform* TransformsFile::Find(const std::string& name) const {
  for (const auto& s : scans)
    if (s.name == name) return &s;
  return nullptr;
}

core::Status WriteTransforms(const std::string& path, const TransformsFile& file) {
  std::string out =
      "pw-transforms 1\n# scan NAME qw qx qy qz tx ty tz  (world = R(q) * local + t)\n";
  std::set<std::string> seen;
  for (const auto& s : file.scans) {
    if (s.name.empty() || s.name.find_first_of(" \t\r\n") != std::string::npos)
      return core::Fail(path, ": scan name \"", s.name, "\" is empty or holds whitespace");
    if (!seen.insert(s.name).second) return core::Fail(path, ": scan \"", s.name, "\" twice");
    const double v[7] = {s.pose.qw,  s.pose.qx,  s.pose.qy, s.pose.qz,
                         s.pose.t.x, s.pose.t.y, s.pose.t.z};
    for (double x : v)
      if (!std::isfinite(x)) return core::Fail(path, ": scan ", s.name, ": non-finite value");
    out += "scan " + s.name;
    for (double x : v) {
      out += ' ';
      core::AppendNumber(out, x);
    }
    out += '\n';
  }
  return core::WriteFileAtomic(path, out);
}

core::Result<TransformsFile> ParseTransforms(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  std::string line;
  size_t lineno = 0;
  bool header = false;
  TransformsFile tf;
  std::set<std::string> seen;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = path + ": line " + std::to_string(lineno) + ": ";
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (!header) {
      int version = 0;
      if (key != "pw-transforms")
        return core::Fail(where, "not a transforms file (no \"pw-transforms\" magic)");
      if (!(ls >> version) || version != 1)
        return core::Fail(where, "unsupported version (this reader knows version 1)");
      header = true;
      continue;
    }
    if (key != "scan") return core::Fail(where, "unknown record \"", key, "\"");
    ScanTransform s;
    std::string tok[7];
    if (!(ls >> s.name)) return core::Fail(where, "missing scan name");
    double v[7];
    for (int i = 0; i < 7; ++i) {
      if (!(ls >> tok[i]))
        return core::Fail(where, "expected 7 numbers after the name, got ", std::to_string(i));
      char* end = nullptr;
      errno = 0;
      v[i] = std::strtod(tok[i].c_str(), &end);
      if (end == tok[i].c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v[i]))
        return core::Fail(where, "value ", std::to_string(i + 1), " \"", tok[i],
                          "\" is not a finite number");
    }
    std::string extra;
    if (ls >> extra) return core::Fail(where, "unexpected text \"", extra, "\" after the numbers");
    const double qn = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
    if (std::abs(qn - 1) > 1e-6)
      return core::Fail(where, "quaternion norm is ", std::to_string(qn), ", not 1");
    if (!seen.insert(s.name).second)
      return core::Fail(where, "scan \"", s.name, "\" appears twice");
    s.pose.qw = v[0] / qn;
    s.pose.qx = v[1] / qn;
    s.pose.qy = v[2] / qn;
    s.pose.qz = v[3] / qn;
    s.pose.t = {v[4], v[5], v[6]};
    tf.scans.push_back(std::move(s));
  }
  if (!header) return core::Fail(path, ": empty file (no \"pw-transforms 1\" header)");
  return tf;
}

core::Result<TransformsFile> ReadTransforms(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return core::Fail(path, ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  return ParseTransforms(ss.str(), path);
}

}  // namespace pw::reg
