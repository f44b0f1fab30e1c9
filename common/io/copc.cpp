// COPC 1.0 writing and hierarchy reading (docs/formats/copc.md).
#include "io/copc.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <deque>
#include <set>

#include "io/laz.h"
#include "io/sink.h"
#include "io/source.h"

namespace pw::io {
namespace {

using laz::Ld;
using laz::St;

constexpr const char* kCopcUser = "copc";
constexpr uint16_t kCopcInfoId = 1, kCopcHierarchyId = 1000;
constexpr uint16_t kHeader14 = 375;
constexpr size_t kEvlrHeader = 60;

std::string KeyText(const CopcKey& k) {
  return std::to_string(k.level) + "-" + std::to_string(k.x) + "-" + std::to_string(k.y) + "-" +
         std::to_string(k.z);
}

}  // namespace

std::vector<uint8_t> EncodeCopcInfo(const CopcInfo& i) {
  std::vector<uint8_t> b(kCopcInfoBytes, 0);
  for (int a = 0; a < 3; ++a) St(b.data() + 8 * a, i.center[a]);
  St(b.data() + 24, i.halfsize);
  St(b.data() + 32, i.spacing);
  St(b.data() + 40, i.root_hier_offset);
  St(b.data() + 48, i.root_hier_size);
  St(b.data() + 56, i.gpstime_min);
  St(b.data() + 64, i.gpstime_max);
  return b;  // 72..159: reserved, zero
}

core::Result<CopcInfo> ParseCopcInfo(const uint8_t* d, size_t size, const std::string& where) {
  if (size != kCopcInfoBytes)
    return core::Fail(where, ": COPC info VLR has ", std::to_string(size), " bytes, not ",
                      std::to_string(kCopcInfoBytes));
  CopcInfo i;
  for (int a = 0; a < 3; ++a) i.center[a] = Ld<double>(d + 8 * a);
  i.halfsize = Ld<double>(d + 24);
  i.spacing = Ld<double>(d + 32);
  i.root_hier_offset = Ld<uint64_t>(d + 40);
  i.root_hier_size = Ld<uint64_t>(d + 48);
  i.gpstime_min = Ld<double>(d + 56);
  i.gpstime_max = Ld<double>(d + 64);
  bool finite = std::isfinite(i.halfsize) && std::isfinite(i.spacing);
  for (double c : i.center) finite = finite && std::isfinite(c);
  if (!finite || !(i.halfsize > 0))
    return core::Fail(where,
                      ": COPC info: the cube centre and half size must be finite, the "
                      "half size positive");
  return i;
}

std::vector<uint8_t> EncodeCopcPage(const std::vector<CopcEntry>& entries) {
  std::vector<uint8_t> b(entries.size() * kCopcEntryBytes);
  for (size_t k = 0; k < entries.size(); ++k) {
    uint8_t* p = b.data() + k * kCopcEntryBytes;
    const CopcEntry& e = entries[k];
    St(p, e.key.level);
    St(p + 4, e.key.x);
    St(p + 8, e.key.y);
    St(p + 12, e.key.z);
    St(p + 16, e.offset);
    St(p + 24, e.bytes);
    St(p + 28, e.point_count);
  }
  return b;
}

core::Result<std::vector<CopcEntry>> ParseCopcPage(const uint8_t* d, size_t size,
                                                   const std::string& where) {
  if (size % kCopcEntryBytes != 0)
    return core::Fail(where, ": COPC hierarchy page of ", std::to_string(size),
                      " bytes is not a multiple of ", kCopcEntryBytes);
  std::vector<CopcEntry> out(size / kCopcEntryBytes);
  for (size_t k = 0; k < out.size(); ++k) {
    const uint8_t* p = d + k * kCopcEntryBytes;
    CopcEntry& e = out[k];
    e.key = {Ld<int32_t>(p), Ld<int32_t>(p + 4), Ld<int32_t>(p + 8), Ld<int32_t>(p + 12)};
    e.offset = Ld<uint64_t>(p + 16);
    e.bytes = Ld<int32_t>(p + 24);
    e.point_count = Ld<int32_t>(p + 28);
    const CopcKey& q = e.key;
    bool key_ok = q.level >= 0 && q.level < 32 && q.x >= 0 && q.y >= 0 && q.z >= 0 &&
                  (int64_t{q.x} >> q.level) == 0 && (int64_t{q.y} >> q.level) == 0 &&
                  (int64_t{q.z} >> q.level) == 0;
    if (!key_ok)
      return core::Fail(where, ": COPC hierarchy entry ", std::to_string(k), ": invalid voxel key ",
                        KeyText(q));
    if (e.point_count < -1 || e.bytes < 0)
      return core::Fail(where, ": COPC hierarchy entry ", std::to_string(k),
                        ": negative byte size or point count ", std::to_string(e.point_count));
  }
  return out;
}

struct CopcWriter::Impl {
  std::unique_ptr<Sink> sink;
  CopcParams params;
  std::unique_ptr<LazRecordWriter> laz;
  uint32_t point_offset = 0;
  uint64_t next_chunk = 0;  // file offset of the next chunk
  std::vector<CopcEntry> entries;
  std::set<std::array<int32_t, 4>> keys;
  CopcSummary sum;
  int32_t lo[3] = {INT32_MAX, INT32_MAX, INT32_MAX}, hi[3] = {INT32_MIN, INT32_MIN, INT32_MIN};
  double gps_lo = 0, gps_hi = 0;
  bool finished = false;
};

CopcWriter::CopcWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CopcWriter::~CopcWriter() = default;

core::Result<std::unique_ptr<CopcWriter>> CopcWriter::Create(const std::string& path,
                                                             const CopcParams& p) {
  if (p.point_format < 6 || p.point_format > 8)
    return core::Fail(path, ": COPC uses point formats 6, 7 and 8, not ",
                      std::to_string(p.point_format));
  std::string why = LazRecordWriter::Problem(p.point_format, p.record_length);
  if (!why.empty()) return core::Fail(path, ": ", why);
  if (!(p.halfsize > 0) || !std::isfinite(p.halfsize))
    return core::Fail(path, ": COPC cube half size must be positive");
  auto impl = std::make_unique<Impl>();
  impl->params = p;
  PW_TRY_ASSIGN(impl->sink, Sink::Create(path));
  impl->laz = std::make_unique<LazRecordWriter>(*impl->sink, p.point_format, p.record_length,
                                                kLazVariableChunks);
  // The COPC info VLR comes first (at offset 375); its hierarchy fields are patched by Finish.
  std::vector<std::vector<uint8_t>> before = {
      MakeLasVlr(kCopcUser, kCopcInfoId, "COPC info", EncodeCopcInfo({}))};
  PW_TRY_ASSIGN(impl->point_offset,
                WriteLazPreamble(*impl->sink, impl->laz->vlr(), kHeader14, before));
  PW_TRY(impl->laz->Begin());
  impl->next_chunk = impl->laz->first_chunk_offset();
  return std::unique_ptr<CopcWriter>(new CopcWriter(std::move(impl)));
}

core::Status CopcWriter::AddNode(const CopcKey& key, const uint8_t* records, size_t n) {
  Impl& m = *impl_;
  const std::string& path = m.sink->path();
  if (m.finished) return core::Fail(path, ": COPC node added after Finish");
  bool key_ok = key.level >= 0 && key.level < 32 && key.x >= 0 && key.y >= 0 && key.z >= 0 &&
                (int64_t{key.x} >> key.level) == 0 && (int64_t{key.y} >> key.level) == 0 &&
                (int64_t{key.z} >> key.level) == 0;
  if (!key_ok)
    return core::Fail(path, ": voxel key ", KeyText(key),
                      " is outside COPC's range (levels 0-31, cells within the level)");
  if (!m.keys.insert({key.level, key.x, key.y, key.z}).second)
    return core::Fail(path, ": voxel key ", KeyText(key), " given twice");
  if (n > static_cast<size_t>(INT32_MAX))
    return core::Fail(path, ": node ", KeyText(key), " holds ", std::to_string(n),
                      " points, more than COPC's 32-bit count");
  CopcEntry e;
  e.key = key;
  if (n > 0) {
    const size_t rl = m.params.record_length;
    for (size_t i = 0; i < n; ++i) {
      const uint8_t* r = records + i * rl;
      for (int a = 0; a < 3; ++a) {
        int32_t v = Ld<int32_t>(r + 4 * a);
        m.lo[a] = std::min(m.lo[a], v);
        m.hi[a] = std::max(m.hi[a], v);
      }
      double t = Ld<double>(r + 22);
      if (m.sum.points == 0 && i == 0) m.gps_lo = m.gps_hi = t;
      m.gps_lo = std::min(m.gps_lo, t);
      m.gps_hi = std::max(m.gps_hi, t);
    }
    PW_TRY(m.laz->Write(records, n));
    PW_TRY(m.laz->EndChunk());
    const uint32_t bytes = m.laz->chunk_bytes().back();
    if (bytes > static_cast<uint32_t>(INT32_MAX))
      return core::Fail(path, ": node ", KeyText(key), " compresses to more than 2 GiB");
    e.offset = m.next_chunk;
    e.bytes = static_cast<int32_t>(bytes);
    e.point_count = static_cast<int32_t>(n);
    m.next_chunk += bytes;
  }
  m.entries.push_back(e);
  m.sum.points += n;
  ++m.sum.nodes;
  m.sum.depth = std::max(m.sum.depth, int(key.level));
  return core::Ok();
}

core::Result<CopcSummary> CopcWriter::Finish() {
  Impl& m = *impl_;
  if (m.finished) return core::Fail(m.sink->path(), ": COPC file finished twice");
  m.finished = true;
  if (m.entries.empty() || !m.keys.count({0, 0, 0, 0}))
    return core::Fail(m.sink->path(), ": a COPC file needs the root node 0-0-0-0");
  PW_TRY(m.laz->Finish());  // the chunk table
  // The hierarchy: one page holding every node, in one EVLR.
  const std::vector<uint8_t> page = EncodeCopcPage(m.entries);
  const uint64_t evlr = m.sink->tell();
  uint8_t eh[kEvlrHeader] = {};
  std::memcpy(eh + 2, kCopcUser, std::strlen(kCopcUser));
  St<uint16_t>(eh + 18, kCopcHierarchyId);
  St<uint64_t>(eh + 20, page.size());
  std::memcpy(eh + 28, "COPC hierarchy", 14);
  PW_TRY(m.sink->Write(eh, sizeof eh));
  PW_TRY(m.sink->Write(page.data(), page.size()));
  m.sum.hierarchy_offset = evlr + kEvlrHeader;
  m.sum.hierarchy_bytes = page.size();

  CopcInfo info;
  for (int a = 0; a < 3; ++a) info.center[a] = m.params.center[a];
  info.halfsize = m.params.halfsize;
  info.spacing = m.params.spacing;
  info.root_hier_offset = m.sum.hierarchy_offset;
  info.root_hier_size = m.sum.hierarchy_bytes;
  info.gpstime_min = m.gps_lo;
  info.gpstime_max = m.gps_hi;
  const std::vector<uint8_t> ib = EncodeCopcInfo(info);
  PW_TRY(m.sink->WriteAt(kHeader14 + 54, ib.data(), ib.size()));

  LazHeader f;
  f.point_format = m.params.point_format;
  f.record_length = m.params.record_length;
  f.point_offset = m.point_offset;
  f.vlr_count = 2;
  f.points = m.sum.points;
  f.evlr_offset = evlr;
  f.evlr_count = 1;
  for (int a = 0; a < 3; ++a) {
    f.scale[a] = m.params.scale[a];
    f.offset[a] = m.params.offset[a];
    f.min[a] = m.sum.points ? m.lo[a] * f.scale[a] + f.offset[a] : 0;
    f.max[a] = m.sum.points ? m.hi[a] * f.scale[a] + f.offset[a] : 0;
  }
  uint8_t h[kHeader14];
  FillLazHeader(h, f);
  PW_TRY(m.sink->WriteAt(0, h, sizeof h));
  m.sum.bytes = m.sink->tell();
  PW_TRY(m.sink->Commit());
  return m.sum;
}

core::Result<CopcFile> ReadCopcHierarchy(const std::string& path) {
  PW_TRY_ASSIGN(auto src, Source::OpenFile(path));
  return ReadCopcHierarchy(*src);
}

core::Result<CopcFile> ReadCopcHierarchy(Source& file) {
  Source* src = &file;
  const std::string& path = file.name();
  uint8_t h[kHeader14] = {};
  size_t got = src->ReadSome(h, sizeof h);
  if (got < 4 || std::memcmp(h, "LASF", 4) != 0)
    return core::Fail(path, ": offset 0: not a LAS file (no \"LASF\" signature)");
  if (got < kHeader14 || h[24] != 1 || h[25] != 4)
    return core::Fail(path, ": offset 24: a COPC file is LAS 1.4 with a 375-byte header");
  CopcFile out;
  out.point_format = h[104] & 0x3F;
  if ((h[104] & 0xC0) == 0 || out.point_format < 6 || out.point_format > 8)
    return core::Fail(path, ": offset 104: COPC needs LAZ point format 6, 7 or 8 (byte is ",
                      std::to_string(int(h[104])), ")");
  out.record_length = Ld<uint16_t>(h + 105);
  out.points = Ld<uint64_t>(h + 247);
  const uint32_t point_offset = Ld<uint32_t>(h + 96);
  const uint16_t header_size = Ld<uint16_t>(h + 94);
  if (header_size != kHeader14 || point_offset < kHeader14 + 54 + kCopcInfoBytes ||
      point_offset > src->size())
    return core::Fail(path, ": offset 94: header size ", std::to_string(header_size),
                      " / offset to point data ", std::to_string(point_offset),
                      " leave no room for the COPC info VLR");
  uint8_t v[54 + kCopcInfoBytes];
  PW_TRY(src->ReadAt(kHeader14, v, sizeof v, "COPC info VLR"));
  if (std::memcmp(v + 2, "copc\0", 5) != 0 || Ld<uint16_t>(v + 18) != kCopcInfoId ||
      Ld<uint16_t>(v + 20) != kCopcInfoBytes)
    return core::Fail(path,
                      ": offset 375: the first VLR is not the COPC info VLR (user \"copc\", "
                      "record 1, 160 bytes)");
  PW_TRY_ASSIGN(out.info,
                ParseCopcInfo(v + 54, kCopcInfoBytes, path + ": offset " + std::to_string(429)));
  // Pages, breadth first from the root page; each page is read once.
  std::deque<std::pair<uint64_t, uint64_t>> todo{
      {out.info.root_hier_offset, out.info.root_hier_size}};
  std::set<uint64_t> seen;
  uint64_t total = 0;
  while (!todo.empty()) {
    auto [off, size] = todo.front();
    todo.pop_front();
    const std::string where = path + ": hierarchy page at offset " + std::to_string(off);
    if (off < point_offset || off > src->size() || size > src->size() - off)
      return core::Fail(where, ": ", std::to_string(size), " bytes do not fit in the file (",
                        std::to_string(src->size()), " bytes)");
    if (!seen.insert(off).second) return core::Fail(where, ": page referenced twice");
    total += size;
    if (total > src->size()) return core::Fail(where, ": pages larger than the file");
    std::vector<uint8_t> b(static_cast<size_t>(size));
    PW_TRY(src->ReadAt(off, b.data(), b.size(), "COPC hierarchy page"));
    PW_TRY_ASSIGN(auto entries, ParseCopcPage(b.data(), b.size(), where));
    ++out.pages;
    for (const CopcEntry& e : entries) {
      if (e.point_count == -1) {
        todo.push_back({e.offset, static_cast<uint64_t>(e.bytes)});
        continue;
      }
      if (e.point_count > 0 && (e.offset < point_offset || e.offset > src->size() ||
                                static_cast<uint64_t>(e.bytes) > src->size() - e.offset))
        return core::Fail(where, ": node ", KeyText(e.key), ": chunk at ", std::to_string(e.offset),
                          " (", std::to_string(e.bytes), " bytes) lies outside the point data");
      out.nodes.push_back(e);
    }
  }
  return out;
}

}  // namespace pw::io
