#include "io/e57_writer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "core/file.h"
#include "core/format.h"
#include "io/e57_pages.h"
#include "io/rtpi.h"

namespace pw::io {
namespace {

using core::Fail;
namespace e = e57;

std::string Num(double v) { return core::FormatNumber(v); }
std::string Num(int64_t v) { return std::to_string(v); }

std::string Escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '&':
        o += "&amp;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::string Guid(uint64_t seed) {
  uint64_t h = 1469598103934665603ull ^ seed;
  auto next = [&]() {
    h ^= h >> 33;
    h *= 0xff51afd7ed558ccdull;
    h ^= h >> 33;
    h *= 0xc4ceb9fe1a85ec53ull;
    h ^= h >> 33;
    return h;
  };
  char buf[64];
  uint64_t a = next(), b = next();
  std::snprintf(buf, sizeof buf, "{%08X-%04X-%04X-%04X-%012llX}", unsigned(a >> 32),
                unsigned((a >> 16) & 0xFFFF), unsigned(a & 0xFFFF), unsigned(b >> 48),
                static_cast<unsigned long long>(b & 0xFFFFFFFFFFFFull));
  return buf;
}

enum class FType { kInteger, kScaledInteger, kFloat, kDouble };

struct FieldSpec {
  std::string name;
  FType type = FType::kInteger;
  int64_t min = 0, max = 0;
  double scale = 1;
  unsigned bits() const {
    if (type == FType::kFloat) return 32;
    if (type == FType::kDouble) return 64;
    uint64_t r = uint64_t(max) - uint64_t(min);
    return r == 0 ? 0u : unsigned(64 - __builtin_clzll(r));
  }
  std::string Xml() const {
    switch (type) {
      case FType::kInteger:
        return "<" + name + " type=\"Integer\" minimum=\"" + Num(min) + "\" maximum=\"" + Num(max) +
               "\"/>";
      case FType::kScaledInteger:
        return "<" + name + " type=\"ScaledInteger\" minimum=\"" + Num(min) + "\" maximum=\"" +
               Num(max) + "\" scale=\"" + Num(scale) + "\" offset=\"0\"/>";
      case FType::kFloat:
        return "<" + name + " type=\"Float\" precision=\"single\"/>";
      case FType::kDouble:
        return "<" + name + " type=\"Float\" precision=\"double\"/>";
    }
    return {};
  }
};

// One bytestream being packed: whole bytes wait in `bytes`, the partial byte in acc/nbits.
struct Packer {
  std::vector<uint8_t> bytes;
  uint64_t acc = 0;
  unsigned nbits = 0;
  void Put(uint64_t v, unsigned bits) {
    if (bits > 32) {
      Put(v & 0xFFFFFFFFull, 32);
      Put(v >> 32, bits - 32);
      return;
    }
    if (bits == 0) return;
    acc |= (v & ((uint64_t(1) << bits) - 1)) << nbits;
    nbits += bits;
    while (nbits >= 8) {
      bytes.push_back(uint8_t(acc));
      acc >>= 8;
      nbits -= 8;
    }
  }
  void Flush() {
    if (nbits > 0) bytes.push_back(uint8_t(acc));
    acc = 0;
    nbits = 0;
  }
};

// The logical byte stream of an E57 file, cut into checksummed pages as it is written, into a
// crash-safe temporary that Commit() renames into place.
class PagedOut {
 public:
  core::Status Open(const std::string& path) {
    page_.fill(0);
    return file_.Open(path);
  }
  uint64_t pos() const { return page_index_ * e::kPageData + fill_; }
  core::Status Write(const void* data, size_t n) {
    auto* p = static_cast<const uint8_t*>(data);
    while (n > 0) {
      size_t take = std::min<size_t>(n, e::kPageData - fill_);
      std::memcpy(page_.data() + fill_, p, take);
      fill_ += take;
      p += take;
      n -= take;
      if (fill_ == e::kPageData) PW_TRY(FlushPage());
    }
    return core::Ok();
  }
  core::Status Zeros(size_t n) {
    static const uint8_t z[64] = {};
    while (n > 0) {
      size_t take = std::min<size_t>(n, sizeof z);
      PW_TRY(Write(z, take));
      n -= take;
    }
    return core::Ok();
  }
  // Overwrites bytes already written (in the current page or in pages already written).
  core::Status Patch(uint64_t logical, const uint8_t* data, size_t n) {
    while (n > 0) {
      uint64_t page = logical / e::kPageData, in = logical % e::kPageData;
      size_t take = std::min<size_t>(n, e::kPageData - in);
      if (page == page_index_) {
        std::memcpy(page_.data() + in, data, take);
      } else {
        std::array<uint8_t, e::kPageSize> buf;
        PW_TRY(file_.ReadAt(page * e::kPageSize, buf.data(), buf.size()));
        std::memcpy(buf.data() + in, data, take);
        e::StorePageCrc(buf.data());
        PW_TRY(file_.WriteAt(page * e::kPageSize, buf.data(), buf.size()));
      }
      logical += take;
      data += take;
      n -= take;
    }
    return core::Ok();
  }
  // Pads and writes the last page; returns the physical length.
  core::Result<uint64_t> Finish() {
    if (fill_ > 0) {
      std::memset(page_.data() + fill_, 0, e::kPageData - fill_);
      fill_ = e::kPageData;
      PW_TRY(FlushPage());
    }
    return page_index_ * e::kPageSize;
  }
  core::Status Commit() { return file_.Commit(); }

 private:
  core::Status FlushPage() {
    e::StorePageCrc(page_.data());
    PW_TRY(file_.Write(page_.data(), e::kPageSize));
    ++page_index_;
    fill_ = 0;
    page_.fill(0);
    return core::Ok();
  }

  core::AtomicFileWriter file_;
  std::array<uint8_t, e::kPageSize> page_{};
  uint64_t page_index_ = 0;
  size_t fill_ = 0;
};

// Field roles of the writer's records.
enum WRole { kX, kY, kZ, kState, kI, kR, kG, kB, kRow, kCol, kNX, kNY, kNZ, kWRoles };

struct ScanLayout {
  std::string name;
  Pose pose;
  bool spherical = false;
  std::vector<FieldSpec> fields;
  std::array<int, kWRoles> role{};
  bool float_intensity = false;
  int64_t intensity_max = 0, color_max = 0;
  bool has_color = false, has_intensity = false, has_normal = false;
};

class FileWriter {
 public:
  core::Status Open(const std::string& path, const E57WriteOptions& o) {
    path_ = path;
    opt_ = o;
    if (o.packet_bytes < 64 || o.packet_bytes > 65536)
      return Fail(path, ": packet_bytes ", std::to_string(o.packet_bytes), " outside 64..65536");
    PW_TRY(out_.Open(path));
    return out_.Zeros(e::kHeaderSize);
  }

  core::Status BeginScan(ScanLayout layout) {
    layout_ = std::move(layout);
    packers_.assign(layout_.fields.size(), Packer{});
    records_ = 0;
    packets_ = 0;
    bounds_ = core::Box3d();
    PW_TRY(out_.Zeros((4 - out_.pos() % 4) % 4));
    section_ = out_.pos();
    PW_TRY(out_.Zeros(32));
    data_ = out_.pos();
    return core::Ok();
  }

  // values[f] is the value of field f (in the field's units); returns the decoded (quantised)
  // value in `decoded` so that bounds match what a reader will see.
  core::Status AddRecord(const double* values, double* decoded) {
    for (size_t f = 0; f < layout_.fields.size(); ++f) {
      const FieldSpec& fs = layout_.fields[f];
      double v = values[f];
      uint64_t raw = 0;
      switch (fs.type) {
        case FType::kInteger:
        case FType::kScaledInteger: {
          double q = fs.type == FType::kInteger ? v : v / fs.scale;
          if (!std::isfinite(q) || std::fabs(q) > 9.2e18)
            return Fail(path_, ": scan ", layout_.name, ": point ", std::to_string(records_), ": ",
                        fs.name, " value ", Num(v), " cannot be stored");
          int64_t iv = std::llround(q);
          if (iv < fs.min || iv > fs.max)
            return Fail(path_, ": scan ", layout_.name, ": point ", std::to_string(records_), ": ",
                        fs.name, " value ", Num(v), " is outside the field's range");
          raw = uint64_t(iv) - uint64_t(fs.min);
          decoded[f] = fs.type == FType::kInteger ? double(iv) : double(iv) * fs.scale;
          break;
        }
        case FType::kFloat: {
          float fv = float(v);
          uint32_t b;
          std::memcpy(&b, &fv, 4);
          raw = b;
          decoded[f] = double(fv);
          break;
        }
        case FType::kDouble:
          std::memcpy(&raw, &v, 8);
          decoded[f] = v;
          break;
      }
      packers_[f].Put(raw, fs.bits());
    }
    ++records_;
    size_t pending = 0;
    for (const auto& p : packers_) pending += p.bytes.size();
    const size_t head = 6 + 2 * packers_.size();
    if (head + pending + 8 * packers_.size() + 4 >= opt_.packet_bytes) PW_TRY(FlushPacket());
    return core::Ok();
  }

  void ExtendBounds(const core::Vec3d& local) { bounds_.extend(local); }

  core::Status EndScan() {
    for (auto& p : packers_) p.Flush();
    size_t pending = 0;
    for (const auto& p : packers_) pending += p.bytes.size();
    while (pending > 0) {
      PW_TRY(FlushPacket());
      pending = 0;
      for (const auto& p : packers_) pending += p.bytes.size();
    }
    uint64_t index_phys = 0;
    if (opt_.index_packet && packets_ > 0) {
      uint8_t ip[32] = {};
      ip[0] = 0;
      e::StoreU16(ip + 2, 31);
      e::StoreU16(ip + 4, 1);  // one entry: record 0 at the first data packet
      e::StoreU64(ip + 16, 0);
      e::StoreU64(ip + 24, e::LogicalToPhysical(data_));
      index_phys = e::LogicalToPhysical(out_.pos());
      PW_TRY(out_.Write(ip, sizeof ip));
    }
    uint8_t h[32] = {};
    h[0] = 1;
    e::StoreU64(h + 8, out_.pos() - section_);
    e::StoreU64(h + 16, e::LogicalToPhysical(data_));
    e::StoreU64(h + 24, index_phys);
    PW_TRY(out_.Patch(section_, h, sizeof h));
    xml_ += ScanXml();
    ++scans_;
    return core::Ok();
  }

  core::Status Close() {
    std::string xml =
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
        "<e57Root type=\"Structure\" xmlns=\"http://www.astm.org/COMMIT/E57/2010-e57-v1.0\""
        " xmlns:nor=\"http://www.libe57.org/E57_NOR_surface_normals.txt\">\n"
        "  <formatName type=\"String\"><![CDATA[ASTM E57 3D Imaging Data File]]></formatName>\n"
        "  <guid type=\"String\"><![CDATA[" +
        Guid(uint64_t(scans_) * 7919 + total_records_) +
        "]]></guid>\n"
        "  <versionMajor type=\"Integer\">1</versionMajor>\n"
        "  <versionMinor type=\"Integer\">0</versionMinor>\n"
        "  <e57LibraryVersion type=\"String\"><![CDATA[pointwall]]></e57LibraryVersion>\n"
        "  <coordinateMetadata type=\"String\"/>\n"
        "  <data3D type=\"Vector\" allowHeterogeneousChildren=\"1\">\n" +
        xml_ +
        "  </data3D>\n"
        "  <images2D type=\"Vector\" allowHeterogeneousChildren=\"1\"/>\n"
        "</e57Root>\n";
    PW_TRY(out_.Zeros((4 - out_.pos() % 4) % 4));
    const uint64_t xml_logical = out_.pos();
    PW_TRY(out_.Write(xml.data(), xml.size()));
    e::FileHeader hd;
    hd.xml_physical_offset = e::LogicalToPhysical(xml_logical);
    hd.xml_logical_length = xml.size();
    // The final length is known before the last page is written: pages * 1024.
    const uint64_t end = out_.pos();
    hd.file_physical_length = (end + e::kPageData - 1) / e::kPageData * e::kPageSize;
    uint8_t h[e::kHeaderSize];
    e::EncodeHeader(hd, h);
    PW_TRY(out_.Patch(0, h, sizeof h));
    PW_TRY_ASSIGN(uint64_t len, out_.Finish());
    if (len != hd.file_physical_length) return Fail(path_, ": internal error: length mismatch");
    return out_.Commit();
  }

  const ScanLayout& layout() const { return layout_; }
  uint64_t records() const { return records_; }

 private:
  core::Status FlushPacket() {
    const size_t head = 6 + 2 * packers_.size();
    std::vector<size_t> take(packers_.size());
    size_t room = opt_.packet_bytes - head - 3, total = 0;
    for (size_t f = 0; f < packers_.size(); ++f) {
      take[f] = std::min<size_t>({packers_[f].bytes.size(), room - total, 65535});
      total += take[f];
    }
    const size_t len = (head + total + 3) / 4 * 4;
    std::vector<uint8_t> pk(len, 0);
    pk[0] = 1;
    e::StoreU16(pk.data() + 2, uint16_t(len - 1));
    e::StoreU16(pk.data() + 4, uint16_t(packers_.size()));
    size_t at = head;
    for (size_t f = 0; f < packers_.size(); ++f) {
      e::StoreU16(pk.data() + 6 + 2 * f, uint16_t(take[f]));
      auto& b = packers_[f].bytes;
      std::copy(b.begin(), b.begin() + ptrdiff_t(take[f]), pk.begin() + ptrdiff_t(at));
      b.erase(b.begin(), b.begin() + ptrdiff_t(take[f]));
      at += take[f];
    }
    PW_TRY(out_.Write(pk.data(), pk.size()));
    ++packets_;
    if (opt_.empty_packets) {
      uint8_t ep[8] = {2, 0, 7, 0, 0, 0, 0, 0};
      PW_TRY(out_.Write(ep, sizeof ep));
    }
    return core::Ok();
  }

  std::string ScanXml() const {
    const ScanLayout& L = layout_;
    std::string s = "    <vectorChild type=\"Structure\">\n";
    s += "      <guid type=\"String\"><![CDATA[" + Guid(uint64_t(scans_) + 1 + (records_ << 16)) +
         "]]></guid>\n";
    s += "      <name type=\"String\">" + Escape(L.name) + "</name>\n";
    s +=
        "      <pose type=\"Structure\">\n        <rotation type=\"Structure\"><w type=\"Float\">" +
        Num(L.pose.qw) + "</w><x type=\"Float\">" + Num(L.pose.qx) + "</x><y type=\"Float\">" +
        Num(L.pose.qy) + "</y><z type=\"Float\">" + Num(L.pose.qz) + "</z></rotation>\n";
    s += "        <translation type=\"Structure\"><x type=\"Float\">" + Num(L.pose.t.x) +
         "</x><y type=\"Float\">" + Num(L.pose.t.y) + "</y><z type=\"Float\">" + Num(L.pose.t.z) +
         "</z></translation>\n      </pose>\n";
    if (L.has_intensity) {
      if (L.float_intensity)
        s += "      <intensityLimits type=\"Structure\"><intensityMinimum "
             "type=\"Float\">0</intensityMinimum>"
             "<intensityMaximum type=\"Float\">1</intensityMaximum></intensityLimits>\n";
      else
        s += "      <intensityLimits type=\"Structure\"><intensityMinimum "
             "type=\"Integer\">0</intensityMinimum>"
             "<intensityMaximum type=\"Integer\">" +
             Num(L.intensity_max) + "</intensityMaximum></intensityLimits>\n";
    }
    if (L.has_color) {
      s += "      <colorLimits type=\"Structure\">";
      for (const char* c : {"Red", "Green", "Blue"})
        s += std::string("<color") + c + "Minimum type=\"Integer\">0</color" + c +
             "Minimum><color" + c + "Maximum type=\"Integer\">" + Num(L.color_max) + "</color" + c +
             "Maximum>";
      s += "</colorLimits>\n";
    }
    if (!bounds_.empty()) {
      s += "      <cartesianBounds type=\"Structure\"><xMinimum type=\"Float\">" +
           Num(bounds_.min.x) + "</xMinimum><xMaximum type=\"Float\">" + Num(bounds_.max.x) +
           "</xMaximum><yMinimum type=\"Float\">" + Num(bounds_.min.y) +
           "</yMinimum><yMaximum type=\"Float\">" + Num(bounds_.max.y) +
           "</yMaximum><zMinimum type=\"Float\">" + Num(bounds_.min.z) +
           "</zMinimum><zMaximum type=\"Float\">" + Num(bounds_.max.z) +
           "</zMaximum></cartesianBounds>\n";
    }
    s += "      <points type=\"CompressedVector\" fileOffset=\"" +
         Num(int64_t(e::LogicalToPhysical(section_))) + "\" recordCount=\"" +
         Num(int64_t(records_)) + "\">\n        <prototype type=\"Structure\">\n";
    for (const auto& f : L.fields) s += "          " + f.Xml() + "\n";
    s +=
        "        </prototype>\n        <codecs type=\"Vector\" allowHeterogeneousChildren=\"1\"/>\n"
        "      </points>\n    </vectorChild>\n";
    return s;
  }

  std::string path_;
  E57WriteOptions opt_;
  PagedOut out_;
  ScanLayout layout_;
  std::vector<Packer> packers_;
  uint64_t section_ = 0, data_ = 0, records_ = 0, packets_ = 0, total_records_ = 0;
  core::Box3d bounds_;
  std::string xml_;
  int scans_ = 0;

 public:
  void CountRecords() { total_records_ += records_; }
};

int AddField(ScanLayout& L, int role, FieldSpec f) {
  L.role[size_t(role)] = int(L.fields.size());
  L.fields.push_back(std::move(f));
  return L.role[size_t(role)];
}

FieldSpec Coord(const char* name, E57Coordinates c, double scale, double lo, double hi) {
  FieldSpec f;
  f.name = name;
  if (c == E57Coordinates::kFloat) {
    f.type = FType::kFloat;
    return f;
  }
  if (c == E57Coordinates::kDouble) {
    f.type = FType::kDouble;
    return f;
  }
  f.type = FType::kScaledInteger;
  f.scale = scale;
  f.min = std::llround(lo / scale);
  f.max = std::llround(hi / scale);
  return f;
}

// Fills the non-coordinate fields of a layout.
core::Status AttributeFields(ScanLayout& L, uint32_t attrs, const E57WriteOptions& o,
                             int64_t row_lo, int64_t row_hi, int64_t col_lo, int64_t col_hi,
                             const std::string& path) {
  if (attrs & kIntensity) {
    L.has_intensity = true;
    if (o.intensity_bits == 0) {
      L.float_intensity = true;
      FieldSpec f;
      f.name = "intensity";
      f.type = FType::kFloat;
      AddField(L, kI, f);
    } else {
      if (o.intensity_bits > 32) return Fail(path, ": intensity_bits must be 0..32");
      L.intensity_max = (int64_t(1) << o.intensity_bits) - 1;
      FieldSpec f;
      f.name = "intensity";
      f.min = 0;
      f.max = L.intensity_max;
      AddField(L, kI, f);
    }
  }
  if (attrs & kColor) {
    if (o.color_bits != 8 && o.color_bits != 16) return Fail(path, ": color_bits must be 8 or 16");
    L.has_color = true;
    L.color_max = (int64_t(1) << o.color_bits) - 1;
    const char* names[3] = {"colorRed", "colorGreen", "colorBlue"};
    for (int c = 0; c < 3; ++c) {
      FieldSpec f;
      f.name = names[c];
      f.min = 0;
      f.max = L.color_max;
      AddField(L, kR + c, f);
    }
  }
  if (attrs & kRowCol) {
    FieldSpec r;
    r.name = "rowIndex";
    r.min = row_lo;
    r.max = row_hi;
    AddField(L, kRow, r);
    FieldSpec c;
    c.name = "columnIndex";
    c.min = col_lo;
    c.max = col_hi;
    AddField(L, kCol, c);
  }
  if (attrs & kNormal) {
    L.has_normal = true;
    const char* names[3] = {"nor:normalX", "nor:normalY", "nor:normalZ"};
    for (int c = 0; c < 3; ++c) {
      FieldSpec f;
      f.name = names[c];
      f.type = FType::kFloat;
      AddField(L, kNX + c, f);
    }
  }
  return core::Ok();
}

// Fills the attribute values of point i of `ch` into a record.
void AttributeValues(const ScanLayout& L, const PointChunk& ch, size_t i, double* v) {
  auto set = [&](int role, double x) {
    if (L.role[size_t(role)] >= 0) v[L.role[size_t(role)]] = x;
  };
  if (L.has_intensity) {
    double t = ch.has(kIntensity) ? std::clamp(double(ch.intensity[i]), 0.0, 1.0) : 0.0;
    set(kI, L.float_intensity ? t : std::round(t * double(L.intensity_max)));
  }
  if (L.has_color) {
    Rgb16 c = ch.has(kColor) ? ch.color[i] : Rgb16{};
    double k = L.color_max == 255 ? 1.0 / 257.0 : 1.0;
    set(kR, std::round(c.r * k));
    set(kG, std::round(c.g * k));
    set(kB, std::round(c.b * k));
  }
  if (L.role[kRow] >= 0) {
    set(kRow, ch.has(kRowCol) ? ch.row[i] : 0);
    set(kCol, ch.has(kRowCol) ? ch.col[i] : 0);
  }
  if (L.has_normal) {
    core::Vec3f n = ch.has(kNormal) ? ch.normal[i] : core::Vec3f{};
    core::Vec3d nd{n.x, n.y, n.z};
    Pose rot = L.pose;
    rot.t = {};
    nd = PoseApplyInverse(rot, nd);
    set(kNX, nd.x);
    set(kNY, nd.y);
    set(kNZ, nd.z);
  }
}

Pose UnitPose(const Pose& p) {
  Pose u = p;
  double n = std::sqrt(p.qw * p.qw + p.qx * p.qx + p.qy * p.qy + p.qz * p.qz);
  if (std::isfinite(n) && n > 0 && n != 1) {
    u.qw /= n;
    u.qx /= n;
    u.qy /= n;
    u.qz /= n;
  }
  return u;
}

core::Status WriteScan(FileWriter& w, const E57WriteScan& s, const E57WriteOptions& o,
                       const std::string& path) {
  const bool sph = !s.spherical.empty();
  const size_t n = sph ? s.spherical.size() : s.points.position.size();
  const std::string where = path + ": scan " + s.desc.name;
  const PointChunk& ch = s.points;
  auto check = [&](bool flag, size_t got, const char* what) -> core::Status {
    if (flag && got != n)
      return Fail(where, ": ", what, " has ", std::to_string(got), " entries for ",
                  std::to_string(n), " points");
    return core::Ok();
  };
  PW_TRY(check(ch.has(kIntensity), ch.intensity.size(), "intensity"));
  PW_TRY(check(ch.has(kColor), ch.color.size(), "color"));
  PW_TRY(check(ch.has(kRowCol), ch.row.size(), "row"));
  PW_TRY(check(ch.has(kRowCol), ch.col.size(), "col"));
  PW_TRY(check(ch.has(kNormal), ch.normal.size(), "normal"));
  PW_TRY(check(!s.invalid_state.empty(), s.invalid_state.size(), "invalid_state"));

  ScanLayout L;
  L.name = s.desc.name;
  L.pose = UnitPose(s.desc.pose);
  L.spherical = sph;
  L.role.fill(-1);
  // Scan-frame coordinates and their ranges.
  std::vector<core::Vec3d> local(n);
  for (size_t i = 0; i < n; ++i)
    local[i] = sph ? s.spherical[i] : PoseApplyInverse(L.pose, ch.position[i]);
  core::Box3d range;
  for (const auto& p : local) {
    if (!core::IsFinite(p)) return Fail(where, ": non-finite coordinate");
    range.extend(p);
  }
  if (n == 0) range = core::Box3d({0, 0, 0}, {0, 0, 0});
  const char* names[3] = {"cartesianX", "cartesianY", "cartesianZ"};
  const char* snames[3] = {"sphericalRange", "sphericalAzimuth", "sphericalElevation"};
  for (int k = 0; k < 3; ++k)
    AddField(L, kX + k,
             Coord(sph ? snames[k] : names[k], o.coordinates,
                   sph && k > 0 ? o.angle_scale : o.scale, range.min[k], range.max[k]));
  if (!s.invalid_state.empty()) {
    FieldSpec f;
    f.name = sph ? "sphericalInvalidState" : "cartesianInvalidState";
    f.min = 0;
    f.max = 2;
    AddField(L, kState, f);
  }
  int64_t rlo = 0, rhi = 0, clo = 0, chi = 0;
  if (ch.has(kRowCol) && n > 0) {
    rlo = *std::min_element(ch.row.begin(), ch.row.end());
    rhi = *std::max_element(ch.row.begin(), ch.row.end());
    clo = *std::min_element(ch.col.begin(), ch.col.end());
    chi = *std::max_element(ch.col.begin(), ch.col.end());
  }
  PW_TRY(AttributeFields(L, ch.attributes, o, rlo, rhi, clo, chi, path));
  PW_TRY(w.BeginScan(L));
  std::vector<double> v(L.fields.size()), d(L.fields.size());
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) v[size_t(L.role[size_t(kX + k)])] = local[i][k];
    if (L.role[kState] >= 0) {
      if (s.invalid_state[i] > 2)
        return Fail(where, ": point ", std::to_string(i), ": invalid state > 2");
      v[size_t(L.role[kState])] = s.invalid_state[i];
    }
    AttributeValues(L, ch, i, v.data());
    PW_TRY(w.AddRecord(v.data(), d.data()));
    if (L.role[kState] >= 0 && s.invalid_state[i] != 0) continue;
    const double a = d[size_t(L.role[kX])], b = d[size_t(L.role[kY])], c = d[size_t(L.role[kZ])];
    if (sph) {
      const double ce = std::cos(c);
      w.ExtendBounds(core::Vec3d(a * ce * std::cos(b), a * ce * std::sin(b), a * std::sin(c)));
    } else {
      w.ExtendBounds(core::Vec3d(a, b, c));
    }
  }
  PW_TRY(w.EndScan());
  w.CountRecords();
  return core::Ok();
}

class E57PointWriter final : public PointWriter {
 public:
  core::Status Init(const std::string& path, const WriterOptions& wo) {
    path_ = path;
    E57WriteOptions o;
    o.packet_bytes = 65536;
    PW_TRY(w_.Open(path, o));
    ScanLayout L;
    L.name = "scan0";
    L.role.fill(-1);
    const bool scaled = !wo.bounds.empty();
    if (scaled && !(wo.las_scale > 0 && std::isfinite(wo.las_scale)))
      return Fail(path, ": las_scale must be positive");
    const char* names[3] = {"cartesianX", "cartesianY", "cartesianZ"};
    for (int k = 0; k < 3; ++k) {
      FieldSpec f =
          Coord(names[k], scaled ? E57Coordinates::kScaledInteger : E57Coordinates::kDouble,
                wo.las_scale, scaled ? wo.bounds.min[k] : 0, scaled ? wo.bounds.max[k] : 0);
      if (scaled) {
        f.min = int64_t(std::floor(wo.bounds.min[k] / wo.las_scale));
        f.max = int64_t(std::ceil(wo.bounds.max[k] / wo.las_scale));
      }
      AddField(L, kX + k, f);
    }
    PW_TRY(AttributeFields(L, wo.attributes, o, std::numeric_limits<int32_t>::min(),
                           std::numeric_limits<int32_t>::max(), std::numeric_limits<int32_t>::min(),
                           std::numeric_limits<int32_t>::max(), path));
    PW_TRY(w_.BeginScan(L));
    v_.resize(L.fields.size());
    d_.resize(L.fields.size());
    return core::Ok();
  }

  core::Status Write(const PointChunk& ch) override {
    if (closed_) return Fail(path_, ": write after close");
    const ScanLayout& L = w_.layout();
    for (size_t i = 0; i < ch.size(); ++i) {
      if (!core::IsFinite(ch.position[i]))
        return Fail(path_, ": point ", std::to_string(w_.records()), ": non-finite position");
      for (int k = 0; k < 3; ++k) v_[size_t(L.role[size_t(kX + k)])] = ch.position[i][k];
      AttributeValues(L, ch, i, v_.data());
      PW_TRY(w_.AddRecord(v_.data(), d_.data()));
      w_.ExtendBounds({d_[size_t(L.role[kX])], d_[size_t(L.role[kY])], d_[size_t(L.role[kZ])]});
    }
    return core::Ok();
  }

  core::Status Close() override {
    if (closed_) return core::Ok();
    closed_ = true;
    PW_TRY(w_.EndScan());
    return w_.Close();
  }

 private:
  std::string path_;
  FileWriter w_;
  std::vector<double> v_, d_;
  bool closed_ = false;
};

}  // namespace

core::Status WriteE57(const std::string& path, const std::vector<E57WriteScan>& scans,
                      const E57WriteOptions& options) {
  FileWriter w;
  PW_TRY(w.Open(path, options));
  for (const auto& s : scans) PW_TRY(WriteScan(w, s, options, path));
  return w.Close();
}

core::Result<std::unique_ptr<PointWriter>> CreateE57Writer(const std::string& path,
                                                           const WriterOptions& options) {
  auto w = std::make_unique<E57PointWriter>();
  PW_TRY(w->Init(path, options));
  return std::unique_ptr<PointWriter>(std::move(w));
}

}  // namespace pw::io
