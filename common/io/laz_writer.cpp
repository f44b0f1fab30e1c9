// LAZ encoding (compressor 2, items POINT10/GPSTIME11/RGB12/BYTE version 2; compressor 3,
// POINT14/RGB14/RGBNIR14/BYTE14 version 3) and the chunk table: docs/formats/laz.md.
#include <algorithm>
#include <cmath>
#include <ctime>

#include "io/laz.h"
#include "io/writer.h"

namespace pw::io {
namespace {

using laz::Ld;

template <class T>
void Put(std::vector<uint8_t>& out, T v) {
  size_t at = out.size();
  out.resize(at + sizeof(T));
  std::memcpy(out.data() + at, &v, sizeof v);
}

constexpr uint16_t kBaseLength[4] = {20, 28, 26, 34};
constexpr uint16_t kBaseLength14[3] = {30, 36, 38};

// Formats 6-10 need the WKT bit of the global encoding.
void PutGlobalWkt(uint8_t* h) {
  uint16_t g;
  std::memcpy(&g, h + 6, 2);
  g = static_cast<uint16_t>(g | 0x10);
  std::memcpy(h + 6, &g, 2);
}

}  // namespace

std::vector<uint8_t> EncodeLazChunkTable(const std::vector<uint32_t>& counts,
                                         const std::vector<uint32_t>& bytes, bool variable) {
  std::vector<uint8_t> out;
  Put<uint32_t>(out, 0);  // version
  Put<uint32_t>(out, static_cast<uint32_t>(bytes.size()));
  if (bytes.empty()) return out;
  laz::Encoder enc(&out);
  laz::IntegerCoder ic(false, 32, 2);
  ic.Init();
  enc.Init();
  for (size_t i = 0; i < bytes.size(); ++i) {
    if (variable)
      ic.Compress(enc, i ? static_cast<int32_t>(counts[i - 1]) : 0, static_cast<int32_t>(counts[i]),
                  0);
    ic.Compress(enc, i ? static_cast<int32_t>(bytes[i - 1]) : 0, static_cast<int32_t>(bytes[i]), 1);
  }
  enc.Done();
  return out;
}

std::string LazRecordWriter::Problem(int point_format, uint16_t record_length) {
  if (point_format < 0 || point_format > 8 || (point_format > 3 && point_format < 6))
    return "LAZ output knows point formats 0-3 and 6-8, not " + std::to_string(point_format);
  uint16_t base = point_format < 6 ? kBaseLength[point_format] : kBaseLength14[point_format - 6];
  if (record_length < base) {
    return "point record length " + std::to_string(record_length) + " is shorter than format " +
           std::to_string(point_format) + "'s " + std::to_string(base);
  }
  return "";
}

LazRecordWriter::LazRecordWriter(Sink& sink, int point_format, uint16_t record_length,
                                 uint32_t chunk_size)
    : sink_(sink),
      fmt_(point_format),
      record_length_(record_length),
      chunk_size_(chunk_size ? chunk_size : 50000),
      enc_(&out_) {
  if (fmt_ >= 6) {
    items_.push_back({laz::kPoint14, 30, 3});
    if (fmt_ == 7) items_.push_back({laz::kRgb14, 6, 3});
    if (fmt_ == 8) items_.push_back({laz::kRgbNir14, 8, 3});
    int extra = record_length_ - kBaseLength14[fmt_ - 6];
    if (extra > 0) items_.push_back({laz::kByte14, static_cast<uint16_t>(extra), 3});
    layered_ = std::make_unique<laz::LayeredEncoder>(items_);
    return;
  }
  items_.push_back({laz::kPoint10, 20, 2});
  if (fmt_ == 1 || fmt_ == 3) items_.push_back({laz::kGpsTime11, 8, 2});
  if (fmt_ == 2 || fmt_ == 3) items_.push_back({laz::kRgb12, 6, 2});
  int extra = record_length_ - kBaseLength[fmt_];
  if (extra > 0) items_.push_back({laz::kByte, static_cast<uint16_t>(extra), 2});
  size_t off = 0;
  for (const auto& it : items_) {
    coders_.push_back(laz::MakePointwiseItem(it, false));
    offsets_.push_back(off);
    off += it.size;
  }
}

LazRecordWriter::~LazRecordWriter() = default;

LazVlr LazRecordWriter::vlr() const {
  LazVlr v;
  v.compressor = layered_ ? 3 : 2;
  v.coder = 0;
  v.version_major = layered_ ? 3 : 2;
  v.version_minor = layered_ ? 4 : 2;
  v.version_revision = layered_ ? 3 : 0;
  v.options = 0;
  v.chunk_size = chunk_size_;
  v.items = items_;
  return v;
}

core::Status LazRecordWriter::Begin() {
  data_start_ = sink_.tell();
  int64_t placeholder = -1;
  return sink_.Write(&placeholder, 8);
}

core::Status LazRecordWriter::Write(const uint8_t* records, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* r = records + i * record_length_;
    if (layered_) {
      pending_.insert(pending_.end(), r, r + record_length_);
    } else if (in_chunk_ == 0) {
      out_.insert(out_.end(), r, r + record_length_);
      for (size_t k = 0; k < coders_.size(); ++k) coders_[k]->Init(r + offsets_[k]);
      enc_.Init();
    } else {
      for (size_t k = 0; k < coders_.size(); ++k) coders_[k]->Encode(enc_, r + offsets_[k]);
    }
    if (++in_chunk_ == chunk_size_) PW_TRY(FlushChunk());
  }
  return core::Ok();
}

core::Status LazRecordWriter::EndChunk() { return FlushChunk(); }

core::Status LazRecordWriter::FlushChunk() {
  if (in_chunk_ == 0) return core::Ok();
  if (layered_) {
    layered_->EncodeChunk(pending_.data(), in_chunk_, out_);
    pending_.clear();
  } else {
    enc_.Done();
  }
  if (out_.size() > UINT32_MAX) return core::Fail(sink_.path(), ": LAZ chunk over 4 GiB");
  chunk_bytes_.push_back(static_cast<uint32_t>(out_.size()));
  chunk_counts_.push_back(in_chunk_);
  PW_TRY(sink_.Write(out_.data(), out_.size()));
  out_.clear();
  in_chunk_ = 0;
  return core::Ok();
}

core::Status LazRecordWriter::Finish() {
  PW_TRY(FlushChunk());
  int64_t table = static_cast<int64_t>(sink_.tell());
  std::vector<uint8_t> t =
      EncodeLazChunkTable(chunk_counts_, chunk_bytes_, chunk_size_ == kLazVariableChunks);
  PW_TRY(sink_.Write(t.data(), t.size()));
  return sink_.WriteAt(data_start_, &table, 8);
}

std::vector<uint8_t> MakeLasVlr(const char* user_id, uint16_t record_id, const char* description,
                                const std::vector<uint8_t>& payload) {
  std::vector<uint8_t> v(54 + payload.size(), 0);
  std::memcpy(v.data() + 2, user_id, std::min<size_t>(16, std::strlen(user_id)));
  uint16_t len = static_cast<uint16_t>(payload.size());
  std::memcpy(v.data() + 18, &record_id, 2);
  std::memcpy(v.data() + 20, &len, 2);
  std::memcpy(v.data() + 22, description, std::min<size_t>(32, std::strlen(description)));
  if (!payload.empty()) std::memcpy(v.data() + 54, payload.data(), payload.size());
  return v;
}

core::Result<uint32_t> WriteLazPreamble(Sink& sink, const LazVlr& vlr, uint16_t header_size,
                                        const std::vector<std::vector<uint8_t>>& before) {
  std::vector<uint8_t> h(header_size, 0);
  PW_TRY(sink.Write(h.data(), h.size()));
  for (const auto& v : before) PW_TRY(sink.Write(v.data(), v.size()));
  std::vector<uint8_t> v = MakeLasVlr(
      kLazVlrUser, kLazVlrRecordId,
      vlr.compressor == 3 ? "LAZ compressor 3 (pointwall)" : "LAZ compressor 2 (pointwall)",
      SerializeLazVlr(vlr));
  PW_TRY(sink.Write(v.data(), v.size()));
  return static_cast<uint32_t>(sink.tell());
}

void FillLazHeader(uint8_t* h, const LazHeader& f) {
  auto put = [&](size_t at, auto v) { std::memcpy(h + at, &v, sizeof v); };
  const bool v14 = f.point_format >= 6;
  std::memset(h, 0, f.header_size());
  std::memcpy(h, "LASF", 4);
  if (v14) put(6, uint16_t{0x10});  // global encoding: WKT bit (required for formats 6-10)
  h[24] = 1;
  h[25] = v14 ? 4 : 2;
  std::memcpy(h + 26, "pointwall", 9);
  std::memcpy(h + 58, "pointwall pw::io", 16);
  std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  put(90, static_cast<uint16_t>(tm.tm_yday + 1));
  put(92, static_cast<uint16_t>(tm.tm_year + 1900));
  put(94, f.header_size());
  put(96, f.point_offset);
  put(100, f.vlr_count);
  h[104] = static_cast<uint8_t>(f.point_format | 0x80);
  put(105, f.record_length);
  if (!v14) {
    put(107, static_cast<uint32_t>(f.points));
    put(111, static_cast<uint32_t>(f.points));  // all points are counted as first returns
  }
  for (int a = 0; a < 3; ++a) {
    put(131 + 8 * a, f.scale[a]);
    put(155 + 8 * a, f.offset[a]);
    put(179 + 16 * a, f.max[a]);
    put(187 + 16 * a, f.min[a]);
  }
  if (v14) {
    put(227, uint64_t{0});  // no waveform data
    put(235, f.evlr_offset);
    put(243, f.evlr_count);
    put(247, f.points);
    put(255, f.points);
  }
}

core::Status WriteLazFile(const std::string& path, const LasRecordInfo& info,
                          const uint8_t* records, uint64_t count, uint32_t chunk_size) {
  std::string why = LazRecordWriter::Problem(info.point_format, info.record_length);
  if (!why.empty()) return core::Fail(path, ": ", why);
  if (info.point_format < 6 && count > UINT32_MAX)
    return core::Fail(path, ": LAS 1.2 holds at most 2^32 - 1 points");
  PW_TRY_ASSIGN(auto sink, Sink::Create(path));
  LazRecordWriter w(*sink, info.point_format, info.record_length, chunk_size);
  LazHeader f;
  f.point_format = info.point_format;
  f.record_length = info.record_length;
  f.points = count;
  PW_TRY_ASSIGN(f.point_offset, WriteLazPreamble(*sink, w.vlr(), f.header_size()));
  PW_TRY(w.Begin());
  for (uint64_t i = 0; i < count; ++i) {
    for (int a = 0; a < 3; ++a) {
      int32_t q;
      std::memcpy(&q, records + i * info.record_length + 4 * a, 4);
      double v = q * info.scale[a] + info.offset[a];
      f.min[a] = i ? std::min(f.min[a], v) : v;
      f.max[a] = i ? std::max(f.max[a], v) : v;
    }
  }
  PW_TRY(w.Write(records, static_cast<size_t>(count)));
  PW_TRY(w.Finish());
  for (int a = 0; a < 3; ++a) {
    f.scale[a] = info.scale[a];
    f.offset[a] = info.offset[a];
  }
  std::vector<uint8_t> h(f.header_size());
  FillLazHeader(h.data(), f);
  PW_TRY(sink->WriteAt(0, h.data(), h.size()));
  return sink->Commit();
}

namespace {

// The header bytes and the VLRs (whole records) of a LAS file, for copying.
struct LasPreamble {
  std::vector<uint8_t> header;  // 375 bytes (zero past the file's header size)
  std::vector<std::vector<uint8_t>> vlrs;
  int point_format = -1;
};

core::Result<LasPreamble> ReadLasPreamble(const std::string& path) {
  PW_TRY_ASSIGN(auto src, Source::OpenFile(path));
  LasPreamble p;
  p.header.assign(375, 0);
  size_t got = src->ReadSome(p.header.data(), 227);
  if (got < 227 || std::memcmp(p.header.data(), "LASF", 4) != 0) return p;  // not LAS
  uint16_t hs = Ld<uint16_t>(p.header.data() + 94);
  uint32_t offset = Ld<uint32_t>(p.header.data() + 96), count = Ld<uint32_t>(p.header.data() + 100);
  if (hs < 227 || offset < hs || offset > src->size())
    return core::Fail(path, ": offset 94: header size / offset to point data out of range");
  if (hs > 227)
    PW_TRY(src->ReadExact(p.header.data() + 227, std::min<size_t>(hs, 375) - 227, "LAS header"));
  PW_TRY(src->SeekForward(hs, "VLRs"));
  for (uint32_t i = 0; i < count; ++i) {
    uint64_t at = src->tell();
    if (at + 54 > offset) break;
    std::vector<uint8_t> v(54);
    PW_TRY(src->ReadExact(v.data(), 54, "VLR header"));
    uint16_t id = Ld<uint16_t>(v.data() + 18), len = Ld<uint16_t>(v.data() + 20);
    if (at + 54 + len > offset)
      return core::Fail(path, ": offset ", std::to_string(at), ": VLR ", std::to_string(i),
                        " runs past the point data");
    v.resize(54 + size_t{len});
    PW_TRY(src->ReadExact(v.data() + 54, len, "VLR"));
    bool laszip = id == kLazVlrRecordId &&
                  std::memcmp(v.data() + 2, kLazVlrUser, std::strlen(kLazVlrUser)) == 0;
    // A COPC info VLR would describe a hierarchy that the copy does not have.
    bool copc = std::memcmp(v.data() + 2, "copc\0", 5) == 0;
    if (!laszip && !copc) p.vlrs.push_back(std::move(v));
  }
  p.point_format = p.header[104] & 0x3F;
  return p;
}

}  // namespace

std::string LasToLazProblem(const std::string& in) {
  auto p = ReadLasPreamble(in);
  if (!p.ok()) return p.error().message;
  if (p->point_format < 0) return in + ": not a LAS/LAZ file";
  int f = p->point_format;
  if (f > 10) return in + ": unknown point format " + std::to_string(f);
  if ((f > 3 && f < 6) || f > 8)
    return in + ": point format " + std::to_string(f) +
           " holds waveform packets, which the LAZ writer does not write";
  return "";
}

core::Result<LasToLazSummary> CopyLasToLaz(const std::string& in, const std::string& out,
                                           const std::function<void(uint64_t)>& progress) {
  std::string why = LasToLazProblem(in);
  if (!why.empty()) return core::Fail(why);
  PW_TRY_ASSIGN(LasPreamble pre, ReadLasPreamble(in));
  PW_TRY_ASSIGN(auto src, Source::OpenFile(in));
  PW_TRY_ASSIGN(auto reader, OpenLasRecordReader(std::move(src)));
  const LasRecordInfo& info = reader->record_info();
  why = LazRecordWriter::Problem(info.point_format, info.record_length);
  if (!why.empty()) return core::Fail(in, ": ", why);
  if (info.point_format < 6 && info.points > UINT32_MAX)
    return core::Fail(in, ": ", std::to_string(info.points),
                      " points do not fit the LAS 1.2 header of LAZ compressor 2");
  PW_TRY_ASSIGN(auto sink, Sink::Create(out));
  LazRecordWriter w(*sink, info.point_format, info.record_length, 50000);
  LazHeader f;
  f.point_format = info.point_format;
  f.record_length = info.record_length;
  f.vlr_count = static_cast<uint32_t>(pre.vlrs.size() + 1);
  PW_TRY_ASSIGN(f.point_offset, WriteLazPreamble(*sink, w.vlr(), f.header_size(), pre.vlrs));
  PW_TRY(w.Begin());
  std::vector<uint8_t> buf(size_t{info.record_length} << 16);
  uint64_t done = 0;
  for (;;) {
    PW_TRY_ASSIGN(size_t n, reader->ReadRecords(buf.data(), size_t{1} << 16));
    if (n == 0) break;
    PW_TRY(w.Write(buf.data(), n));
    done += n;
    if (progress) progress(done);
  }
  if (done != info.points)
    return core::Fail(in, ": read ", std::to_string(done), " of the header's ",
                      std::to_string(info.points), " points");
  PW_TRY(w.Finish());
  f.points = done;
  const uint8_t* h = pre.header.data();
  for (int a = 0; a < 3; ++a) {
    f.scale[a] = info.scale[a];
    f.offset[a] = info.offset[a];
    f.max[a] = Ld<double>(h + 179 + 16 * a);
    f.min[a] = Ld<double>(h + 187 + 16 * a);
  }
  std::vector<uint8_t> hd(f.header_size());
  FillLazHeader(hd.data(), f);
  // Copied from the input: file source id, global encoding, GUID, system id, date, return counts.
  std::memcpy(hd.data() + 4, h + 4, 20);
  std::memcpy(hd.data() + 26, h + 26, 32);
  std::memcpy(hd.data() + 90, h + 90, 4);
  if (f.point_format >= 6) {
    PutGlobalWkt(hd.data());
    if (info.version_minor >= 4) std::memcpy(hd.data() + 255, h + 255, 120);
  } else {
    std::memcpy(hd.data() + 111, h + 111, 20);
  }
  PW_TRY(sink->WriteAt(0, hd.data(), hd.size()));
  PW_TRY(sink->Commit());
  LasToLazSummary s;
  s.points = done;
  s.point_format = info.point_format;
  s.compressor = f.point_format >= 6 ? 3 : 2;
  s.vlrs_copied = static_cast<uint32_t>(pre.vlrs.size());
  return s;
}

}  // namespace pw::io
