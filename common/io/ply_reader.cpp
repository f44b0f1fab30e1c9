// PLY reader (ascii, binary_little_endian, binary_big_endian): see docs/formats/ply.md.
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "io/source.h"

namespace pw::io {
namespace {

enum class PType { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

bool ParseType(std::string_view s, PType& t) {
  struct Name {
    const char* n;
    PType t;
  };
  static const Name kNames[] = {
      {"char", PType::kInt8},      {"int8", PType::kInt8},       {"uchar", PType::kUInt8},
      {"uint8", PType::kUInt8},    {"short", PType::kInt16},     {"int16", PType::kInt16},
      {"ushort", PType::kUInt16},  {"uint16", PType::kUInt16},   {"int", PType::kInt32},
      {"int32", PType::kInt32},    {"uint", PType::kUInt32},     {"uint32", PType::kUInt32},
      {"float", PType::kFloat32},  {"float32", PType::kFloat32}, {"double", PType::kFloat64},
      {"float64", PType::kFloat64}};
  for (const auto& n : kNames)
    if (s == n.n) {
      t = n.t;
      return true;
    }
  return false;
}

size_t TypeSize(PType t) {
  switch (t) {
    case PType::kInt8:
    case PType::kUInt8:
      return 1;
    case PType::kInt16:
    case PType::kUInt16:
      return 2;
    case PType::kInt32:
    case PType::kUInt32:
    case PType::kFloat32:
      return 4;
    case PType::kFloat64:
      return 8;
  }
  return 1;
}

bool IsFloat(PType t) { return t == PType::kFloat32 || t == PType::kFloat64; }

template <class T>
T LoadEndian(const unsigned char* p, bool big) {
  using U = std::conditional_t<
      sizeof(T) == 1, uint8_t,
      std::conditional_t<sizeof(T) == 2, uint16_t,
                         std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>>>;
  U u;
  std::memcpy(&u, p, sizeof(U));
  if (big) {
    if constexpr (sizeof(U) == 2) u = static_cast<U>((u >> 8) | (u << 8));
    if constexpr (sizeof(U) == 4) u = __builtin_bswap32(u);
    if constexpr (sizeof(U) == 8) u = __builtin_bswap64(u);
  }
  return std::bit_cast<T>(u);
}

double LoadValue(PType t, const unsigned char* p, bool big) {
  switch (t) {
    case PType::kInt8:
      return static_cast<int8_t>(p[0]);
    case PType::kUInt8:
      return p[0];
    case PType::kInt16:
      return LoadEndian<int16_t>(p, big);
    case PType::kUInt16:
      return LoadEndian<uint16_t>(p, big);
    case PType::kInt32:
      return LoadEndian<int32_t>(p, big);
    case PType::kUInt32:
      return LoadEndian<uint32_t>(p, big);
    case PType::kFloat32:
      return LoadEndian<float>(p, big);
    case PType::kFloat64:
      return LoadEndian<double>(p, big);
  }
  return 0;
}

struct Prop {
  std::string name;
  PType type = PType::kFloat32;
  bool list = false;
  PType count_type = PType::kUInt8;
  size_t offset = 0;  // within a fixed-size record
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Prop> props;
  bool fixed = true;  // no list properties
  size_t record_size = 0;
};

enum class Fmt { kAscii, kBinLE, kBinBE };

// Role of a vertex property.
enum Role { kX, kY, kZ, kI, kR, kG, kB, kNx, kNy, kNz, kRow, kCol, kScan, kNumRoles };

int RoleOf(const std::string& n) {
  static const std::pair<const char*, int> kMap[] = {{"x", kX},
                                                     {"y", kY},
                                                     {"z", kZ},
                                                     {"intensity", kI},
                                                     {"scalar_intensity", kI},
                                                     {"reflectance", kI},
                                                     {"scalar_reflectance", kI},
                                                     {"red", kR},
                                                     {"green", kG},
                                                     {"blue", kB},
                                                     {"diffuse_red", kR},
                                                     {"diffuse_green", kG},
                                                     {"diffuse_blue", kB},
                                                     {"r", kR},
                                                     {"g", kG},
                                                     {"b", kB},
                                                     {"nx", kNx},
                                                     {"ny", kNy},
                                                     {"nz", kNz},
                                                     {"normal_x", kNx},
                                                     {"normal_y", kNy},
                                                     {"normal_z", kNz},
                                                     {"row", kRow},
                                                     {"scan_row", kRow},
                                                     {"row_index", kRow},
                                                     {"col", kCol},
                                                     {"column", kCol},
                                                     {"scan_col", kCol},
                                                     {"scan_column", kCol},
                                                     {"col_index", kCol},
                                                     {"column_index", kCol},
                                                     {"scan", kScan},
                                                     {"scan_index", kScan}};
  for (const auto& [k, r] : kMap)
    if (n == k) return r;
  return -1;
}

double IntMax(PType t) {
  switch (t) {
    case PType::kInt8:
      return 127;
    case PType::kUInt8:
      return 255;
    case PType::kInt16:
      return 32767;
    case PType::kUInt16:
      return 65535;
    case PType::kInt32:
      return 2147483647.0;
    case PType::kUInt32:
      return 4294967295.0;
    default:
      return 1;
  }
}

class PlyReader final : public PointReader {
 public:
  explicit PlyReader(std::unique_ptr<Source> src) : src_(std::move(src)) {}

  core::Status Open() {
    PW_TRY(ParseHeader());
    PW_TRY(SkipToVertex());
    return core::Ok();
  }

  const ScanInfo& info() const override { return info_; }

  core::Result<size_t> Read(PointChunk& out, size_t max_points) override {
    out.clear();
    out.attributes = info_.attributes;
    if (failed_) return core::Fail(src_->name(), ": reading after an error");
    uint64_t left = vertex_->count - done_;
    size_t n = static_cast<size_t>(std::min<uint64_t>(left, max_points));
    if (n == 0) return size_t{0};
    out.reserve(n);
    auto r = fmt_ == Fmt::kAscii ? ReadAscii(out, n) : ReadBinary(out, n);
    if (!r.ok()) failed_ = true;
    return r;
  }

 private:
  core::Error HeaderFail(const std::string& what) const {
    return core::Fail(src_->name(), ": header line ", std::to_string(line_no_), ": ", what);
  }

  core::Status ParseHeader() {
    std::string line;
    std::vector<std::string_view> f;
    PW_TRY_ASSIGN(bool got, src_->ReadLine(line, 4096));
    line_no_ = 1;
    if (!got || line != "ply") {
      return core::Fail(src_->name(), ": offset 0: not a PLY file (no \"ply\" magic line)");
    }
    bool have_format = false;
    while (true) {
      if (src_->tell() > (4u << 20)) return HeaderFail("header longer than 4 MiB");
      PW_TRY_ASSIGN(bool more, src_->ReadLine(line, 65536));
      ++line_no_;
      if (!more) return HeaderFail("file ends inside the header (no end_header)");
      SplitFields(line, f);
      if (f.empty()) continue;
      if (f[0] == "comment" || f[0] == "obj_info") continue;
      if (f[0] == "end_header") break;
      if (f[0] == "format") {
        if (f.size() != 3) return HeaderFail("malformed format line");
        if (f[1] == "ascii")
          fmt_ = Fmt::kAscii;
        else if (f[1] == "binary_little_endian")
          fmt_ = Fmt::kBinLE;
        else if (f[1] == "binary_big_endian")
          fmt_ = Fmt::kBinBE;
        else
          return HeaderFail("unknown format \"" + std::string(f[1]) + "\"");
        if (f[2] != "1.0") return HeaderFail("unknown PLY version \"" + std::string(f[2]) + "\"");
        info_.format_version = std::string(f[1]) + " 1.0";
        have_format = true;
      } else if (f[0] == "element") {
        if (f.size() != 3) return HeaderFail("malformed element line");
        double c;
        if (!ParseNumber(f[2], c) || c < 0 || c != std::floor(c) || c > 1e18)
          return HeaderFail("bad element count \"" + std::string(f[2]) + "\"");
        if (elements_.size() >= 1024) return HeaderFail("too many elements");
        elements_.push_back({std::string(f[1]), static_cast<uint64_t>(c), {}, true, 0});
      } else if (f[0] == "property") {
        if (elements_.empty()) return HeaderFail("property before any element");
        Element& e = elements_.back();
        if (e.props.size() >= 4096) return HeaderFail("too many properties");
        Prop p;
        if (f.size() == 5 && f[1] == "list") {
          if (!ParseType(f[2], p.count_type) || !ParseType(f[3], p.type))
            return HeaderFail("unknown list property type");
          if (IsFloat(p.count_type)) return HeaderFail("list count type must be an integer");
          p.list = true;
          p.name = std::string(f[4]);
          e.fixed = false;
        } else if (f.size() == 3) {
          if (!ParseType(f[1], p.type))
            return HeaderFail("unknown property type \"" + std::string(f[1]) + "\"");
          p.name = std::string(f[2]);
          p.offset = e.record_size;
          e.record_size += TypeSize(p.type);
        } else {
          return HeaderFail("malformed property line");
        }
        e.props.push_back(std::move(p));
      } else {
        return HeaderFail("unknown header keyword \"" + std::string(f[0]) + "\"");
      }
    }
    if (!have_format) return HeaderFail("no format line before end_header");
    header_end_ = src_->tell();
    for (size_t i = 0; i < elements_.size(); ++i)
      if (elements_[i].name == "vertex") {
        vertex_index_ = i;
        break;
      }
    if (vertex_index_ == SIZE_MAX) return core::Fail(src_->name(), ": header: no vertex element");
    vertex_ = &elements_[vertex_index_];
    for (int& r : role_) r = -1;
    for (size_t i = 0; i < vertex_->props.size(); ++i) {
      const Prop& p = vertex_->props[i];
      int r = RoleOf(p.name);
      if (r < 0 || role_[r] >= 0) continue;
      if (p.list) {
        return core::Fail(src_->name(), ": header: vertex property \"", p.name,
                          "\" is a list, expected a scalar");
      }
      role_[r] = static_cast<int>(i);
    }
    if (role_[kX] < 0 || role_[kY] < 0 || role_[kZ] < 0)
      return core::Fail(src_->name(), ": header: vertex element lacks x, y or z");
    info_.path = src_->name();
    info_.format = "ply";
    info_.declared_points = vertex_->count;
    info_.count_known = true;
    uint32_t a = 0;
    if (role_[kI] >= 0) a |= kIntensity;
    if (role_[kR] >= 0 && role_[kG] >= 0 && role_[kB] >= 0) a |= kColor;
    if (role_[kNx] >= 0 && role_[kNy] >= 0 && role_[kNz] >= 0) a |= kNormal;
    if (role_[kRow] >= 0 && role_[kCol] >= 0) a |= kRowCol;
    if (role_[kScan] >= 0) a |= kScanIndex;
    info_.attributes = a;
    return core::Ok();
  }

  core::Status SkipToVertex() {
    TokenStream* ts = nullptr;
    if (fmt_ == Fmt::kAscii) {
      tokens_ = std::make_unique<TokenStream>(*src_, line_no_);
      ts = tokens_.get();
    }
    bool big = fmt_ == Fmt::kBinBE;
    for (size_t ei = 0; ei < vertex_index_; ++ei) {
      const Element& e = elements_[ei];
      if (e.props.empty()) continue;  // nothing stored, whatever the count
      if (ts) {
        for (uint64_t k = 0; k < e.count; ++k) {
          for (const Prop& p : e.props) {
            std::string_view tok;
            double v;
            PW_TRY_ASSIGN(bool got, ts->Next(tok));
            if (!got || !ParseNumber(tok, v))
              return ElementFail(e, k, ts->line(), "bad or missing value");
            if (p.list) {
              if (v < 0 || v != std::floor(v))
                return ElementFail(e, k, ts->line(), "bad list count");
              for (uint64_t j = 0; j < static_cast<uint64_t>(v); ++j) {
                PW_TRY_ASSIGN(bool g2, ts->Next(tok));
                if (!g2) return ElementFail(e, k, ts->line(), "file ends inside a list");
              }
            }
          }
        }
      } else if (e.fixed) {
        if (e.record_size && e.count > src_->remaining() / e.record_size) {
          return src_->Fail(src_->tell(), "element \"" + e.name + "\" declares " +
                                              std::to_string(e.count) + " items of " +
                                              std::to_string(e.record_size) +
                                              " bytes but the file is shorter");
        }
        PW_TRY(src_->Skip(e.count * e.record_size, "element " + e.name));
      } else {
        unsigned char buf[8];
        for (uint64_t k = 0; k < e.count; ++k) {
          for (const Prop& p : e.props) {
            if (!p.list) {
              PW_TRY(src_->Skip(TypeSize(p.type), "element " + e.name));
              continue;
            }
            PW_TRY(src_->ReadExact(buf, TypeSize(p.count_type), "list count of element " + e.name));
            double c = LoadValue(p.count_type, buf, big);
            if (c < 0) return src_->Fail(src_->tell(), "negative list count in element " + e.name);
            PW_TRY(src_->Skip(static_cast<uint64_t>(c) * TypeSize(p.type),
                              "list of element " + e.name));
          }
        }
      }
    }
    if (fmt_ != Fmt::kAscii && vertex_->fixed && vertex_->record_size &&
        vertex_->count > src_->remaining() / vertex_->record_size) {
      return src_->Fail(src_->tell(), "vertex element declares " + std::to_string(vertex_->count) +
                                          " points of " + std::to_string(vertex_->record_size) +
                                          " bytes, but only " + std::to_string(src_->remaining()) +
                                          " bytes follow");
    }
    return core::Ok();
  }

  core::Error ElementFail(const Element& e, uint64_t k, uint64_t line, const std::string& what) {
    return core::Fail(src_->name(), ": line ", std::to_string(line), ": ", e.name, " ",
                      std::to_string(k), ": ", what);
  }

  // Stores the vertex values (one per role, NaN when absent) into the chunk.
  core::Status Emit(PointChunk& out, const double* v, const PType* types) {
    core::Vec3d p{v[kX], v[kY], v[kZ]};
    if (!core::IsFinite(p)) {
      return core::Fail(src_->name(), ": vertex ", std::to_string(done_),
                        ": non-finite coordinate (", FormatDouble(p.x), ", ", FormatDouble(p.y),
                        ", ", FormatDouble(p.z), ")");
    }
    out.position.push_back(p);
    uint32_t a = info_.attributes;
    if (a & kIntensity) {
      double i = v[kI];
      if (!IsFloat(types[kI])) i /= IntMax(types[kI]);
      out.intensity.push_back(static_cast<float>(i));
    }
    if (a & kColor) {
      auto conv = [](double c, PType t) -> uint16_t {
        if (IsFloat(t))
          c = c * 65535.0;
        else if (t == PType::kUInt8 || t == PType::kInt8)
          c = c * 257.0;
        if (!(c >= 0)) c = 0;  // also NaN
        if (c > 65535) c = 65535;
        return static_cast<uint16_t>(std::lround(c));
      };
      out.color.push_back({conv(v[kR], types[kR]), conv(v[kG], types[kG]), conv(v[kB], types[kB])});
    }
    if (a & kNormal) {
      out.normal.push_back(
          {static_cast<float>(v[kNx]), static_cast<float>(v[kNy]), static_cast<float>(v[kNz])});
    }
    if (a & kRowCol) {
      for (int r : {kRow, kCol}) {
        double c = v[r];
        if (!(c >= -2147483648.0 && c <= 2147483647.0)) {
          return core::Fail(src_->name(), ": vertex ", std::to_string(done_), ": ",
                            r == kRow ? "row" : "col", " index ", FormatDouble(c), " out of range");
        }
        (r == kRow ? out.row : out.col).push_back(static_cast<int32_t>(c));
      }
    }
    if (a & kScanIndex) {
      double c = v[kScan];
      if (!(c >= 0 && c <= 65535))
        return core::Fail(src_->name(), ": vertex ", std::to_string(done_),
                          ": scan index out of range");
      out.scan.push_back(static_cast<uint16_t>(c));
    }
    ++done_;
    return core::Ok();
  }

  core::Result<size_t> ReadBinary(PointChunk& out, size_t n) {
    bool big = fmt_ == Fmt::kBinBE;
    const Element& e = *vertex_;
    PType types[kNumRoles];
    for (int r = 0; r < kNumRoles; ++r)
      types[r] = role_[r] >= 0 ? e.props[role_[r]].type : PType::kFloat32;
    double v[kNumRoles];
    if (e.fixed) {
      size_t rs = e.record_size;
      struct Active {
        int role;
        size_t offset;
        PType type;
      };
      Active active[kNumRoles];
      int na = 0;
      for (int r = 0; r < kNumRoles; ++r) {
        v[r] = 0;
        if (role_[r] >= 0) active[na++] = {r, e.props[role_[r]].offset, types[r]};
      }
      constexpr size_t kBlock = 1 << 16;
      size_t done = 0;
      while (done < n) {
        size_t k = std::min(kBlock, n - done);
        buf_.resize(k * rs);
        PW_TRY(src_->ReadExact(buf_.data(), k * rs, "vertex " + std::to_string(done_)));
        for (size_t i = 0; i < k; ++i) {
          const unsigned char* rec = buf_.data() + i * rs;
          for (int a = 0; a < na; ++a) {
            v[active[a].role] = LoadValue(active[a].type, rec + active[a].offset, big);
          }
          PW_TRY(Emit(out, v, types));
        }
        done += k;
      }
      return n;
    }
    // Vertex with list properties: property by property.
    unsigned char b[8];
    for (size_t i = 0; i < n; ++i) {
      for (int r = 0; r < kNumRoles; ++r) v[r] = 0;
      for (size_t pi = 0; pi < e.props.size(); ++pi) {
        const Prop& p = e.props[pi];
        std::string what = "vertex " + std::to_string(done_);
        if (p.list) {
          PW_TRY(src_->ReadExact(b, TypeSize(p.count_type), what));
          double c = LoadValue(p.count_type, b, big);
          if (c < 0) return src_->Fail(src_->tell(), "negative list count in " + what);
          PW_TRY(src_->Skip(static_cast<uint64_t>(c) * TypeSize(p.type), what));
          continue;
        }
        PW_TRY(src_->ReadExact(b, TypeSize(p.type), what));
        double val = LoadValue(p.type, b, big);
        for (int r = 0; r < kNumRoles; ++r)
          if (role_[r] == static_cast<int>(pi)) v[r] = val;
      }
      PW_TRY(Emit(out, v, types));
    }
    return n;
  }

  core::Result<size_t> ReadAscii(PointChunk& out, size_t n) {
    const Element& e = *vertex_;
    PType types[kNumRoles];
    for (int r = 0; r < kNumRoles; ++r)
      types[r] = role_[r] >= 0 ? e.props[role_[r]].type : PType::kFloat32;
    // property index -> role (or -1)
    std::vector<int> role_of(e.props.size(), -1);
    for (int r = 0; r < kNumRoles; ++r)
      if (role_[r] >= 0) role_of[role_[r]] = r;
    double v[kNumRoles];
    std::string_view tok;
    for (size_t i = 0; i < n; ++i) {
      for (int r = 0; r < kNumRoles; ++r) v[r] = 0;
      for (size_t pi = 0; pi < e.props.size(); ++pi) {
        const Prop& p = e.props[pi];
        PW_TRY_ASSIGN(bool got, tokens_->Next(tok));
        if (!got) {
          return core::Fail(src_->name(), ": line ", std::to_string(tokens_->line()), ": vertex ",
                            std::to_string(done_), ": file ends after ", std::to_string(done_),
                            " of ", std::to_string(e.count), " declared vertices");
        }
        double val;
        if (!ParseNumber(tok, val)) {
          return core::Fail(src_->name(), ": line ", std::to_string(tokens_->line()), ": vertex ",
                            std::to_string(done_), ": property ", p.name, ": \"", std::string(tok),
                            "\" is not a number");
        }
        if (p.list) {
          if (val < 0 || val != std::floor(val))
            return ElementFail(e, done_, tokens_->line(), "bad list count");
          for (uint64_t j = 0; j < static_cast<uint64_t>(val); ++j) {
            PW_TRY_ASSIGN(bool g2, tokens_->Next(tok));
            if (!g2) return ElementFail(e, done_, tokens_->line(), "file ends inside a list");
          }
          continue;
        }
        if (role_of[pi] >= 0) v[role_of[pi]] = val;
      }
      PW_TRY(Emit(out, v, types));
    }
    return n;
  }

  std::unique_ptr<Source> src_;
  std::unique_ptr<TokenStream> tokens_;
  ScanInfo info_;
  Fmt fmt_ = Fmt::kAscii;
  std::vector<Element> elements_;
  size_t vertex_index_ = SIZE_MAX;
  const Element* vertex_ = nullptr;
  int role_[kNumRoles];
  uint64_t line_no_ = 0;
  uint64_t header_end_ = 0;
  uint64_t done_ = 0;
  bool failed_ = false;
  std::vector<unsigned char> buf_;
};

}  // namespace

core::Result<std::unique_ptr<PointReader>> OpenPlyReader(std::unique_ptr<Source> src) {
  auto r = std::make_unique<PlyReader>(std::move(src));
  PW_TRY(r->Open());
  return std::unique_ptr<PointReader>(std::move(r));
}

}  // namespace pw::io
