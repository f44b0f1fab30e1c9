// Triangle mesh reader (PLY and OBJ): see io/mesh.h and docs/formats/mesh.md.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/mesh.h"

namespace pw::io {
namespace {

using core::Vec3d;

constexpr size_t kMaxPolygon = 1000;  // vertices per face

bool ParseDouble(std::string_view s, double& x) {
  auto r = std::from_chars(s.data(), s.data() + s.size(), x);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

// Appends the fan of polygon `idx` (already range-checked), dropping repeated-vertex triangles.
void AddPolygon(Mesh& m, const std::vector<uint32_t>& idx, const std::vector<int64_t>* uv_idx,
                const std::vector<std::pair<double, double>>* vt, bool& all_uv) {
  ++m.polygons;
  for (size_t k = 1; k + 1 < idx.size(); ++k) {
    const std::array<uint32_t, 3> f{idx[0], idx[k], idx[k + 1]};
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) {
      ++m.degenerate;
      continue;
    }
    m.faces.push_back(f);
    if (!uv_idx) continue;
    const int64_t a = (*uv_idx)[0], b = (*uv_idx)[k], c = (*uv_idx)[k + 1];
    std::array<double, 6> q{};
    if (a >= 0 && b >= 0 && c >= 0)
      q = {(*vt)[a].first,  (*vt)[a].second, (*vt)[b].first,
           (*vt)[b].second, (*vt)[c].first,  (*vt)[c].second};
    else
      all_uv = false;
    m.corner_uv.push_back(q);
  }
}

core::Result<Mesh> ParseObj(const std::string& data, const std::string& path) {
  Mesh m;
  std::vector<std::pair<double, double>> vt;
  std::vector<std::array<double, 3>> rgb;
  bool all_rgb = true, all_uv = true;
  std::istringstream is(data);
  std::string line;
  uint64_t lineno = 0;
  std::vector<uint32_t> idx;
  std::vector<int64_t> tidx;
  while (std::getline(is, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string tag;
    if (!(ls >> tag) || tag[0] == '#') continue;
    auto err = [&](const std::string& w) {
      return core::Fail(path, ": line ", std::to_string(lineno), ": ", w);
    };
    if (tag == "v") {
      std::vector<double> x;
      std::string w;
      while (ls >> w) {
        double d = 0;
        if (!ParseDouble(w, d)) return err("bad vertex value '" + w + "'");
        x.push_back(d);
      }
      if (x.size() != 3 && x.size() != 4 && x.size() != 6)
        return err("bad vertex (v x y z [w] or v x y z r g b)");
      const Vec3d p{x[0], x[1], x[2]};
      if (!core::IsFinite(p))
        return err("vertex " + std::to_string(m.vertices.size()) + " not finite");
      m.vertices.push_back(p);
      if (x.size() == 6) {
        rgb.push_back({x[3], x[4], x[5]});
      } else {
        all_rgb = false;
        rgb.push_back({0, 0, 0});
      }
    } else if (tag == "vt") {
      std::string a, b;
      double s = 0, t = 0;
      if (!(ls >> a) || !ParseDouble(a, s) || !std::isfinite(s))
        return err("bad texture coordinate");
      if (ls >> b && (!ParseDouble(b, t) || !std::isfinite(t)))
        return err("bad texture coordinate");
      vt.emplace_back(s, t);
    } else if (tag == "f") {
      idx.clear();
      tidx.clear();
      std::string w;
      while (ls >> w) {
        const size_t sl = w.find('/');
        const std::string a = w.substr(0, sl);
        int64_t vi = 0, ti = 0;
        auto r = std::from_chars(a.data(), a.data() + a.size(), vi);
        if (r.ec != std::errc() || r.ptr != a.data() + a.size())
          return err("bad face index '" + w + "'");
        if (vi < 0) vi = int64_t(m.vertices.size()) + vi + 1;
        if (vi < 1 || vi > int64_t(m.vertices.size()))
          return err("face vertex index " + a + " out of range (" +
                     std::to_string(m.vertices.size()) + " vertices so far)");
        int64_t t = -1;
        if (sl != std::string::npos) {
          std::string b = w.substr(sl + 1);
          b = b.substr(0, b.find('/'));
          if (!b.empty()) {
            auto r2 = std::from_chars(b.data(), b.data() + b.size(), ti);
            if (r2.ec != std::errc() || r2.ptr != b.data() + b.size())
              return err("bad texture index '" + w + "'");
            if (ti < 0) ti = int64_t(vt.size()) + ti + 1;
            if (ti < 1 || ti > int64_t(vt.size()))
              return err("texture index " + b + " out of range");
            t = ti - 1;
          }
        }
        idx.push_back(uint32_t(vi - 1));
        tidx.push_back(t);
        if (idx.size() > kMaxPolygon) return err("face with more than 1000 vertices");
      }
      if (idx.size() < 3) return err("face with fewer than 3 vertices");
      AddPolygon(m, idx, &tidx, &vt, all_uv);
    }
    // Other tags (vn, g, o, s, usemtl, mtllib, l, p) carry nothing a triangle mesh needs.
  }
  if (m.vertices.size() > uint64_t(UINT32_MAX)) return core::Fail(path, ": too many vertices");
  if (m.faces.empty())
    return core::Fail(path, m.degenerate ? ": every face is degenerate" : ": no faces");
  if (!all_uv || vt.empty()) m.corner_uv.clear();
  if (all_rgb && !rgb.empty()) {
    // Colours in [0, 1] (the usual extension); values above 1 are taken as 0-255.
    bool unit = true;
    for (const auto& c : rgb)
      for (double x : c) unit &= x <= 1.0;
    for (const auto& c : rgb) {
      Rgb16 o;
      uint16_t* d[3] = {&o.r, &o.g, &o.b};
      for (int k = 0; k < 3; ++k) {
        const double x = std::clamp(unit ? c[k] : c[k] / 255.0, 0.0, 1.0);
        if (!std::isfinite(c[k])) return core::Fail(path, ": vertex colour not finite");
        *d[k] = uint16_t(std::lround(x * 65535));
      }
      m.colors.push_back(o);
    }
  }
  return m;
}

enum class PType { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64, kBad };

PType ParseType(const std::string& s) {
  if (s == "char" || s == "int8") return PType::kInt8;
  if (s == "uchar" || s == "uint8") return PType::kUInt8;
  if (s == "short" || s == "int16") return PType::kInt16;
  if (s == "ushort" || s == "uint16") return PType::kUInt16;
  if (s == "int" || s == "int32") return PType::kInt32;
  if (s == "uint" || s == "uint32") return PType::kUInt32;
  if (s == "float" || s == "float32") return PType::kFloat32;
  if (s == "double" || s == "float64") return PType::kFloat64;
  return PType::kBad;
}

size_t TypeSize(PType t) {
  switch (t) {
    case PType::kInt8:
    case PType::kUInt8:
      return 1;
    case PType::kInt16:
    case PType::kUInt16:
      return 2;
    case PType::kFloat64:
      return 8;
    default:
      return 4;
  }
}

// Scale of a colour property: uchar x 257, ushort x 1, float x 65535.
double ColorScale(PType t) {
  if (t == PType::kUInt8 || t == PType::kInt8) return 257;
  if (t == PType::kFloat32 || t == PType::kFloat64) return 65535;
  return 1;
}

struct Prop {
  std::string name;
  PType type = PType::kBad, count_type = PType::kBad;
  bool list = false;
};
struct Elem {
  std::string name;
  uint64_t count = 0;
  std::vector<Prop> props;
};

core::Result<Mesh> ParsePly(const std::string& data, const std::string& path) {
  if (data.rfind("ply", 0) != 0) return core::Fail(path, ": not a PLY file (no 'ply' magic)");
  std::vector<Elem> elems;
  std::string format;
  size_t pos = 0, lineno = 0;
  bool ended = false;
  while (pos < data.size()) {
    const size_t eol = data.find('\n', pos);
    if (eol == std::string::npos) break;
    std::string line = data.substr(pos, eol - pos);
    pos = eol + 1;
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string w;
    ls >> w;
    auto err = [&](const std::string& what) {
      return core::Fail(path, ": header line ", std::to_string(lineno), ": ", what);
    };
    if (lineno == 1) {
      if (w != "ply") return err("not a PLY file");
      continue;
    }
    if (w == "end_header") {
      ended = true;
      break;
    }
    if (w == "format") {
      std::string version;
      ls >> format >> version;
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        return err("unknown format '" + format + "'");
      if (version != "1.0") return err("unsupported version '" + version + "'");
    } else if (w == "element") {
      Elem e;
      std::string count;
      if (!(ls >> e.name >> count)) return err("bad element line");
      auto r = std::from_chars(count.data(), count.data() + count.size(), e.count);
      if (r.ec != std::errc() || r.ptr != count.data() + count.size())
        return err("bad element count '" + count + "'");
      elems.push_back(e);
    } else if (w == "property") {
      if (elems.empty()) return err("property before any element");
      Prop p;
      std::string t;
      ls >> t;
      if (t == "list") {
        std::string ct;
        p.list = true;
        ls >> ct >> t;
        p.count_type = ParseType(ct);
        if (p.count_type == PType::kBad || p.count_type == PType::kFloat32 ||
            p.count_type == PType::kFloat64)
          return err("bad list count type '" + ct + "'");
      }
      p.type = ParseType(t);
      if (p.type == PType::kBad) return err("unknown property type '" + t + "'");
      if (!(ls >> p.name)) return err("property without a name");
      elems.back().props.push_back(p);
    } else if (w != "comment" && w != "obj_info" && !w.empty()) {
      return err("unknown keyword '" + w + "'");
    }
  }
  if (!ended) return core::Fail(path, ": PLY header without end_header");
  if (format.empty()) return core::Fail(path, ": PLY header without a format line");
  const bool ascii = format == "ascii", big = format == "binary_big_endian";
  const size_t body = pos;
  // ASCII tokens, and binary values, read in sequence.
  size_t tok = body;
  auto next_token = [&](std::string_view& out) -> bool {
    while (tok < data.size() && std::isspace(static_cast<unsigned char>(data[tok]))) ++tok;
    if (tok >= data.size()) return false;
    const size_t s = tok;
    while (tok < data.size() && !std::isspace(static_cast<unsigned char>(data[tok]))) ++tok;
    out = std::string_view(data).substr(s, tok - s);
    return true;
  };
  auto read = [&](PType t, double& out) -> bool {
    if (ascii) {
      std::string_view w;
      return next_token(w) && ParseDouble(w, out);
    }
    const size_t n = TypeSize(t);
    if (tok + n > data.size()) return false;
    unsigned char b[8];
    std::memcpy(b, data.data() + tok, n);
    tok += n;
    if (big) std::reverse(b, b + n);
    switch (t) {
      case PType::kInt8:
        out = int8_t(b[0]);
        break;
      case PType::kUInt8:
        out = b[0];
        break;
      case PType::kInt16: {
        int16_t x;
        std::memcpy(&x, b, 2);
        out = x;
        break;
      }
      case PType::kUInt16: {
        uint16_t x;
        std::memcpy(&x, b, 2);
        out = x;
        break;
      }
      case PType::kInt32: {
        int32_t x;
        std::memcpy(&x, b, 4);
        out = x;
        break;
      }
      case PType::kUInt32: {
        uint32_t x;
        std::memcpy(&x, b, 4);
        out = x;
        break;
      }
      case PType::kFloat32: {
        float x;
        std::memcpy(&x, b, 4);
        out = x;
        break;
      }
      default: {
        double x;
        std::memcpy(&x, b, 8);
        out = x;
        break;
      }
    }
    return true;
  };
  Mesh m;
  const Elem* vertex_elem = nullptr;
  for (const auto& e : elems)
    if (e.name == "vertex") vertex_elem = &e;
  if (!vertex_elem) return core::Fail(path, ": PLY without a vertex element");
  bool has_xyz[3] = {false, false, false};
  int color_props = 0;
  for (const auto& p : vertex_elem->props) {
    if (p.list) continue;
    if (p.name == "x") has_xyz[0] = true;
    if (p.name == "y") has_xyz[1] = true;
    if (p.name == "z") has_xyz[2] = true;
    if (p.name == "red" || p.name == "green" || p.name == "blue") ++color_props;
  }
  if (!has_xyz[0] || !has_xyz[1] || !has_xyz[2])
    return core::Fail(path, ": vertex element lacks x, y or z");
  const bool with_color = color_props == 3;
  const uint64_t nverts = vertex_elem->count;
  // Every element record takes at least one byte: a count beyond the file is a lie.
  for (const auto& e : elems)
    if (e.count > data.size() - body + 1)
      return core::Fail(path, ": element '", e.name, "' count ", std::to_string(e.count),
                        " exceeds the file size");
  if (nverts > uint64_t(UINT32_MAX)) return core::Fail(path, ": too many vertices");
  std::vector<uint32_t> idx;
  bool unused_uv = true;
  for (const auto& e : elems) {
    const bool is_vertex = &e == vertex_elem, is_face = e.name == "face";
    for (uint64_t i = 0; i < e.count; ++i) {
      auto where = [&](const std::string& what) {
        return core::Fail(path, ": ", e.name, " ", std::to_string(i), ": ", what);
      };
      Vec3d p;
      double c[3] = {0, 0, 0};
      idx.clear();
      bool face_read = false;
      for (const auto& pr : e.props) {
        double val = 0;
        if (pr.list) {
          double cnt = 0;
          if (!read(pr.count_type, cnt)) return where("truncated");
          if (!(cnt >= 0 && cnt <= double(kMaxPolygon)) || cnt != std::floor(cnt))
            return where("bad list count");
          const bool indices =
              is_face && !face_read && (pr.name == "vertex_indices" || pr.name == "vertex_index");
          for (int k = 0; k < int(cnt); ++k) {
            if (!read(pr.type, val)) return where("truncated");
            if (!indices) continue;
            if (!(val >= 0 && val < double(nverts)) || val != std::floor(val))
              return where("vertex index " + std::to_string(val) + " out of range (" +
                           std::to_string(nverts) + " vertices)");
            idx.push_back(uint32_t(val));
          }
          if (indices) face_read = true;
          continue;
        }
        if (!read(pr.type, val)) return where(ascii ? "not a number or truncated" : "truncated");
        if (!is_vertex) continue;
        if (pr.name == "x")
          p.x = val;
        else if (pr.name == "y")
          p.y = val;
        else if (pr.name == "z")
          p.z = val;
        else if (pr.name == "red")
          c[0] = val * ColorScale(pr.type);
        else if (pr.name == "green")
          c[1] = val * ColorScale(pr.type);
        else if (pr.name == "blue")
          c[2] = val * ColorScale(pr.type);
      }
      if (is_vertex) {
        if (!core::IsFinite(p)) return where("not finite");
        m.vertices.push_back(p);
        if (with_color) {
          Rgb16 o;
          uint16_t* d[3] = {&o.r, &o.g, &o.b};
          for (int k = 0; k < 3; ++k) {
            if (!std::isfinite(c[k])) return where("colour not finite");
            *d[k] = uint16_t(std::lround(std::clamp(c[k], 0.0, 65535.0)));
          }
          m.colors.push_back(o);
        }
      }
      if (is_face) {
        if (!face_read) return where("no vertex_indices");
        if (idx.size() < 3) return where("fewer than 3 vertices");
        AddPolygon(m, idx, nullptr, nullptr, unused_uv);
      }
    }
  }
  if (m.faces.empty() && m.degenerate == 0) return core::Fail(path, ": no faces");
  if (m.faces.empty()) return core::Fail(path, ": every face is degenerate");
  return m;
}

}  // namespace

core::Result<Mesh> ParseMesh(const std::string& data, MeshFormat format, const std::string& name) {
  return format == MeshFormat::kPly ? ParsePly(data, name) : ParseObj(data, name);
}

core::Result<Mesh> ReadMesh(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return core::Fail(path, ": cannot open mesh");
  std::ostringstream ss;
  ss << f.rdbuf();
  if (f.bad()) return core::Fail(path, ": read error");
  const std::string data = ss.str();
  if (data.rfind("ply", 0) == 0) return ParsePly(data, path);
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return std::tolower(ch); });
  if (ext == ".obj") return ParseObj(data, path);
  return core::Fail(path, ": unknown mesh format (expected PLY or OBJ)");
}

}  // namespace pw::io
