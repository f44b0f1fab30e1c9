// LAZ encoding (compressor 2, items POINT10/GPSTIME11/RGB12/BYTE version 2) and the chunk
// table: docs/formats/laz.md.
#include <algorithm>
#include <cmath>
#include <ctime>

#include "io/laz.h"

namespace pw::io {
namespace {

template <class T>
void Put(std::vector<uint8_t>& out, T v) {
  size_t at = out.size();
  out.resize(at + sizeof(T));
  std::memcpy(out.data() + at, &v, sizeof v);
}

constexpr uint16_t kBaseLength[4] = {20, 28, 26, 34};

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
  if (point_format < 0 || point_format > 3)
    return "LAZ output knows point formats 0-3, not " + std::to_string(point_format);
  if (record_length < kBaseLength[point_format]) {
    return "point record length " + std::to_string(record_length) + " is shorter than format " +
           std::to_string(point_format) + "'s " + std::to_string(kBaseLength[point_format]);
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

LazVlr LazRecordWriter::vlr() const {
  LazVlr v;
  v.compressor = 2;
  v.coder = 0;
  v.version_major = 2;
  v.version_minor = 2;
  v.version_revision = 0;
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
    if (in_chunk_ == 0) {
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

core::Status LazRecordWriter::FlushChunk() {
  if (in_chunk_ == 0) return core::Ok();
  enc_.Done();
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
  std::vector<uint8_t> t = EncodeLazChunkTable(chunk_counts_, chunk_bytes_, false);
  PW_TRY(sink_.Write(t.data(), t.size()));
  return sink_.WriteAt(data_start_, &table, 8);
}

core::Result<uint32_t> WriteLazPreamble(Sink& sink, const LazVlr& vlr) {
  uint8_t h[227] = {};
  PW_TRY(sink.Write(h, sizeof h));
  std::vector<uint8_t> payload = SerializeLazVlr(vlr);
  uint8_t v[54] = {};
  std::memcpy(v + 2, kLazVlrUser, std::strlen(kLazVlrUser));
  uint16_t id = kLazVlrRecordId, len = static_cast<uint16_t>(payload.size());
  std::memcpy(v + 18, &id, 2);
  std::memcpy(v + 20, &len, 2);
  std::memcpy(v + 22, "LAZ compressor 2 (pointwall)", 28);
  PW_TRY(sink.Write(v, sizeof v));
  PW_TRY(sink.Write(payload.data(), payload.size()));
  return static_cast<uint32_t>(sink.tell());
}

void FillLazHeader(uint8_t* h, int point_format, uint16_t record_length, uint32_t point_offset,
                   uint64_t points, const double* scale, const double* offset, const double* min,
                   const double* max) {
  auto put = [&](size_t at, auto v) { std::memcpy(h + at, &v, sizeof v); };
  std::memset(h, 0, 227);
  std::memcpy(h, "LASF", 4);
  h[24] = 1;
  h[25] = 2;
  std::memcpy(h + 26, "pointwall", 9);
  std::memcpy(h + 58, "pointwall pw::io", 16);
  std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  put(90, static_cast<uint16_t>(tm.tm_yday + 1));
  put(92, static_cast<uint16_t>(tm.tm_year + 1900));
  put(94, uint16_t{227});
  put(96, point_offset);
  put(100, uint32_t{1});
  h[104] = static_cast<uint8_t>(point_format | 0x80);
  put(105, record_length);
  put(107, static_cast<uint32_t>(points));
  put(111, static_cast<uint32_t>(points));  // all points are counted as first returns
  for (int a = 0; a < 3; ++a) {
    put(131 + 8 * a, scale[a]);
    put(155 + 8 * a, offset[a]);
    put(179 + 16 * a, max[a]);
    put(187 + 16 * a, min[a]);
  }
}

core::Status WriteLazFile(const std::string& path, const LasRecordInfo& info,
                          const uint8_t* records, uint64_t count, uint32_t chunk_size) {
  std::string why = LazRecordWriter::Problem(info.point_format, info.record_length);
  if (!why.empty()) return core::Fail(path, ": ", why);
  if (count > UINT32_MAX) return core::Fail(path, ": LAS 1.2 holds at most 2^32 - 1 points");
  PW_TRY_ASSIGN(auto sink, Sink::Create(path));
  LazRecordWriter w(*sink, info.point_format, info.record_length, chunk_size);
  PW_TRY_ASSIGN(uint32_t point_offset, WriteLazPreamble(*sink, w.vlr()));
  PW_TRY(w.Begin());
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  for (uint64_t i = 0; i < count; ++i) {
    for (int a = 0; a < 3; ++a) {
      int32_t q;
      std::memcpy(&q, records + i * info.record_length + 4 * a, 4);
      double v = q * info.scale[a] + info.offset[a];
      lo[a] = i ? std::min(lo[a], v) : v;
      hi[a] = i ? std::max(hi[a], v) : v;
    }
  }
  PW_TRY(w.Write(records, static_cast<size_t>(count)));
  PW_TRY(w.Finish());
  uint8_t h[227];
  FillLazHeader(h, info.point_format, info.record_length, point_offset, count, info.scale,
                info.offset, lo, hi);
  PW_TRY(sink->WriteAt(0, h, sizeof h));
  return sink->Commit();
}

}  // namespace pw::io
