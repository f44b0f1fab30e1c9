// LAS 1.0-1.4 reader (point formats 0-10, uncompressed or LAZ) and LAS 1.4 writer:
// docs/formats/las.md, docs/formats/laz.md.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <limits>
#include <string_view>

#include "io/laz.h"
#include "io/sink.h"
#include "io/source.h"

namespace pw::io {
namespace {

// pointwall's VLR of the attributes a LAS file holds (docs/formats/las.md): payload
// "no-intensity" when the intensity field of every record is not data.
constexpr const char* kPointwallVlrUser = "pointwall";
constexpr uint16_t kAttributesVlrId = 1;
constexpr const char* kNoIntensity = "no-intensity";

// Minimum record length and offset of the RGB triple (0 when the format has none).
constexpr uint16_t kMinLength[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
constexpr uint16_t kRgbOffset[11] = {0, 0, 20, 28, 0, 28, 0, 30, 30, 0, 30};

class LasReader final : public PointReader, public LasRecordReader {
 public:
  explicit LasReader(std::unique_ptr<Source> src) : src_(std::move(src)) {}

  core::Status Open() {
    const std::string& name = src_->name();
    unsigned char h[375] = {};
    size_t got = src_->ReadSome(h, 227);
    if (got < 4 || std::memcmp(h, "LASF", 4) != 0)
      return src_->Fail(0, "not a LAS file (no \"LASF\" signature)");
    if (got < 227)
      return src_->Fail(got, "truncated LAS header (" + std::to_string(got) + " of 227 bytes)");
    int major = h[24], minor = h[25];
    if (major != 1 || minor > 4) {
      return src_->Fail(24, "unknown LAS version " + std::to_string(major) + "." +
                                std::to_string(minor) + " (this reader knows 1.0-1.4)");
    }
    uint16_t header_size = LoadLE<uint16_t>(h + 94);
    offset_ = LoadLE<uint32_t>(h + 96);
    uint8_t fmt_id = h[104];
    record_length_ = LoadLE<uint16_t>(h + 105);
    uint64_t count = LoadLE<uint32_t>(h + 107);
    size_t need = minor >= 4 ? 375 : (minor == 3 ? 235 : 227);
    if (header_size < need || header_size > src_->size()) {
      return src_->Fail(94, "header size " + std::to_string(header_size) +
                                " is invalid for LAS 1." + std::to_string(minor) + " (needs " +
                                std::to_string(need) + " bytes, file has " +
                                std::to_string(src_->size()) + ")");
    }
    if (need > 227) PW_TRY(src_->ReadExact(h + 227, need - 227, "LAS header"));
    compressed_ = (fmt_id & 0xC0) != 0;
    if (compressed_) fmt_id &= 0x3F;
    fmt_ = fmt_id;
    if (fmt_ > 10) return src_->Fail(104, "unknown point data format " + std::to_string(fmt_));
    if (record_length_ < kMinLength[fmt_]) {
      return src_->Fail(105, "point record length " + std::to_string(record_length_) +
                                 " is shorter than format " + std::to_string(fmt_) + "'s " +
                                 std::to_string(kMinLength[fmt_]) + " bytes");
    }
    if (minor >= 4) {
      uint64_t c64 = LoadLE<uint64_t>(h + 247);
      if (c64 != 0) {
        if (count != 0 && count != c64) {
          return src_->Fail(107, "legacy point count " + std::to_string(count) +
                                     " disagrees with the 64-bit count " + std::to_string(c64));
        }
        count = c64;
      }
    }
    if (offset_ < header_size || offset_ > src_->size()) {
      return src_->Fail(96, "offset to point data " + std::to_string(offset_) +
                                " lies outside [header size " + std::to_string(header_size) +
                                ", file size " + std::to_string(src_->size()) + "]");
    }
    uint64_t avail = src_->size() - offset_;
    if (!compressed_ && count > avail / record_length_) {
      return src_->Fail(offset_, "header declares " + std::to_string(count) + " points of " +
                                     std::to_string(record_length_) + " bytes but only " +
                                     std::to_string(avail) + " bytes follow (file truncated?)");
    }
    for (int a = 0; a < 3; ++a) {
      scale_[a] = LoadLE<double>(h + 131 + 8 * a);
      offs_[a] = LoadLE<double>(h + 155 + 8 * a);
      // Every int32 coordinate must map to a finite value.
      if (!std::isfinite(scale_[a]) || scale_[a] == 0 || !std::isfinite(offs_[a]) ||
          !std::isfinite(std::fabs(scale_[a]) * 2147483648.0 + std::fabs(offs_[a])))
        return src_->Fail(131 + 8 * a, "scale/offset must be finite and the scale non-zero");
    }
    count_ = count;
    rec_.point_format = fmt_;
    rec_.record_length = record_length_;
    rec_.points = count;
    rec_.version_minor = minor;
    rec_.compressed = compressed_;
    for (int a = 0; a < 3; ++a) {
      rec_.scale[a] = scale_[a];
      rec_.offset[a] = offs_[a];
    }
    info_.path = name;
    info_.format = "las";
    info_.format_version = std::to_string(major) + "." + std::to_string(minor);
    info_.declared_points = count;
    info_.count_known = true;
    core::Vec3d mx{LoadLE<double>(h + 179), LoadLE<double>(h + 195), LoadLE<double>(h + 211)};
    core::Vec3d mn{LoadLE<double>(h + 187), LoadLE<double>(h + 203), LoadLE<double>(h + 219)};
    info_.declared_bounds = core::Box3d(mn, mx);
    info_.attributes = kIntensity | (kRgbOffset[fmt_] ? kColor : 0u);
    if (!compressed_) {
      PW_TRY(src_->SeekForward(header_size, "VLRs"));
      if (WithoutIntensity(LoadLE<uint32_t>(h + 100))) info_.attributes &= ~uint32_t{kIntensity};
      PW_TRY(src_->SeekForward(offset_, "point data"));
      return core::Ok();
    }
    PW_TRY(src_->SeekForward(header_size, "VLRs"));
    PW_TRY_ASSIGN(LazVlr vlr, FindLazVlr(LoadLE<uint32_t>(h + 100)));
    PW_TRY(src_->SeekForward(offset_, "point data"));
    LazLayout layout;
    layout.point_offset = offset_;
    layout.points = count;
    layout.record_length = record_length_;
    layout.point_format = fmt_;
    PW_TRY_ASSIGN(laz_, LazDecoder::Open(*src_, vlr, layout));
    info_.format = "laz";
    info_.format_version += " (LAZ compressor " + std::to_string(vlr.compressor) + ")";
    for (const auto& w : laz_->warnings()) {
      info_.warnings.push_back(w);
      std::fprintf(stderr, "warning: %s\n", w.c_str());
    }
    return core::Ok();
  }

  // True when pointwall's attributes VLR says that the intensity field holds no data. Walks
  // the VLRs leniently: anything that does not fit before the point data ends the walk.
  bool WithoutIntensity(uint32_t vlr_count) {
    for (uint32_t i = 0; i < vlr_count && i < 1000; ++i) {
      uint64_t at = src_->tell();
      if (at + 54 > offset_) return false;
      unsigned char v[54];
      if (!src_->ReadExact(v, 54, "VLR header").ok()) return false;
      uint16_t record_id = LoadLE<uint16_t>(v + 18), length = LoadLE<uint16_t>(v + 20);
      if (at + 54 + length > offset_) return false;
      if (record_id == kAttributesVlrId &&
          std::string_view(reinterpret_cast<char*>(v + 2),
                           strnlen(reinterpret_cast<char*>(v + 2), 16)) == kPointwallVlrUser) {
        std::string payload(length, '\0');
        if (!src_->ReadExact(payload.data(), length, "VLR").ok()) return false;
        return payload == kNoIntensity;
      }
      if (!src_->Skip(length, "VLR").ok()) return false;
    }
    return false;
  }

  // Walks the VLRs between the header and the point data for the LASzip one.
  core::Result<LazVlr> FindLazVlr(uint32_t vlr_count) {
    for (uint32_t i = 0; i < vlr_count; ++i) {
      uint64_t at = src_->tell();
      if (at + 54 > offset_) break;
      unsigned char v[54];
      PW_TRY(src_->ReadExact(v, 54, "VLR header"));
      uint16_t record_id = LoadLE<uint16_t>(v + 18);
      uint16_t length = LoadLE<uint16_t>(v + 20);
      if (at + 54 + length > offset_) {
        return src_->Fail(at, "VLR " + std::to_string(i) + " (" + std::to_string(length) +
                                  " bytes) runs past the point data offset " +
                                  std::to_string(offset_));
      }
      if (record_id == kLazVlrRecordId &&
          std::string_view(reinterpret_cast<char*>(v + 2), 14) == std::string_view(kLazVlrUser)) {
        std::vector<uint8_t> payload(length);
        PW_TRY(src_->ReadExact(payload.data(), length, "LASzip VLR"));
        return ParseLazVlr(payload.data(), payload.size(),
                           src_->name() + ": offset " + std::to_string(at + 54));
      }
      PW_TRY(src_->Skip(length, "VLR"));
    }
    return core::Fail(
        src_->name(),
        ": offset 104: the point format byte says LAZ (compressed) but there is no "
        "LASzip VLR (user id \"laszip encoded\", record 22204) before the point data");
  }

  const ScanInfo& info() const override { return info_; }
  const LasRecordInfo& record_info() const override { return rec_; }

  core::Result<size_t> ReadRecords(uint8_t* out, size_t max) override {
    if (failed_) return core::Fail(info_.path, ": reading after an error");
    size_t n = static_cast<size_t>(std::min<uint64_t>(count_ - done_, max));
    if (n == 0) return size_t{0};
    size_t rl = record_length_;
    auto st = laz_ ? laz_->Decode(out, n)
                   : src_->ReadExact(out, n * rl, "point " + std::to_string(done_));
    if (!st.ok()) {
      failed_ = true;
      return st.error();
    }
    done_ += n;
    return n;
  }

  core::Result<size_t> Read(PointChunk& out, size_t max_points) override {
    out.clear();
    out.attributes = info_.attributes;
    if (failed_) return core::Fail(info_.path, ": reading after an error");
    size_t n = static_cast<size_t>(std::min<uint64_t>(count_ - done_, max_points));
    if (n == 0) return size_t{0};
    out.reserve(n);
    size_t rl = record_length_;
    size_t rgb = kRgbOffset[fmt_];
    constexpr size_t kBlock = 1 << 15;
    for (size_t d = 0; d < n;) {
      size_t k = std::min(kBlock, n - d);
      buf_.resize(k * rl);
      auto st = laz_ ? laz_->Decode(buf_.data(), k)
                     : src_->ReadExact(buf_.data(), k * rl, "point " + std::to_string(done_));
      if (!st.ok()) {
        failed_ = true;
        return st.error();
      }
      for (size_t i = 0; i < k; ++i) {
        const unsigned char* p = buf_.data() + i * rl;
        out.position.push_back({LoadLE<int32_t>(p) * scale_[0] + offs_[0],
                                LoadLE<int32_t>(p + 4) * scale_[1] + offs_[1],
                                LoadLE<int32_t>(p + 8) * scale_[2] + offs_[2]});
        out.intensity.push_back(static_cast<float>(LoadLE<uint16_t>(p + 12) / 65535.0));
        if (rgb) {
          out.color.push_back({LoadLE<uint16_t>(p + rgb), LoadLE<uint16_t>(p + rgb + 2),
                               LoadLE<uint16_t>(p + rgb + 4)});
        }
      }
      d += k;
      done_ += k;
    }
    return n;
  }

 private:
  std::unique_ptr<Source> src_;
  std::unique_ptr<LazDecoder> laz_;
  bool compressed_ = false;
  ScanInfo info_;
  LasRecordInfo rec_;
  uint32_t offset_ = 0;
  uint16_t record_length_ = 0;
  int fmt_ = 0;
  uint64_t count_ = 0, done_ = 0;
  bool failed_ = false;
  double scale_[3] = {1, 1, 1}, offs_[3] = {0, 0, 0};
  std::vector<unsigned char> buf_;
};

using core::StoreLE;

class LasWriter final : public PointWriter {
 public:
  // laz: LAS 1.2 point format 0/2 compressed with LAZ compressor 2 (docs/formats/laz.md);
  // else LAS 1.4 point format 6/7.
  LasWriter(std::unique_ptr<Sink> sink, const WriterOptions& o, bool laz)
      : sink_(std::move(sink)), opts_(o), color_(o.attributes & kColor), laz_(laz) {
    if (laz_)
      laz_writer_ = std::make_unique<LazRecordWriter>(*sink_, color_ ? 2 : 0, RecordLength(), 0);
  }

  core::Status Begin() {
    double s = opts_.las_scale;
    if (!(std::isfinite(s) && s > 0))
      return core::Fail(sink_->path(), ": LAS scale must be positive");
    if (!opts_.bounds.empty()) {
      if (!core::IsFinite(opts_.bounds.min) || !core::IsFinite(opts_.bounds.max))
        return core::Fail(sink_->path(), ": bounds hint is not finite");
      SetOffset(opts_.bounds.center());
    }
    unsigned char h[375] = {};
    if (!laz_) {
      PW_TRY(sink_->Write(h, sizeof h));  // rewritten at Close
      if (opts_.attributes & kIntensity) return core::Ok();
      // LAS records always have an intensity field; this VLR says that ours holds none.
      unsigned char v[54] = {};
      std::memcpy(v + 2, kPointwallVlrUser, std::strlen(kPointwallVlrUser));
      StoreLE<uint16_t>(v + 18, kAttributesVlrId);
      StoreLE<uint16_t>(v + 20, static_cast<uint16_t>(std::strlen(kNoIntensity)));
      std::memcpy(v + 22, "attributes", 10);
      PW_TRY(sink_->Write(v, sizeof v));
      PW_TRY(sink_->Write(kNoIntensity, std::strlen(kNoIntensity)));
      vlrs_ = 1;
      point_offset_ = static_cast<uint32_t>(375 + 54 + std::strlen(kNoIntensity));
      return core::Ok();
    }
    PW_TRY_ASSIGN(point_offset_, WriteLazPreamble(*sink_, laz_writer_->vlr()));
    return laz_writer_->Begin();
  }

  size_t RecordLength() const { return laz_ ? (color_ ? 26 : 20) : (color_ ? 36 : 30); }

  core::Status Write(const PointChunk& c) override {
    if (closed_) return core::Fail(sink_->path(), ": write after close");
    size_t rl = RecordLength();
    buf_.assign(c.size() * rl, 0);
    for (size_t i = 0; i < c.size(); ++i) {
      const core::Vec3d& p = c.position[i];
      uint64_t idx = count_ + i;
      if (!core::IsFinite(p))
        return core::Fail(sink_->path(), ": point ", std::to_string(idx),
                          ": non-finite coordinate");
      if (!have_offset_) SetOffset(p);
      unsigned char* r = buf_.data() + i * rl;
      for (int a = 0; a < 3; ++a) {
        double q = std::round((p[a] - offset_[a]) / opts_.las_scale);
        if (!(q >= -2147483648.0 && q <= 2147483647.0)) {
          return core::Fail(sink_->path(), ": point ", std::to_string(idx), ": ", "xyz"[a], " = ",
                            FormatDouble(p[a]), " cannot be stored with scale ",
                            FormatDouble(opts_.las_scale), " and offset ", FormatDouble(offset_[a]),
                            " (int32 overflow); use a coarser las_scale");
        }
        int32_t v = static_cast<int32_t>(q);
        StoreLE(r + 4 * a, v);
        lo_[a] = std::min(lo_[a], v);
        hi_[a] = std::max(hi_[a], v);
      }
      double in = c.has(kIntensity) ? c.intensity[i] : 0.0;
      if (!(in >= 0)) in = 0;
      StoreLE<uint16_t>(r + 12, static_cast<uint16_t>(std::lround(std::min(in, 1.0) * 65535.0)));
      r[14] = laz_ ? 0x09 : 0x11;  // return 1 of 1 (3 + 3 bits in formats 0-5, 4 + 4 in 6-10)
      if (color_) {
        Rgb16 k = c.has(kColor) ? c.color[i] : Rgb16{};
        size_t o = laz_ ? 20 : 30;
        StoreLE(r + o, k.r);
        StoreLE(r + o + 2, k.g);
        StoreLE(r + o + 4, k.b);
      }
    }
    if (laz_)
      PW_TRY(laz_writer_->Write(buf_.data(), c.size()));
    else
      PW_TRY(sink_->Write(buf_.data(), buf_.size()));
    count_ += c.size();
    return core::Ok();
  }

  core::Status Close() override {
    if (closed_) return core::Fail(sink_->path(), ": closed twice");
    closed_ = true;
    if (laz_) {
      PW_TRY(laz_writer_->Finish());
      return CloseLaz();
    }
    unsigned char h[375] = {};
    std::memcpy(h, "LASF", 4);
    StoreLE<uint16_t>(h + 6, 0x10);  // global encoding: WKT coordinate system bit (formats 6-10)
    h[24] = 1;
    h[25] = 4;
    std::memcpy(h + 26, "pointwall", 9);
    std::memcpy(h + 58, "pointwall pw::io", 16);
    std::time_t now = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&now, &tm);
    StoreLE<uint16_t>(h + 90, static_cast<uint16_t>(tm.tm_yday + 1));
    StoreLE<uint16_t>(h + 92, static_cast<uint16_t>(tm.tm_year + 1900));
    StoreLE<uint16_t>(h + 94, 375);
    StoreLE<uint32_t>(h + 96, vlrs_ ? point_offset_ : 375);
    StoreLE<uint32_t>(h + 100, vlrs_);
    h[104] = color_ ? 7 : 6;
    StoreLE<uint16_t>(h + 105, color_ ? 36 : 30);
    StoreLE<uint32_t>(h + 107, 0);  // legacy count: 0 for formats 6-10
    FillScaleAndBounds(h);
    StoreLE<uint64_t>(h + 247, count_);
    StoreLE<uint64_t>(h + 255, count_);  // all points are first returns
    PW_TRY(sink_->WriteAt(0, h, sizeof h));
    return sink_->Commit();
  }

 private:
  // The LAS 1.2 header of a LAZ file (point format 0/2 with the compression bit).
  core::Status CloseLaz() {
    if (count_ > UINT32_MAX)
      return core::Fail(sink_->path(), ": LAZ output (LAS 1.2) holds at most 2^32 - 1 points");
    LazHeader f;
    f.point_format = color_ ? 2 : 0;
    f.record_length = static_cast<uint16_t>(RecordLength());
    f.point_offset = point_offset_;
    f.points = count_;
    for (int a = 0; a < 3; ++a) {
      f.scale[a] = opts_.las_scale;
      f.offset[a] = offset_[a];
      f.max[a] = count_ ? hi_[a] * opts_.las_scale + offset_[a] : 0;
      f.min[a] = count_ ? lo_[a] * opts_.las_scale + offset_[a] : 0;
    }
    uint8_t h[227];
    FillLazHeader(h, f);
    PW_TRY(sink_->WriteAt(0, h, sizeof h));
    return sink_->Commit();
  }

  // Scale, offset and bounds at 131-226 (the same in every LAS version).
  void FillScaleAndBounds(unsigned char* h) const {
    for (int a = 0; a < 3; ++a) {
      StoreLE<double>(h + 131 + 8 * a, opts_.las_scale);
      StoreLE<double>(h + 155 + 8 * a, offset_[a]);
      double mx = count_ ? hi_[a] * opts_.las_scale + offset_[a] : 0;
      double mn = count_ ? lo_[a] * opts_.las_scale + offset_[a] : 0;
      StoreLE<double>(h + 179 + 16 * a, mx);
      StoreLE<double>(h + 187 + 16 * a, mn);
    }
  }

  // Offsets are whole metres near the data so the int32 range (+-214 km at 0.1 mm) is centred.
  void SetOffset(const core::Vec3d& p) {
    for (int a = 0; a < 3; ++a) offset_[a] = std::floor(p[a]);
    have_offset_ = true;
  }

  std::unique_ptr<Sink> sink_;
  WriterOptions opts_;
  bool color_;
  bool laz_;
  std::unique_ptr<LazRecordWriter> laz_writer_;
  uint32_t point_offset_ = 0, vlrs_ = 0;
  bool closed_ = false, have_offset_ = false;
  double offset_[3] = {0, 0, 0};
  int32_t lo_[3] = {INT32_MAX, INT32_MAX, INT32_MAX}, hi_[3] = {INT32_MIN, INT32_MIN, INT32_MIN};
  uint64_t count_ = 0;
  std::vector<unsigned char> buf_;
};

}  // namespace

core::Result<std::unique_ptr<PointReader>> OpenLasReader(std::unique_ptr<Source> src) {
  auto r = std::make_unique<LasReader>(std::move(src));
  PW_TRY(r->Open());
  return std::unique_ptr<PointReader>(std::move(r));
}

core::Result<std::unique_ptr<LasRecordReader>> OpenLasRecordReader(std::unique_ptr<Source> src) {
  auto r = std::make_unique<LasReader>(std::move(src));
  PW_TRY(r->Open());
  return std::unique_ptr<LasRecordReader>(std::move(r));
}

core::Result<std::unique_ptr<PointWriter>> CreateLasWriter(const std::string& path,
                                                           const WriterOptions& o) {
  PW_TRY_ASSIGN(auto sink, Sink::Create(path));
  auto w = std::make_unique<LasWriter>(std::move(sink), o, false);
  PW_TRY(w->Begin());
  return std::unique_ptr<PointWriter>(std::move(w));
}

core::Result<std::unique_ptr<PointWriter>> CreateLazWriter(const std::string& path,
                                                           const WriterOptions& o) {
  PW_TRY_ASSIGN(auto sink, Sink::Create(path));
  auto w = std::make_unique<LasWriter>(std::move(sink), o, true);
  PW_TRY(w->Begin());
  return std::unique_ptr<PointWriter>(std::move(w));
}

}  // namespace pw::io
