// LAZ without real data: the entropy coder's mirror property, synthetic round trips through
// the LAZ writer and reader (records byte-identical), and corrupted copies of a synthetic file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "io/laz.h"
#include "io/laz_codec.h"
#include "io_test_util.h"

namespace pw::io {
namespace {

using test::ExpectError;
using test::TempDir;

// ---- entropy coder ---------------------------------------------------------------------------

TEST(LazCodec, SymbolsBitsAndIntegersRoundTrip) {
  std::mt19937 rng(7);
  struct Op {
    int kind;
    uint32_t a, b;
    int32_t pred, real;
  };
  std::vector<Op> ops;
  for (int i = 0; i < 20000; ++i) {
    Op o{static_cast<int>(rng() % 5), 0, 0, 0, 0};
    switch (o.kind) {
      case 0:
        o.a = rng() % 100 < 90 ? rng() % 3 : rng() % 300;
        break;  // skewed symbols
      case 1:
        o.a = rng() % 100 < 80;
        break;  // skewed bits
      case 2:
        o.b = 1 + rng() % 32;
        o.a = o.b == 32 ? rng() : rng() & ((1u << o.b) - 1);
        break;
      case 3:  // 32-bit corrector: tiny, large and extreme differences
        o.pred = static_cast<int32_t>(rng());
        o.real = rng() % 4 == 0 ? static_cast<int32_t>(rng())
                                : o.pred + static_cast<int32_t>(rng() % 200) - 100;
        if (rng() % 50 == 0)
          o.real = static_cast<int32_t>(static_cast<uint32_t>(o.pred) + 0x80000000u);
        o.b = rng() % 3;
        break;
      default:  // 16-bit corrector (wraps modulo 2^16)
        o.pred = static_cast<int32_t>(rng() % 65536);
        o.real = static_cast<int32_t>(rng() % 65536);
        break;
    }
    ops.push_back(o);
  }
  std::vector<uint8_t> bytes;
  {
    laz::Encoder e(&bytes);
    laz::SymbolModel m(300, false);
    laz::BitModel bm;
    laz::IntegerCoder i32(false, 32, 3), i16(false, 16);
    i32.Init();
    i16.Init();
    e.Init();
    for (const auto& o : ops) {
      if (o.kind == 0) e.EncodeSymbol(m, o.a);
      if (o.kind == 1) e.EncodeBit(bm, o.a);
      if (o.kind == 2) e.WriteBits(o.b, o.a);
      if (o.kind == 3) i32.Compress(e, o.pred, o.real, o.b);
      if (o.kind == 4) i16.Compress(e, o.pred, o.real);
    }
    e.Done();
  }
  laz::ByteIn in;
  in.Reset(bytes.data(), bytes.size(), 0);
  laz::Decoder d(&in);
  laz::SymbolModel m(300, true);
  laz::BitModel bm;
  laz::IntegerCoder i32(true, 32, 3), i16(true, 16);
  i32.Init();
  i16.Init();
  d.Init();
  for (size_t i = 0; i < ops.size(); ++i) {
    const auto& o = ops[i];
    if (o.kind == 0) {
      ASSERT_EQ(d.DecodeSymbol(m), o.a) << i;
    }
    if (o.kind == 1) {
      ASSERT_EQ(d.DecodeBit(bm), o.a) << i;
    }
    if (o.kind == 2) {
      ASSERT_EQ(d.ReadBits(o.b), o.a) << i;
    }
    if (o.kind == 3) {
      ASSERT_EQ(i32.Decompress(d, o.pred, o.b), o.real) << i;
    }
    if (o.kind == 4) {
      ASSERT_EQ(i16.Decompress(d, o.pred), o.real) << i;
    }
  }
  EXPECT_FALSE(in.overrun());
  // The decoder consumed exactly what the encoder wrote (chunks follow each other unframed).
  EXPECT_EQ(in.position(), bytes.size());
}

TEST(LazCodec, ChunkTableRoundTrip) {
  std::vector<uint32_t> counts = {50000, 1, 17, 50000, 3}, sizes = {1000, 9, 70, 123456, 12};
  for (bool variable : {false, true}) {
    auto t = EncodeLazChunkTable(counts, sizes, variable);
    ASSERT_GE(t.size(), 8u);
    EXPECT_EQ(LoadLE<uint32_t>(t.data() + 4), 5u);
    laz::ByteIn in;
    in.Reset(t.data() + 8, t.size() - 8, 0);
    laz::Decoder d(&in);
    laz::IntegerCoder ic(true, 32, 2);
    ic.Init();
    d.Init();
    int32_t pc = 0, pb = 0;
    for (size_t i = 0; i < sizes.size(); ++i) {
      if (variable) {
        EXPECT_EQ(static_cast<uint32_t>(pc = ic.Decompress(d, pc, 0)), counts[i]);
      }
      EXPECT_EQ(static_cast<uint32_t>(pb = ic.Decompress(d, pb, 1)), sizes[i]);
    }
    EXPECT_FALSE(in.overrun());
  }
}

// ---- synthetic records -----------------------------------------------------------------------

template <class T>
void Put(uint8_t* p, T v) {
  std::memcpy(p, &v, sizeof v);
}

// Records of LAS format `fmt` (0-3) plus `extra` bytes, exercising every coded field: returns
// (also invalid combinations), flags, classes, scan angles, point sources, GPS time with
// regular steps, repeats, multiples, backward steps, huge jumps and returns to older sequences,
// grey and coloured RGB, extra bytes.
std::vector<uint8_t> MakeRecords(int fmt, int extra, size_t n, uint16_t& rl, uint32_t seed) {
  static const int kBase[4] = {20, 28, 26, 34};
  rl = static_cast<uint16_t>(kBase[fmt] + extra);
  std::vector<uint8_t> out(n * rl, 0);
  std::mt19937 rng(seed);
  int32_t x = 1000000, y = -2000000, z = 5000;
  double t = 388000.5;
  double older = 100.25;
  for (size_t i = 0; i < n; ++i) {
    uint8_t* r = out.data() + i * rl;
    int mode = static_cast<int>(i / 500 % 4);  // vary the statistics through the file
    x += static_cast<int32_t>(rng() % (mode == 3 ? 2000000 : 200)) - (mode == 3 ? 1000000 : 100);
    y += static_cast<int32_t>(rng() % 300) - 120;
    z += static_cast<int32_t>(rng() % 41) - 20;
    if (i % 997 == 0) x = static_cast<int32_t>(rng());  // wild jumps
    Put(r, x);
    Put(r + 4, y);
    Put(r + 8, z);
    Put<uint16_t>(r + 12, static_cast<uint16_t>(rng() % 4 == 0 ? rng() : 300 + i % 7));
    uint32_t nret = 1 + rng() % 5, ret = 1 + rng() % nret;
    if (rng() % 40 == 0) ret = rng() % 8, nret = rng() % 8;  // malformed combinations
    r[14] =
        static_cast<uint8_t>(ret | (nret << 3) | ((i / 300 % 2) << 6) | ((rng() % 50 == 0) << 7));
    r[15] = static_cast<uint8_t>(rng() % 10 == 0 ? rng() % 32 : 2);
    r[16] = static_cast<uint8_t>(static_cast<int8_t>(static_cast<int>(i % 180) - 90));
    r[17] = static_cast<uint8_t>(rng() % 20 == 0 ? rng() : 7);
    Put<uint16_t>(r + 18, static_cast<uint16_t>(i / 700 + (rng() % 100 == 0 ? rng() : 0)));
    size_t o = 20;
    if (fmt == 1 || fmt == 3) {
      int k = static_cast<int>(rng() % 20);
      if (k < 10)
        t += 1e-5;       // regular pulses
      else if (k < 13) { /* same time */
      }                  // several returns of one pulse
      else if (k < 15)
        t += 1e-5 * (2 + rng() % 30);  // skipped pulses (multipliers)
      else if (k < 16)
        t -= 3e-5;  // backwards
      else if (k < 17)
        t += 1e-5 * 700;  // beyond the largest multiplier
      else if (k < 18)
        std::swap(t, older);  // back to another sequence (huge step)
      else if (k < 19)
        t += 1e4 * (1 + rng() % 5);  // huge forward jump
      else
        t += 1e-9;  // tiny step
      Put(r + o, t);
      o += 8;
    }
    if (fmt == 2 || fmt == 3) {
      uint16_t c[3];
      if (rng() % 3 == 0) {
        c[0] = c[1] = c[2] = static_cast<uint16_t>((i % 256) * 257);  // grey
      } else {
        for (auto& v : c) v = static_cast<uint16_t>(rng() % 4 == 0 ? rng() : (i * 97) % 65536);
      }
      std::memcpy(r + o, c, 6);
      o += 6;
    }
    for (int e = 0; e < extra; ++e) r[o + e] = static_cast<uint8_t>(e == 0 ? i % 256 : rng());
  }
  return out;
}

LasRecordInfo Info(int fmt, uint16_t rl) {
  LasRecordInfo info;
  info.point_format = fmt;
  info.record_length = rl;
  for (int a = 0; a < 3; ++a) {
    info.scale[a] = 0.001;
    info.offset[a] = 1000.0 * (a + 1);
  }
  return info;
}

struct Decoded {
  LasRecordInfo info;
  ScanInfo scan;
  std::vector<uint8_t> bytes;
};

core::Result<Decoded> Decode(const std::string& path, size_t step = 333) {
  PW_TRY_ASSIGN(auto src, Source::OpenFile(path));
  PW_TRY_ASSIGN(auto r, OpenLasRecordReader(std::move(src)));
  Decoded out;
  out.info = r->record_info();
  out.scan = r->info();
  std::vector<uint8_t> buf(step * out.info.record_length);
  while (true) {
    PW_TRY_ASSIGN(size_t n, r->ReadRecords(buf.data(), step));
    if (n == 0) break;
    out.bytes.insert(out.bytes.end(), buf.begin(), buf.begin() + n * out.info.record_length);
  }
  return out;
}

void ExpectRoundTrip(int fmt, int extra, size_t n, uint32_t chunk) {
  TempDir dir;
  uint16_t rl = 0;
  auto rec = MakeRecords(fmt, extra, n, rl, static_cast<uint32_t>(fmt * 100 + extra + n));
  std::string path = dir.File("r.laz");
  auto st = WriteLazFile(path, Info(fmt, rl), rec.data(), n, chunk);
  ASSERT_TRUE(st.ok()) << st.error().message;
  auto d = Decode(path);
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_TRUE(d->info.compressed);
  EXPECT_EQ(d->info.point_format, fmt);
  EXPECT_EQ(d->info.record_length, rl);
  ASSERT_EQ(d->info.points, n);
  ASSERT_EQ(d->bytes.size(), rec.size());
  for (size_t i = 0; i < n; ++i)
    ASSERT_EQ(0, std::memcmp(d->bytes.data() + i * rl, rec.data() + i * rl, rl))
        << "format " << fmt << " record " << i;
  EXPECT_TRUE(d->scan.warnings.empty());
  // Compressed: the synthetic records hold enough regularity to shrink.
  if (n > 1000) {
    EXPECT_LT(std::filesystem::file_size(path), rec.size());
  }
}

TEST(LazRoundTrip, Format0) { ExpectRoundTrip(0, 0, 5000, 50000); }
TEST(LazRoundTrip, Format1) { ExpectRoundTrip(1, 0, 5000, 1000); }
TEST(LazRoundTrip, Format2) { ExpectRoundTrip(2, 0, 5000, 777); }
TEST(LazRoundTrip, Format3ExtraBytes) { ExpectRoundTrip(3, 5, 6001, 1000); }  // last chunk: 1 point
TEST(LazRoundTrip, OnePointChunks) { ExpectRoundTrip(3, 1, 50, 1); }
TEST(LazRoundTrip, SinglePointAndEmpty) {
  ExpectRoundTrip(3, 0, 1, 50000);
  ExpectRoundTrip(1, 0, 0, 50000);
}

TEST(LazRoundTrip, PointWriterMatchesLasWriter) {
  TempDir dir;
  for (uint32_t attrs : {uint32_t{kIntensity}, uint32_t{kIntensity | kColor}}) {
    PointChunk c = test::SampleCloud(3000, attrs);
    WriterOptions o;
    o.attributes = attrs;
    for (const char* ext : {"las", "laz"}) {
      auto w = CreatePointWriter(dir.File(std::string("c.") + ext), o);
      ASSERT_TRUE(w.ok()) << w.error().message;
      ASSERT_TRUE((*w)->Write(c).ok());
      ASSERT_TRUE((*w)->Close().ok());
    }
    auto las = ReadAll(dir.File("c.las"));
    auto laz = ReadAll(dir.File("c.laz"));
    ASSERT_TRUE(las.ok()) << las.error().message;
    ASSERT_TRUE(laz.ok()) << laz.error().message;
    test::ExpectSame(*las, *laz);
    auto r = OpenPointReader(dir.File("c.laz"));
    ASSERT_TRUE(r.ok());
    EXPECT_EQ((*r)->info().format, "laz");
    EXPECT_EQ((*r)->info().declared_points, 3000u);
  }
}

// ---- compressor 3 (LAS 1.4 formats 6-8, layered) ---------------------------------------------

// Records of formats 6-8 with `extra` extra bytes. constant = true keeps most fields fixed (their
// layers are empty) and changes a few of them only in the last record of each chunk of `chunk`.
std::vector<uint8_t> MakeRecords14(int fmt, int extra, size_t n, uint16_t& rl, uint32_t seed,
                                   bool constant = false, uint32_t chunk = 0) {
  const uint16_t base = fmt == 6 ? 30 : (fmt == 7 ? 36 : 38);
  rl = static_cast<uint16_t>(base + extra);
  std::vector<uint8_t> out(n * rl, 0);
  std::mt19937 rng(seed);
  int32_t x = 1000, y = -5000, z = 300;
  double t = 4.5e8, older = 100.25;
  uint32_t channel = 0;
  for (size_t i = 0; i < n; ++i) {
    uint8_t* r = out.data() + i * rl;
    const bool last_of_chunk = chunk && (i % chunk == chunk - 1 || i + 1 == n);
    int mode = static_cast<int>(i / 500 % 4);
    x += static_cast<int32_t>(rng() % (mode == 3 ? 2000000 : 200)) - (mode == 3 ? 1000000 : 100);
    y += static_cast<int32_t>(rng() % 300) - 120;
    if (!constant) z += static_cast<int32_t>(rng() % 41) - 20;
    if (i % 997 == 0) x = static_cast<int32_t>(rng());  // wild jumps
    Put(r, x);
    Put(r + 4, y);
    Put(r + 8, constant && last_of_chunk ? z + 7 : z);
    Put<uint16_t>(r + 12,
                  constant ? 77 : static_cast<uint16_t>(rng() % 4 == 0 ? rng() : 300 + i % 7));
    uint32_t nret = 1 + rng() % 7, ret = 1 + rng() % nret;
    if (rng() % 40 == 0) ret = rng() % 16, nret = rng() % 16;  // malformed combinations
    if (constant) ret = nret = 1;
    r[14] = static_cast<uint8_t>(ret | (nret << 4));
    if (!constant && rng() % 50 == 0) channel = rng() % 4;  // scanner channel switches
    uint32_t flags = constant ? 0 : (rng() % 10 == 0 ? rng() % 16 : 2);
    uint32_t dir = constant ? 1 : (i / 300) % 2, edge = constant ? 0 : rng() % 50 == 0;
    r[15] = static_cast<uint8_t>(flags | (channel << 4) | (dir << 6) | (edge << 7));
    r[16] = static_cast<uint8_t>(constant ? 2 : (rng() % 10 == 0 ? rng() : 2 + i % 3));
    r[17] = static_cast<uint8_t>(constant ? 9 : (rng() % 20 == 0 ? rng() : 7));
    Put<int16_t>(r + 18, static_cast<int16_t>(constant ? (last_of_chunk ? -300 : 0)
                                                       : static_cast<int>(i % 900) - 450));
    Put<uint16_t>(r + 20,
                  static_cast<uint16_t>(constant ? 5 : i / 700 + (rng() % 100 == 0 ? rng() : 0)));
    if (!constant) {
      int k = static_cast<int>(rng() % 20);
      if (k < 10)
        t += 1e-5;
      else if (k < 13) {
      } else if (k < 15)
        t += 1e-5 * (2 + rng() % 30);
      else if (k < 16)
        t -= 3e-5;
      else if (k < 17)
        t += 1e-5 * 700;
      else if (k < 18)
        std::swap(t, older);
      else if (k < 19)
        t += 1e4 * (1 + rng() % 5);
      else
        t += 1e-9;
    }
    Put(r + 22, t);
    size_t o = 30;
    if (fmt >= 7) {
      uint16_t c[4];
      if (constant) {
        c[0] = 1000, c[1] = 2000, c[2] = 3000, c[3] = static_cast<uint16_t>(last_of_chunk ? 9 : 4);
      } else if (rng() % 3 == 0) {
        c[0] = c[1] = c[2] = static_cast<uint16_t>((i % 256) * 257);
        c[3] = static_cast<uint16_t>(rng());
      } else {
        for (auto& v : c) v = static_cast<uint16_t>(rng() % 4 == 0 ? rng() : (i * 97) % 65536);
      }
      std::memcpy(r + o, c, fmt == 8 ? 8 : 6);
      o += fmt == 8 ? 8 : 6;
    }
    for (int e = 0; e < extra; ++e)
      r[o + e] = static_cast<uint8_t>(constant ? (e == 0 && last_of_chunk ? 1 : 0)
                                               : (e == 0 ? i % 256 : rng()));
  }
  return out;
}

void ExpectRoundTrip14(int fmt, int extra, size_t n, uint32_t chunk, bool constant = false) {
  TempDir dir;
  uint16_t rl = 0;
  auto rec = MakeRecords14(fmt, extra, n, rl, static_cast<uint32_t>(fmt * 100 + extra + n),
                           constant, chunk);
  std::string path = dir.File("r14.laz");
  auto st = WriteLazFile(path, Info(fmt, rl), rec.data(), n, chunk);
  ASSERT_TRUE(st.ok()) << st.error().message;
  auto d = Decode(path);
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_TRUE(d->info.compressed);
  EXPECT_EQ(d->info.point_format, fmt);
  EXPECT_EQ(d->info.version_minor, 4);
  EXPECT_EQ(d->info.record_length, rl);
  ASSERT_EQ(d->info.points, n);
  EXPECT_NE(d->scan.format_version.find("compressor 3"), std::string::npos)
      << d->scan.format_version;
  ASSERT_EQ(d->bytes.size(), rec.size());
  for (size_t i = 0; i < n; ++i)
    ASSERT_EQ(0, std::memcmp(d->bytes.data() + i * rl, rec.data() + i * rl, rl))
        << "format " << fmt << " record " << i;
  EXPECT_TRUE(d->scan.warnings.empty());
  if (n > 1000) {
    EXPECT_LT(std::filesystem::file_size(path), rec.size());
  }
}

TEST(LazRoundTrip14, Format6) { ExpectRoundTrip14(6, 0, 5000, 50000); }
TEST(LazRoundTrip14, Format7SeveralChunks) { ExpectRoundTrip14(7, 0, 5000, 777); }
TEST(LazRoundTrip14, Format8ExtraBytes) { ExpectRoundTrip14(8, 3, 6001, 1000); }
TEST(LazRoundTrip14, Format6ExtraBytesOnePointChunks) { ExpectRoundTrip14(6, 2, 40, 1); }
TEST(LazRoundTrip14, SinglePointAndEmpty) {
  ExpectRoundTrip14(7, 0, 1, 50000);
  ExpectRoundTrip14(8, 0, 0, 50000);
}
// Fields that do not change within a chunk leave their layers empty; a field that changes only
// in a chunk's last record must still get its layer.
TEST(LazRoundTrip14, ConstantFieldsAndLateChanges) {
  ExpectRoundTrip14(8, 2, 3000, 1000, true);
  ExpectRoundTrip14(7, 1, 999, 1000, true);
}

TEST(LazRoundTrip14, ConstantChunkIsSmallerThanVaryingOne) {
  TempDir dir;
  uint16_t rl = 0;
  auto vary = MakeRecords14(8, 2, 3000, rl, 5, false, 1000);
  auto flat = MakeRecords14(8, 2, 3000, rl, 5, true, 1000);
  ASSERT_TRUE(WriteLazFile(dir.File("v.laz"), Info(8, rl), vary.data(), 3000, 1000).ok());
  ASSERT_TRUE(WriteLazFile(dir.File("f.laz"), Info(8, rl), flat.data(), 3000, 1000).ok());
  EXPECT_LT(2 * std::filesystem::file_size(dir.File("f.laz")),
            std::filesystem::file_size(dir.File("v.laz")));
}

// Variable chunks (as COPC writes them: one chunk per node) through LazRecordWriter::EndChunk.
TEST(LazRoundTrip14, VariableChunks) {
  TempDir dir;
  uint16_t rl = 0;
  const size_t n = 4000;
  auto rec = MakeRecords14(7, 0, n, rl, 99);
  const std::string path = dir.File("var.laz");
  const std::vector<size_t> sizes = {1, 1500, 2, 997, 1500};
  {
    auto sink = Sink::Create(path);
    ASSERT_TRUE(sink.ok());
    LazRecordWriter w(**sink, 7, rl, kLazVariableChunks);
    LazHeader f;
    f.point_format = 7;
    f.record_length = rl;
    f.points = n;
    auto off = WriteLazPreamble(**sink, w.vlr(), f.header_size());
    ASSERT_TRUE(off.ok());
    f.point_offset = *off;
    ASSERT_TRUE(w.Begin().ok());
    size_t at = 0;
    for (size_t s : sizes) {
      ASSERT_TRUE(w.Write(rec.data() + at * rl, s).ok());
      ASSERT_TRUE(w.EndChunk().ok());
      at += s;
    }
    ASSERT_TRUE(w.EndChunk().ok());  // empty: no chunk
    ASSERT_TRUE(w.Finish().ok());
    ASSERT_EQ(w.chunk_counts().size(), sizes.size());
    for (size_t k = 0; k < sizes.size(); ++k) EXPECT_EQ(w.chunk_counts()[k], sizes[k]);
    std::vector<uint8_t> h(f.header_size());
    FillLazHeader(h.data(), f);
    ASSERT_TRUE((*sink)->WriteAt(0, h.data(), h.size()).ok());
    ASSERT_TRUE((*sink)->Commit().ok());
  }
  for (int t : {1, 2}) {
    LazDecoder::SetThreads(t);
    auto d = Decode(path, 701);
    ASSERT_TRUE(d.ok()) << d.error().message;
    ASSERT_EQ(d->bytes.size(), rec.size());
    EXPECT_EQ(0, std::memcmp(d->bytes.data(), rec.data(), rec.size())) << t << " threads";
  }
  LazDecoder::SetThreads(0);
}

TEST(LazRoundTrip14, RefusesWaveformFormats) {
  for (int fmt : {4, 5, 9, 10}) EXPECT_FALSE(LazRecordWriter::Problem(fmt, 100).empty()) << fmt;
  EXPECT_FALSE(LazRecordWriter::Problem(7, 35).empty());
  EXPECT_TRUE(LazRecordWriter::Problem(8, 40).empty());
}

// ---- corrupted copies ------------------------------------------------------------------------

class LazDamage : public ::testing::Test {
 protected:
  void SetUp() override {
    rec_ = MakeRecords(3, 2, kPoints, rl_, 99);
    path_ = dir_.File("good.laz");
    ASSERT_TRUE(WriteLazFile(path_, Info(3, rl_), rec_.data(), kPoints, kChunk).ok());
    good_ = test::ReadBytes(path_);
    point_offset_ = LoadLE<uint32_t>(good_.data() + 96);
    table_ = static_cast<size_t>(LoadLE<int64_t>(good_.data() + point_offset_));
  }
  std::string Write(const std::string& bytes) {
    std::string p = dir_.File("bad" + std::to_string(n_++) + ".laz");
    test::WriteBytes(p, bytes);
    return p;
  }
  static constexpr size_t kPoints = 4000;
  static constexpr uint32_t kChunk = 1000;
  TempDir dir_;
  uint16_t rl_ = 0;
  std::vector<uint8_t> rec_;
  std::string path_, good_;
  size_t point_offset_ = 0, table_ = 0;
  int n_ = 0;
};

TEST_F(LazDamage, MissingChunkTableReadsSequentiallyWithAWarning) {
  std::string b = good_.substr(0, table_);  // cut the table off
  auto d = Decode(Write(b));
  ASSERT_TRUE(d.ok()) << d.error().message;
  ASSERT_EQ(d->scan.warnings.size(), 1u);
  EXPECT_NE(d->scan.warnings[0].find("sequentially"), std::string::npos) << d->scan.warnings[0];
  ASSERT_EQ(d->bytes.size(), rec_.size());
  EXPECT_EQ(0, std::memcmp(d->bytes.data(), rec_.data(), rec_.size()));
  // Offset -1 and no trailer: the same.
  std::string c = good_;
  int64_t minus1 = -1;
  std::memcpy(c.data() + point_offset_, &minus1, 8);
  c.resize(table_);
  d = Decode(Write(c));
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_EQ(d->scan.warnings.size(), 1u);
  EXPECT_EQ(0, std::memcmp(d->bytes.data(), rec_.data(), rec_.size()));
}

TEST_F(LazDamage, TruncatedTableWarnsAndStillDecodes) {
  std::string b = good_.substr(0, table_ + 9);  // header of the table and one byte
  auto d = Decode(Write(b));
  ASSERT_TRUE(d.ok()) << d.error().message;
  ASSERT_EQ(d->scan.warnings.size(), 1u);
  EXPECT_NE(d->scan.warnings[0].find("truncated"), std::string::npos) << d->scan.warnings[0];
  EXPECT_EQ(0, std::memcmp(d->bytes.data(), rec_.data(), rec_.size()));
}

TEST_F(LazDamage, TruncatedChunkNamesChunkAndPoint) {
  // Cut in the middle of the third chunk (no table left): sequential, then an error.
  for (size_t cut : {table_ - 1, table_ / 2, point_offset_ + 8 + 10}) {
    auto d = Decode(Write(good_.substr(0, cut)));
    ASSERT_FALSE(d.ok()) << cut;
    EXPECT_TRUE(ExpectError(d.error(), {"bad", ".laz", "chunk", "point"})) << cut;
  }
}

TEST_F(LazDamage, CorruptChunkTableIsAnError) {
  std::string b = good_;
  uint32_t chunks = 1000000;  // more chunks than points
  std::memcpy(b.data() + table_ + 4, &chunks, 4);
  auto d = Decode(Write(b));
  ASSERT_FALSE(d.ok());
  EXPECT_TRUE(ExpectError(d.error(), {"corrupt chunk table"}));
  b = good_;
  chunks = 3;  // 4000 points in chunks of 1000 need 4
  std::memcpy(b.data() + table_ + 4, &chunks, 4);
  d = Decode(Write(b));
  ASSERT_FALSE(d.ok());
  EXPECT_TRUE(ExpectError(d.error(), {"corrupt chunk table", "need 4"}));
  // Entries that point past the data.
  b = good_;
  for (size_t i = table_ + 8; i < b.size(); ++i) b[i] = static_cast<char>(0xFF);
  d = Decode(Write(b));
  ASSERT_FALSE(d.ok());
  EXPECT_TRUE(ExpectError(d.error(), {"chunk"}));
}

TEST_F(LazDamage, BadVlrAndHeader) {
  size_t vlr = 227 + 54;  // payload of the LASzip VLR
  auto expect_error = [&](std::string b, std::initializer_list<const char*> parts) {
    auto d = Decode(Write(b));
    ASSERT_FALSE(d.ok());
    EXPECT_TRUE(ExpectError(d.error(), parts));
  };
  std::string b = good_;
  b[vlr] = 9;  // compressor 9
  expect_error(b, {"compressor 9"});
  b = good_;
  b[vlr + 2] = 1;  // coder 1
  expect_error(b, {"coder 1"});
  b = good_;
  b[vlr + 34 + 2] = 21;         // POINT10 of 21 bytes
  b[vlr + 34 + 6 * 3 + 2] = 1;  // and one extra byte less: the sizes still add up
  expect_error(b, {"POINT10"});
  b = good_;
  b[vlr + 34 + 6 * 3 + 2] = 1;  // BYTE item of 1 byte: items no longer add up
  expect_error(b, {"add up"});
  b = good_;
  b[227 + 18] = 0;  // another record id: no LASzip VLR
  expect_error(b, {"no LASzip VLR"});
  b = good_;
  b[104] = static_cast<char>(0x80 | 7);  // format 7 with point-wise items
  b[105] = static_cast<char>(rl_ + 2);
  expect_error(b, {"LASzip VLR"});
}

TEST_F(LazDamage, FlippedBytesNeverCrash) {
  std::mt19937 rng(5);
  size_t data = point_offset_ + 8;
  for (int k = 0; k < 60; ++k) {
    std::string b = good_;
    for (int f = 0; f < 1 + k % 4; ++f)
      b[data + rng() % (b.size() - data)] ^= static_cast<char>(1 + rng() % 255);
    auto d = Decode(Write(b));
    if (!d.ok()) {
      EXPECT_TRUE(ExpectError(d.error(), {".laz"}));
    } else {
      EXPECT_EQ(d->bytes.size(), rec_.size());  // decoded garbage, but never a partial result
    }
  }
}

// Parallel chunk decoding (LazDecoder::SetThreads): the same records as one thread, and for
// damaged files the same result, the same error message or the same records.
TEST(LazThreads, OneTwoAndThreeThreadsDecodeTheSameRecords) {
  TempDir dir;
  for (int fmt : {1, 3}) {
    uint16_t rl = 0;
    const size_t n = 9001;
    auto rec = MakeRecords(fmt, fmt == 3 ? 3 : 0, n, rl, 17u + static_cast<uint32_t>(fmt));
    const std::string path = dir.File(fmt == 1 ? "t1.laz" : "t3.laz");
    ASSERT_TRUE(WriteLazFile(path, Info(fmt, rl), rec.data(), n, 1000).ok());
    for (int t : {1, 2, 3}) {
      LazDecoder::SetThreads(t);
      for (size_t step : {size_t{1}, size_t{999}, size_t{4096}, n}) {
        auto d = Decode(path, step);
        ASSERT_TRUE(d.ok()) << d.error().message;
        ASSERT_EQ(d->bytes.size(), rec.size());
        EXPECT_EQ(0, std::memcmp(d->bytes.data(), rec.data(), rec.size()))
            << "format " << fmt << ", " << t << " threads, step " << step;
      }
    }
  }
  LazDecoder::SetThreads(0);
}

TEST_F(LazDamage, ThreadsGiveTheSameResultForDamagedFiles) {
  std::mt19937 rng(11);
  const size_t data = point_offset_ + 8;
  std::vector<std::string> files;
  for (int k = 0; k < 40; ++k) {
    std::string b = good_;
    // Damage the compressed chunks only, so that the chunk table stays known (parallel path).
    for (int f = 0; f < 1 + k % 3; ++f)
      b[data + rng() % (table_ - data)] ^= static_cast<char>(1 + rng() % 255);
    files.push_back(Write(b));
  }
  int errors = 0;
  for (const auto& f : files) {
    LazDecoder::SetThreads(1);
    auto one = Decode(f);
    LazDecoder::SetThreads(2);
    auto two = Decode(f);
    ASSERT_EQ(one.ok(), two.ok()) << f << ": "
                                  << (one.ok() ? two.error().message : one.error().message);
    if (!one.ok()) {
      ++errors;
      EXPECT_EQ(one.error().message, two.error().message);
    } else {
      EXPECT_EQ(one->bytes, two->bytes) << f;
    }
  }
  LazDecoder::SetThreads(0);
  std::printf("%d of %zu damaged files are errors\n", errors, files.size());
}

}  // namespace
}  // namespace pw::io
