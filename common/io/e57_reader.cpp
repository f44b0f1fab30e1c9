#include "io/e57_reader.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "io/e57_pages.h"
#include "io/e57_xml.h"
#include "io/rtpi.h"

namespace pw::io {
namespace {

using core::Fail;
using e57::PagedFile;
using e57::XmlElement;

constexpr uint64_t kMaxXmlBytes = uint64_t(256) << 20;
constexpr size_t kBatch = 1 << 16;

std::string_view Trim(std::string_view s) {
  while (!s.empty() &&
         (s.front() == ' ' || s.front() == '\t' || s.front() == '\n' || s.front() == '\r'))
    s.remove_prefix(1);
  while (!s.empty() &&
         (s.back() == ' ' || s.back() == '\t' || s.back() == '\n' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

bool ParseI64(std::string_view s, int64_t* out) {
  s = Trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return !s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool ParseF64(std::string_view s, double* out) {
  s = Trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return !s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size();
}

// Field roles the reader understands (top-level children of the points prototype).
enum Role : int {
  kCartX,
  kCartY,
  kCartZ,
  kSphR,
  kSphAz,
  kSphEl,
  kCartInvalid,
  kSphInvalid,
  kInt,
  kRed,
  kGreen,
  kBlue,
  kRowIdx,
  kColIdx,
  kIntInvalid,
  kColorInvalid,
  kNormX,
  kNormY,
  kNormZ,
  kRoleCount
};

int RoleOf(const XmlElement& e) {
  static const std::array<std::string_view, kRoleCount> names = {"cartesianX",
                                                                 "cartesianY",
                                                                 "cartesianZ",
                                                                 "sphericalRange",
                                                                 "sphericalAzimuth",
                                                                 "sphericalElevation",
                                                                 "cartesianInvalidState",
                                                                 "sphericalInvalidState",
                                                                 "intensity",
                                                                 "colorRed",
                                                                 "colorGreen",
                                                                 "colorBlue",
                                                                 "rowIndex",
                                                                 "columnIndex",
                                                                 "isIntensityInvalid",
                                                                 "isColorInvalid",
                                                                 "normalX",
                                                                 "normalY",
                                                                 "normalZ"};
  bool prefixed = e.name.find(':') != std::string::npos;
  std::string_view n = e.local_name();
  for (int r = 0; r < kRoleCount; ++r) {
    if (n != names[size_t(r)]) continue;
    if ((r >= kNormX) != prefixed) return -1;  // normals live in an extension namespace
    return r;
  }
  return -1;
}

enum class FieldType { kInteger, kScaledInteger, kFloat, kDouble, kString };

struct Field {
  std::string path;  // e.g. "cartesianX"
  FieldType type = FieldType::kInteger;
  int64_t min = std::numeric_limits<int64_t>::min();
  int64_t max = std::numeric_limits<int64_t>::max();
  double scale = 1, offset = 0;
  unsigned bits = 64;
  double fmin = -std::numeric_limits<double>::max(), fmax = std::numeric_limits<double>::max();
  bool has_fmin = false, has_fmax = false;
};

unsigned BitLength(uint64_t v) { return v == 0 ? 0u : unsigned(64 - __builtin_clzll(v)); }

struct ScanPlan {
  std::string where;  // "data3D/0"
  std::string name;
  Pose pose;
  uint64_t records = 0;
  uint64_t section_logical = 0, section_end = 0, data_logical = 0;
  std::vector<Field> fields;
  std::array<int, kRoleCount> role{};
  bool cartesian = true;
  double int_lo = 0, int_hi = 1;
  std::array<double, 3> col_lo{}, col_hi{};
  bool has_bounds = false;
  core::Box3d bounds;  // local frame
};

// Value of a Float / Integer / ScaledInteger element (text, with E57's defaults).
core::Result<double> NumberOf(const XmlElement& e, const std::string& where) {
  const std::string* type = e.attribute("type");
  std::string_view text = Trim(e.text);
  if (!type) return Fail(where, ": element has no type attribute");
  if (*type == "Float") {
    double v = 0;
    if (!text.empty() && !ParseF64(text, &v))
      return Fail(where, ": Float value \"", std::string(text), "\" is not a number");
    return v;
  }
  if (*type == "Integer" || *type == "ScaledInteger") {
    int64_t raw = 0;
    if (!text.empty() && !ParseI64(text, &raw))
      return Fail(where, ": ", *type, " value \"", std::string(text), "\" is not an integer");
    if (*type == "Integer") return double(raw);
    double scale = 1, offset = 0;
    if (const auto* s = e.attribute("scale"); s && !ParseF64(*s, &scale))
      return Fail(where, ": scale \"", *s, "\" is not a number");
    if (const auto* o = e.attribute("offset"); o && !ParseF64(*o, &offset))
      return Fail(where, ": offset \"", *o, "\" is not a number");
    return double(raw) * scale + offset;
  }
  return Fail(where, ": expected a Float, Integer or ScaledInteger, found type ", *type);
}

core::Result<Field> ParseField(const XmlElement& e, const std::string& where) {
  Field f;
  const std::string* type = e.attribute("type");
  if (!type) return Fail(where, ": prototype element has no type attribute");
  auto get_i64 = [&](const char* key, int64_t* v) -> core::Status {
    if (const auto* s = e.attribute(key); s && !ParseI64(*s, v))
      return Fail(where, ": attribute ", key, "=\"", *s, "\" is not an integer");
    return core::Ok();
  };
  auto get_f64 = [&](const char* key, double* v, bool* present) -> core::Status {
    const auto* s = e.attribute(key);
    if (present) *present = s != nullptr;
    if (s && !ParseF64(*s, v))
      return Fail(where, ": attribute ", key, "=\"", *s, "\" is not a number");
    return core::Ok();
  };
  if (*type == "Integer" || *type == "ScaledInteger") {
    f.type = *type == "Integer" ? FieldType::kInteger : FieldType::kScaledInteger;
    PW_TRY(get_i64("minimum", &f.min));
    PW_TRY(get_i64("maximum", &f.max));
    if (f.min > f.max)
      return Fail(where, ": minimum ", std::to_string(f.min), " is greater than maximum ",
                  std::to_string(f.max));
    f.bits = BitLength(uint64_t(f.max) - uint64_t(f.min));
    if (f.type == FieldType::kScaledInteger) {
      PW_TRY(get_f64("scale", &f.scale, nullptr));
      PW_TRY(get_f64("offset", &f.offset, nullptr));
      if (!std::isfinite(f.scale) || f.scale == 0 || !std::isfinite(f.offset))
        return Fail(where, ": ScaledInteger needs a finite non-zero scale and a finite offset");
    }
  } else if (*type == "Float") {
    const std::string* prec = e.attribute("precision");
    if (!prec || *prec == "double") {
      f.type = FieldType::kDouble;
      f.bits = 64;
    } else if (*prec == "single") {
      f.type = FieldType::kFloat;
      f.bits = 32;
    } else {
      return Fail(where, ": unknown Float precision \"", *prec, "\" (expected single or double)");
    }
    PW_TRY(get_f64("minimum", &f.fmin, &f.has_fmin));
    PW_TRY(get_f64("maximum", &f.fmax, &f.has_fmax));
  } else if (*type == "String") {
    f.type = FieldType::kString;
    f.bits = 0;
  } else {
    return Fail(where, ": type ", *type, " is not allowed in a CompressedVector prototype");
  }
  return f;
}

// Depth-first list of the prototype's terminal nodes: one bytestream each, in this order.
core::Status FlattenPrototype(const XmlElement& e, const std::string& where, int depth,
                              std::vector<Field>& fields, std::array<int, kRoleCount>& role) {
  for (size_t i = 0; i < e.children.size(); ++i) {
    const XmlElement& c = e.children[i];
    std::string cw = where + "/" + c.name;
    const std::string* type = c.attribute("type");
    if (type && (*type == "Structure" || *type == "Vector")) {
      PW_TRY(FlattenPrototype(c, cw, depth + 1, fields, role));
      continue;
    }
    PW_TRY_ASSIGN(Field f, ParseField(c, cw));
    f.path = c.name;
    int r = depth == 0 ? RoleOf(c) : -1;
    if (r >= 0) {
      if (role[size_t(r)] >= 0) return Fail(cw, ": field appears twice in the prototype");
      if (f.type == FieldType::kString)
        return Fail(cw, ": field has type String, expected a number");
      role[size_t(r)] = int(fields.size());
    }
    fields.push_back(std::move(f));
    if (fields.size() > 65535) return Fail(where, ": more than 65535 fields in the prototype");
  }
  return core::Ok();
}

// Limits of an attribute: from the scan's limits element when present, else the field's range.
core::Status Limits(const XmlElement* limits, const char* min_name, const char* max_name,
                    const Field& f, const std::string& where, double* lo, double* hi) {
  switch (f.type) {
    case FieldType::kInteger:
      *lo = double(f.min);
      *hi = double(f.max);
      break;
    case FieldType::kScaledInteger:
      *lo = double(f.min) * f.scale + f.offset;
      *hi = double(f.max) * f.scale + f.offset;
      if (*lo > *hi) std::swap(*lo, *hi);
      break;
    default:
      *lo = f.has_fmin ? f.fmin : 0.0;
      *hi = f.has_fmax ? f.fmax : 1.0;
      break;
  }
  if (limits) {
    if (const XmlElement* m = limits->child(min_name)) {
      PW_TRY_ASSIGN(*lo, NumberOf(*m, where + "/" + min_name));
    }
    if (const XmlElement* m = limits->child(max_name)) {
      PW_TRY_ASSIGN(*hi, NumberOf(*m, where + "/" + max_name));
    }
  }
  if (!std::isfinite(*lo) || !std::isfinite(*hi))
    return Fail(where, ": limits of ", f.path, " are not finite");
  return core::Ok();
}

core::Result<ScanPlan> ParseScan(const XmlElement& vc, size_t index, PagedFile& file) {
  ScanPlan p;
  const std::string path = file.path();
  p.where = "data3D/" + std::to_string(index);
  const std::string w = path + ": " + p.where;
  if (const XmlElement* n = vc.child("name")) p.name = std::string(Trim(n->text));
  if (p.name.empty()) p.name = "scan" + std::to_string(index);

  if (const XmlElement* pose = vc.child("pose")) {
    if (const XmlElement* rot = pose->child("rotation")) {
      double q[4] = {1, 0, 0, 0};
      const char* names[4] = {"w", "x", "y", "z"};
      for (int i = 0; i < 4; ++i) {
        const XmlElement* c = rot->child(names[i]);
        if (!c) return Fail(w, "/pose/rotation: missing ", names[i]);
        PW_TRY_ASSIGN(q[i], NumberOf(*c, w + "/pose/rotation/" + names[i]));
      }
      double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      if (!std::isfinite(n) || n < 1e-9)
        return Fail(w, "/pose/rotation: quaternion is zero or not finite");
      if (std::fabs(n - 1) > 1e-15)
        for (double& v : q) v /= n;
      p.pose.qw = q[0];
      p.pose.qx = q[1];
      p.pose.qy = q[2];
      p.pose.qz = q[3];
    }
    if (const XmlElement* tr = pose->child("translation")) {
      const char* names[3] = {"x", "y", "z"};
      for (int i = 0; i < 3; ++i) {
        const XmlElement* c = tr->child(names[i]);
        if (!c) return Fail(w, "/pose/translation: missing ", names[i]);
        PW_TRY_ASSIGN(p.pose.t[i], NumberOf(*c, w + "/pose/translation/" + names[i]));
        if (!std::isfinite(p.pose.t[i])) return Fail(w, "/pose/translation: not finite");
      }
    }
  }

  if (const XmlElement* cb = vc.child("cartesianBounds")) {
    const char* names[6] = {"xMinimum", "yMinimum", "zMinimum", "xMaximum", "yMaximum", "zMaximum"};
    double v[6];
    bool all = true;
    for (int i = 0; i < 6; ++i) {
      const XmlElement* c = cb->child(names[i]);
      if (!c) {
        all = false;
        break;
      }
      PW_TRY_ASSIGN(v[i], NumberOf(*c, w + "/cartesianBounds/" + names[i]));
      if (!std::isfinite(v[i])) all = false;
    }
    if (all && v[0] <= v[3] && v[1] <= v[4] && v[2] <= v[5]) {
      p.has_bounds = true;
      p.bounds = core::Box3d({v[0], v[1], v[2]}, {v[3], v[4], v[5]});
    }
  }

  const XmlElement* pts = vc.child("points");
  if (!pts) return Fail(w, ": no points element");
  const std::string pw = w + "/points";
  if (const auto* t = pts->attribute("type"); !t || *t != "CompressedVector")
    return Fail(pw, ": expected type CompressedVector");
  int64_t records = 0, file_offset = 0;
  const std::string* rc = pts->attribute("recordCount");
  if (!rc || !ParseI64(*rc, &records) || records < 0)
    return Fail(pw, ": missing or bad recordCount");
  const std::string* fo = pts->attribute("fileOffset");
  if (!fo || !ParseI64(*fo, &file_offset) || file_offset < 0)
    return Fail(pw, ": missing or bad fileOffset");
  p.records = uint64_t(records);

  const XmlElement* proto = pts->child("prototype");
  if (!proto) return Fail(pw, ": no prototype");
  p.role.fill(-1);
  PW_TRY(FlattenPrototype(*proto, pw + "/prototype", 0, p.fields, p.role));
  auto has = [&](int r) { return p.role[size_t(r)] >= 0; };
  if (has(kCartX) && has(kCartY) && has(kCartZ)) {
    p.cartesian = true;
  } else if (has(kSphR) && has(kSphAz) && has(kSphEl)) {
    p.cartesian = false;
  } else {
    return Fail(pw, "/prototype: neither cartesianX/Y/Z nor sphericalRange/Azimuth/Elevation");
  }
  if (has(kNormX) + has(kNormY) + has(kNormZ) != 0 && !(has(kNormX) && has(kNormY) && has(kNormZ)))
    return Fail(pw, "/prototype: normals need all of normalX, normalY, normalZ");

  if (const XmlElement* codecs = pts->child("codecs")) {
    for (size_t i = 0; i < codecs->children.size(); ++i) {
      const XmlElement& c = codecs->children[i];
      if (c.child("bitPackCodec")) continue;
      std::string which;
      for (const auto& cc : c.children)
        if (cc.name != "inputs") which += (which.empty() ? "" : ",") + cc.name;
      return Fail(pw, "/codecs/", std::to_string(i), ": codec ", which.empty() ? c.name : which,
                  " is not supported (only bitPackCodec)");
    }
  }

  const XmlElement* il = vc.child("intensityLimits");
  if (has(kInt))
    PW_TRY(Limits(il, "intensityMinimum", "intensityMaximum", p.fields[size_t(p.role[kInt])],
                  w + "/intensityLimits", &p.int_lo, &p.int_hi));
  const XmlElement* cl = vc.child("colorLimits");
  const char* cmin[3] = {"colorRedMinimum", "colorGreenMinimum", "colorBlueMinimum"};
  const char* cmax[3] = {"colorRedMaximum", "colorGreenMaximum", "colorBlueMaximum"};
  for (int c = 0; c < 3; ++c)
    if (has(kRed + c))
      PW_TRY(Limits(cl, cmin[c], cmax[c], p.fields[size_t(p.role[size_t(kRed + c)])],
                    w + "/colorLimits", &p.col_lo[size_t(c)], &p.col_hi[size_t(c)]));

  // The binary section.
  uint64_t sec = 0;
  if (uint64_t(file_offset) >= file.header().file_physical_length ||
      !e57::PhysicalToLogical(uint64_t(file_offset), &sec))
    return Fail(pw, ": fileOffset ", std::to_string(file_offset), " is outside the file's data");
  uint8_t h[32];
  PW_TRY(file.Read(sec, h, 32));
  const std::string at = path + ": section at physical offset " + std::to_string(file_offset);
  if (h[0] != 1)
    return Fail(at, " (", p.where, "/points): sectionId is ", std::to_string(h[0]),
                ", expected 1 (CompressedVector)");
  uint64_t len = e57::LoadU64(h + 8), data_phys = e57::LoadU64(h + 16);
  if (len < 32 || len > file.logical_length() - sec)
    return Fail(at, ": sectionLogicalLength ", std::to_string(len),
                " runs past the end of the file");
  p.section_logical = sec;
  p.section_end = sec + len;
  // The data must be able to hold every record: this bounds the work a hostile recordCount can
  // ask for (zero-width records, all fields constant, are limited separately).
  uint64_t bits_per_record = 0;  // at most 65535 fields of 64 bits: no overflow
  for (const auto& f : p.fields) bits_per_record += f.type == FieldType::kString ? 8 : f.bits;
  if (bits_per_record > 0 && p.records > len * 8 / bits_per_record)
    return Fail(at, " (", p.where, "/points): recordCount ", std::to_string(p.records),
                " needs more data than the section's ", std::to_string(len), " bytes hold");
  if (bits_per_record == 0 && p.records > (uint64_t(1) << 32))
    return Fail(pw, ": recordCount ", std::to_string(p.records),
                " of zero-width records is implausible");
  if (p.records > 0) {
    uint64_t dl = 0;
    if (!e57::PhysicalToLogical(data_phys, &dl) || dl < sec + 32 || dl >= p.section_end)
      return Fail(at, ": dataPhysicalOffset ", std::to_string(data_phys),
                  " is not inside the section");
    p.data_logical = dl;
  }
  return p;
}

// One bytestream of a CompressedVector: walks the data packets and yields its bits in order.
class BitStream {
 public:
  BitStream(PagedFile* file, const ScanPlan* plan, unsigned index)
      : file_(file), plan_(plan), index_(index), next_(plan->data_logical) {}

  // bits in 1..32; false when the current packet's buffer is exhausted (call NextPacket).
  bool ReadFast(unsigned bits, uint64_t& v) {
    while (nbits_ < bits) {
      if (pos_ == buf_.size()) return false;
      acc_ |= uint64_t(buf_[pos_++]) << nbits_;
      nbits_ += 8;
    }
    v = acc_ & ((uint64_t(1) << bits) - 1);
    acc_ >>= bits;
    nbits_ -= bits;
    return true;
  }

  core::Result<uint64_t> Read(unsigned bits, uint64_t record) {
    if (bits == 0) return uint64_t(0);
    if (bits > 32) {
      PW_TRY_ASSIGN(uint64_t lo, Read(32, record));
      PW_TRY_ASSIGN(uint64_t hi, Read(bits - 32, record));
      return lo | hi << 32;
    }
    uint64_t v = 0;
    while (!ReadFast(bits, v)) PW_TRY(NextPacket(record));
    return v;
  }

  core::Status NextPacket(uint64_t record) {
    const std::string& path = file_->path();
    const Field& f = plan_->fields[index_];
    for (;;) {
      if (next_ + 4 > plan_->section_end)
        return Fail(path, ": ", plan_->where, "/points: bytestream ", std::to_string(index_), " (",
                    f.path, ") ends at record ", std::to_string(record), " of ",
                    std::to_string(plan_->records), " (section ends at physical offset ",
                    std::to_string(e57::LogicalToPhysical(plan_->section_end)), ")");
      const uint64_t at = next_;
      auto where = [&]() {
        return path + ": packet at physical offset " + std::to_string(e57::LogicalToPhysical(at)) +
               " (" + plan_->where + "/points)";
      };
      uint8_t h[6];
      PW_TRY(file_->Read(at, h, 4));
      const uint64_t len = uint64_t(e57::LoadU16(h + 2)) + 1;
      if (len < 4) return Fail(where(), ": packet length ", std::to_string(len), " is too short");
      if (at + len > plan_->section_end)
        return Fail(where(), ": packet of ", std::to_string(len),
                    " bytes runs past the end of its section (truncated)");
      next_ = at + len;
      if (h[0] == 0 || h[0] == 2) continue;  // index and empty packets carry no bytestream data
      if (h[0] != 1) return Fail(where(), ": unknown packet type ", std::to_string(h[0]));
      if (len < 6) return Fail(where(), ": data packet shorter than its header");
      PW_TRY(file_->Read(at + 4, h + 4, 2));
      const unsigned count = e57::LoadU16(h + 4);
      if (count != plan_->fields.size())
        return Fail(where(), ": data packet has ", std::to_string(count),
                    " bytestreams but the prototype has ", std::to_string(plan_->fields.size()),
                    " fields");
      const uint64_t head = 6 + 2 * uint64_t(count);
      if (head > len) return Fail(where(), ": bytestream length table runs past the packet's end");
      lengths_.resize(2 * size_t(count));
      PW_TRY(file_->Read(at + 6, lengths_.data(), lengths_.size()));
      uint64_t before = 0, total = 0;
      for (unsigned i = 0; i < count; ++i) {
        uint64_t l = e57::LoadU16(lengths_.data() + 2 * i);
        if (i < index_) before += l;
        total += l;
      }
      if (head + total > len)
        return Fail(where(), ": bytestream buffers (", std::to_string(total),
                    " bytes) overflow the packet (", std::to_string(len), " bytes)");
      const size_t mine = e57::LoadU16(lengths_.data() + 2 * index_);
      if (mine == 0) continue;
      buf_.resize(mine);
      PW_TRY(file_->Read(at + head + before, buf_.data(), mine));
      pos_ = 0;
      return core::Ok();
    }
  }

 private:
  PagedFile* file_;
  const ScanPlan* plan_;
  unsigned index_;
  uint64_t next_;
  std::vector<uint8_t> buf_, lengths_;
  size_t pos_ = 0;
  uint64_t acc_ = 0;
  unsigned nbits_ = 0;
};

class E57Reader final : public PointReader {
 public:
  core::Status Init(const std::string& path) {
    PW_TRY_ASSIGN(file_, PagedFile::Open(path));
    const auto& hd = file_->header();
    if (hd.xml_logical_length > kMaxXmlBytes)
      return Fail(path, ": xmlLogicalLength ", std::to_string(hd.xml_logical_length),
                  " is larger than this reader's limit of 256 MiB");
    uint64_t xml_logical = 0;
    e57::PhysicalToLogical(hd.xml_physical_offset, &xml_logical);
    std::string xml(size_t(hd.xml_logical_length), '\0');
    PW_TRY(file_->Read(xml_logical, xml.data(), xml.size()));
    auto doc = e57::ParseXml(xml);
    if (!doc.ok())
      return Fail(path, ": XML section at physical offset ", std::to_string(hd.xml_physical_offset),
                  ": ", doc.error().message);
    const XmlElement& root = *doc;
    if (root.name != "e57Root")
      return Fail(path, ": XML root element is <", root.name, ">, expected <e57Root>");
    info_.path = path;
    info_.format = "e57";
    info_.format_version = std::to_string(hd.major) + "." + std::to_string(hd.minor);
    info_.count_known = true;
    info_.attributes = kScanIndex;
    bool all_bounds = true;
    if (const XmlElement* d3 = root.child("data3D")) {
      if (d3->children.size() > 65536)
        return Fail(path, ": data3D: more than 65536 scans (scan index is 16-bit)");
      for (size_t i = 0; i < d3->children.size(); ++i) {
        PW_TRY_ASSIGN(ScanPlan p, ParseScan(d3->children[i], i, *file_));
        auto has = [&](int r) { return p.role[size_t(r)] >= 0; };
        if (has(kInt)) info_.attributes |= kIntensity;
        if (has(kRed) || has(kGreen) || has(kBlue)) info_.attributes |= kColor;
        if (has(kRowIdx) || has(kColIdx)) info_.attributes |= kRowCol;
        if (has(kNormX)) info_.attributes |= kNormal;
        ScanDesc d;
        d.name = p.name;
        d.pose = p.pose;
        d.points = p.records;
        info_.scans.push_back(d);
        info_.declared_points += p.records;
        if (p.has_bounds) {
          for (int c = 0; c < 8; ++c) {
            core::Vec3d v{c & 1 ? p.bounds.max.x : p.bounds.min.x,
                          c & 2 ? p.bounds.max.y : p.bounds.min.y,
                          c & 4 ? p.bounds.max.z : p.bounds.min.z};
            info_.declared_bounds.extend(PoseApply(p.pose, v));
          }
        } else {
          all_bounds = false;
        }
        plans_.push_back(std::move(p));
      }
    }
    if (!all_bounds) info_.declared_bounds = core::Box3d();
    return core::Ok();
  }

  const ScanInfo& info() const override { return info_; }
  uint64_t skipped() const override { return skipped_; }

  core::Result<size_t> Read(PointChunk& out, size_t max_points) override {
    out.clear();
    out.attributes = info_.attributes;
    if (error_) return *error_;
    auto r = ReadImpl(out, max_points);
    if (!r.ok()) {
      error_ = r.error();
      out.clear();
    }
    return r;
  }

 private:
  core::Result<size_t> ReadImpl(PointChunk& out, size_t max_points) {
    while (out.size() < max_points && scan_ < plans_.size()) {
      const ScanPlan& p = plans_[scan_];
      if (done_ == p.records) {
        ++scan_;
        done_ = 0;
        streams_.clear();
        continue;
      }
      if (streams_.empty()) {
        streams_.resize(kRoleCount);
        for (int r = 0; r < kRoleCount; ++r)
          if (p.role[size_t(r)] >= 0)
            streams_[size_t(r)] =
                std::make_unique<BitStream>(file_.get(), &p, unsigned(p.role[size_t(r)]));
      }
      const size_t n =
          size_t(std::min<uint64_t>({max_points - out.size(), p.records - done_, kBatch}));
      for (int r = 0; r < kRoleCount; ++r)
        if (streams_[size_t(r)]) PW_TRY(Decode(p, r, n));
      PW_TRY(Assemble(p, n, out));
      done_ += n;
    }
    return out.size();
  }

  core::Status Decode(const ScanPlan& p, int role, size_t n) {
    const Field& f = p.fields[size_t(p.role[size_t(role)])];
    BitStream& s = *streams_[size_t(role)];
    std::vector<double>& col = cols_[size_t(role)];
    col.resize(n);
    for (size_t i = 0; i < n; ++i) {
      uint64_t raw = 0;
      if (f.bits > 0 && f.bits <= 32) {
        while (!s.ReadFast(f.bits, raw)) PW_TRY(s.NextPacket(done_ + i));
      } else if (f.bits > 32) {
        PW_TRY_ASSIGN(raw, s.Read(f.bits, done_ + i));
      }
      switch (f.type) {
        case FieldType::kInteger:
        case FieldType::kScaledInteger: {
          if (raw > uint64_t(f.max) - uint64_t(f.min))
            return Fail(file_->path(), ": ", p.where, "/points: record ", std::to_string(done_ + i),
                        ": ", f.path, " value exceeds the prototype's maximum ",
                        std::to_string(f.max));
          int64_t v = int64_t(uint64_t(f.min) + raw);
          col[i] = f.type == FieldType::kInteger ? double(v) : double(v) * f.scale + f.offset;
          break;
        }
        case FieldType::kFloat: {
          uint32_t b = uint32_t(raw);
          float v;
          std::memcpy(&v, &b, 4);
          col[i] = double(v);
          break;
        }
        case FieldType::kDouble: {
          double v;
          std::memcpy(&v, &raw, 8);
          col[i] = v;
          break;
        }
        case FieldType::kString:
          break;
      }
    }
    return core::Ok();
  }

  static double Unit(double v, double lo, double hi) {
    if (!(hi > lo)) return 0;
    double t = (v - lo) / (hi - lo);
    if (!(t >= 0)) return 0;
    return t > 1 ? 1 : t;
  }

  core::Status Assemble(const ScanPlan& p, size_t n, PointChunk& out) {
    auto col = [&](int r) -> const double* {
      return p.role[size_t(r)] >= 0 ? cols_[size_t(r)].data() : nullptr;
    };
    const double* invalid = p.cartesian ? col(kCartInvalid) : col(kSphInvalid);
    const double* a = p.cartesian ? col(kCartX) : col(kSphR);
    const double* b = p.cartesian ? col(kCartY) : col(kSphAz);
    const double* c = p.cartesian ? col(kCartZ) : col(kSphEl);
    const double* inten = col(kInt);
    const double* inten_bad = col(kIntInvalid);
    const double* rgb[3] = {col(kRed), col(kGreen), col(kBlue)};
    const double* color_bad = col(kColorInvalid);
    const double* row = col(kRowIdx);
    const double* column = col(kColIdx);
    const double* nrm[3] = {col(kNormX), col(kNormY), col(kNormZ)};
    const bool identity = p.pose.qw == 1 && p.pose.qx == 0 && p.pose.qy == 0 && p.pose.qz == 0 &&
                          p.pose.t == core::Vec3d{};
    Pose rot = p.pose;
    rot.t = {};
    for (size_t i = 0; i < n; ++i) {
      if (invalid && invalid[i] != 0) {
        ++skipped_;
        continue;
      }
      core::Vec3d local;
      if (p.cartesian) {
        local = {a[i], b[i], c[i]};
      } else {
        const double ce = std::cos(c[i]);
        local = {a[i] * ce * std::cos(b[i]), a[i] * ce * std::sin(b[i]), a[i] * std::sin(c[i])};
      }
      if (!core::IsFinite(local)) {
        ++skipped_;
        continue;
      }
      out.position.push_back(identity ? local : PoseApply(p.pose, local));
      if (out.has(kIntensity)) {
        float v = 0;
        if (inten && !(inten_bad && inten_bad[i] != 0))
          v = float(Unit(inten[i], p.int_lo, p.int_hi));
        out.intensity.push_back(v);
      }
      if (out.has(kColor)) {
        Rgb16 rgb16;
        if (!(color_bad && color_bad[i] != 0)) {
          uint16_t* ch[3] = {&rgb16.r, &rgb16.g, &rgb16.b};
          for (int k = 0; k < 3; ++k)
            if (rgb[k])
              *ch[k] = uint16_t(
                  std::lround(Unit(rgb[k][i], p.col_lo[size_t(k)], p.col_hi[size_t(k)]) * 65535.0));
        }
        out.color.push_back(rgb16);
      }
      if (out.has(kRowCol)) {
        const double rv = row ? row[i] : 0, cv = column ? column[i] : 0;
        if (!FitsI32(rv) || !FitsI32(cv))
          return Fail(file_->path(), ": ", p.where, "/points: record ", std::to_string(done_ + i),
                      ": rowIndex/columnIndex does not fit in 32 bits");
        out.row.push_back(int32_t(rv));
        out.col.push_back(int32_t(cv));
      }
      if (out.has(kNormal)) {
        core::Vec3f nf;
        if (nrm[0]) {
          core::Vec3d nd{nrm[0][i], nrm[1][i], nrm[2][i]};
          if (!identity) nd = PoseApply(rot, nd);
          nf = {float(nd.x), float(nd.y), float(nd.z)};
        }
        out.normal.push_back(nf);
      }
      out.scan.push_back(uint16_t(scan_));
    }
    return core::Ok();
  }

  static bool FitsI32(double v) {
    return v >= double(std::numeric_limits<int32_t>::min()) &&
           v <= double(std::numeric_limits<int32_t>::max());
  }

  std::unique_ptr<PagedFile> file_;
  ScanInfo info_;
  std::vector<ScanPlan> plans_;
  size_t scan_ = 0;
  uint64_t done_ = 0;
  uint64_t skipped_ = 0;
  std::vector<std::unique_ptr<BitStream>> streams_;
  std::array<std::vector<double>, kRoleCount> cols_;
  std::optional<core::Error> error_;
};

}  // namespace

core::Result<std::unique_ptr<PointReader>> OpenE57Reader(const std::string& path) {
  auto r = std::make_unique<E57Reader>();
  PW_TRY(r->Init(path));
  return std::unique_ptr<PointReader>(std::move(r));
}

}  // namespace pw::io
