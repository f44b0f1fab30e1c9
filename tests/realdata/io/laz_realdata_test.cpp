// LAZ decoding on the real files of ../shared/data/laz (skipped when the folder is absent): the
// decoded point records against their uncompressed twins.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "io/laz.h"
#include "io/reader.h"
#include "io/writer.h"

namespace pw::io {
namespace {

std::string Need(const std::string& rel) {
  std::string p = std::string(PW_SOURCE_DIR) + "/../shared/data/" + rel;
  return std::filesystem::exists(p) ? p : "";
}

#define NEED(var, rel)         \
  std::string var = Need(rel); \
  if (var.empty()) GTEST_SKIP() << "../shared/data/" << rel << " is absent";

struct Records {
  LasRecordInfo info;
  ScanInfo scan;
  std::vector<uint8_t> bytes;
};

core::Result<Records> ReadRecords(const std::string& path, size_t step = 4096) {
  PW_TRY_ASSIGN(auto src, Source::OpenFile(path));
  PW_TRY_ASSIGN(auto r, OpenLasRecordReader(std::move(src)));
  Records out;
  out.info = r->record_info();
  out.scan = r->info();
  size_t rl = out.info.record_length;
  std::vector<uint8_t> buf(step * rl);
  while (true) {
    PW_TRY_ASSIGN(size_t n, r->ReadRecords(buf.data(), step));
    if (n == 0) break;
    out.bytes.insert(out.bytes.end(), buf.begin(), buf.begin() + n * rl);
  }
  return out;
}

// Index of the first differing record (or -1).
long FirstDiff(const Records& a, const Records& b) {
  size_t rl = a.info.record_length;
  size_t n = std::min(a.bytes.size(), b.bytes.size()) / rl;
  for (size_t i = 0; i < n; ++i)
    if (std::memcmp(a.bytes.data() + i * rl, b.bytes.data() + i * rl, rl) != 0)
      return static_cast<long>(i);
  return a.bytes.size() == b.bytes.size() ? -1 : static_cast<long>(n);
}

void ExpectSameRecords(const std::string& laz, const std::string& las) {
  auto a = ReadRecords(laz);
  ASSERT_TRUE(a.ok()) << a.error().message;
  auto b = ReadRecords(las);
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_TRUE(a->info.compressed);
  EXPECT_FALSE(b->info.compressed);
  ASSERT_EQ(a->info.point_format, b->info.point_format);
  ASSERT_EQ(a->info.record_length, b->info.record_length);
  ASSERT_EQ(a->info.points, b->info.points);
  ASSERT_EQ(a->bytes.size(), b->bytes.size());
  long d = FirstDiff(*a, *b);
  EXPECT_EQ(d, -1) << laz << ": first differing record " << d;
  EXPECT_TRUE(a->scan.warnings.empty());
}

TEST(LazRealData, SimpleCompressor2) {
  NEED(laz, "laz/simple.laz");
  NEED(las, "laz/simple.las");
  ExpectSameRecords(laz, las);
}

TEST(LazRealData, LaszipGenerated) {
  NEED(laz, "laz/laszip-generated.laz");
  NEED(las, "laz/simple.las");
  ExpectSameRecords(laz, las);
}

TEST(LazRealData, LiblasGenerated) {
  NEED(laz, "laz/liblas-generated.laz");
  NEED(las, "laz/simple.las");
  ExpectSameRecords(laz, las);
}

TEST(LazRealData, AutzenTrim) {
  NEED(laz, "laz/autzen_trim.laz");
  NEED(las, "autzen-las/autzen_trim.las");
  ExpectSameRecords(laz, las);
}

TEST(LazRealData, Compressor1) {
  NEED(laz, "laz/simple-laszip-compressor-version-1.2r0.laz");
  NEED(las, "laz/simple.las");
  ExpectSameRecords(laz, las);
}

// Our encoder on our decoder's output: re-encoding the real records and decoding them again
// gives the uncompressed twin's records.
void ExpectReencodeSame(const std::string& laz, const std::string& las, uint32_t chunk) {
  auto a = ReadRecords(laz);
  ASSERT_TRUE(a.ok()) << a.error().message;
  auto b = ReadRecords(las);
  ASSERT_TRUE(b.ok()) << b.error().message;
  std::string out = std::filesystem::temp_directory_path() /
                    ("pw_laz_reencode_" + std::to_string(::getpid()) + ".laz");
  auto st = WriteLazFile(out, a->info, a->bytes.data(), a->info.points, chunk);
  ASSERT_TRUE(st.ok()) << st.error().message;
  auto c = ReadRecords(out);
  std::filesystem::remove(out);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->bytes.size(), b->bytes.size());
  EXPECT_EQ(FirstDiff(*c, *b), -1);
}

TEST(LazRealData, ReencodeSimple) {
  NEED(laz, "laz/simple.laz");
  NEED(las, "laz/simple.las");
  ExpectReencodeSame(laz, las, 100);
}

TEST(LazRealData, ReencodeAutzenTrim) {
  NEED(laz, "laz/autzen_trim.laz");
  NEED(las, "autzen-las/autzen_trim.las");
  ExpectReencodeSame(laz, las, 50000);
}

// Scaled x, y, z of every record, sorted (the multiset of positions).
std::vector<std::array<double, 3>> SortedXyz(const Records& r) {
  std::vector<std::array<double, 3>> out;
  size_t rl = r.info.record_length;
  for (size_t i = 0; i < r.bytes.size() / rl; ++i) {
    std::array<double, 3> p;
    for (int a = 0; a < 3; ++a)
      p[a] = LoadLE<int32_t>(r.bytes.data() + i * rl + 4 * a) * r.info.scale[a] + r.info.offset[a];
    out.push_back(p);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// The decoded positions lie in the header's bounds, which they touch on every side.
void ExpectHeaderBounds(const Records& r) {
  auto xyz = SortedXyz(r);
  ASSERT_FALSE(xyz.empty());
  core::Box3d b;
  for (const auto& p : xyz) b.extend({p[0], p[1], p[2]});
  for (int a = 0; a < 3; ++a) {
    double tol = r.info.scale[a];
    EXPECT_NEAR(b.min[a], r.scan.declared_bounds.min[a], tol) << "axis " << a;
    EXPECT_NEAR(b.max[a], r.scan.declared_bounds.max[a], tol) << "axis " << a;
  }
}

TEST(LazRealData, CopcLayeredVariableChunks) {
  NEED(laz, "laz/1.2-with-color.copc.laz");
  NEED(las, "autzen-las/1.2-with-color.las");
  auto a = ReadRecords(laz);
  ASSERT_TRUE(a.ok()) << a.error().message;
  auto b = ReadRecords(las);
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_EQ(a->info.point_format, 7);
  EXPECT_EQ(a->info.points, 1065u);
  ASSERT_EQ(a->bytes.size(), 1065u * 36);
  ExpectHeaderBounds(*a);
  auto pa = SortedXyz(*a), pb = SortedXyz(*b);
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i)
    for (int k = 0; k < 3; ++k) ASSERT_NEAR(pa[i][k], pb[i][k], 1e-9) << i;
  // The colours, as a multiset, are the twin's too (format 7 at 30, format 3 at 28).
  std::vector<std::array<uint16_t, 3>> ca, cb;
  for (size_t i = 0; i < 1065; ++i) {
    std::array<uint16_t, 3> x, y;
    std::memcpy(x.data(), a->bytes.data() + i * 36 + 30, 6);
    std::memcpy(y.data(), b->bytes.data() + i * b->info.record_length + 28, 6);
    ca.push_back(x);
    cb.push_back(y);
  }
  std::sort(ca.begin(), ca.end());
  std::sort(cb.begin(), cb.end());
  EXPECT_EQ(ca, cb);
}

// Chunks decoded on 1, 2 and 3 threads give the same records (compressor 2 and 3 files with a
// chunk table), read in steps that do not line up with the chunks.
TEST(LazRealData, ThreadsDecodeTheSameRecords) {
  NEED(autzen, "laz/autzen_trim.laz");
  NEED(extra, "laz/las_with_several_extra_byte_bloc.laz");
  NEED(copc, "laz/1.2-with-color.copc.laz");
  for (const std::string& f : {autzen, extra, copc}) {
    LazDecoder::SetThreads(1);
    auto one = ReadRecords(f, 7777);
    ASSERT_TRUE(one.ok()) << one.error().message;
    for (int t : {2, 3}) {
      LazDecoder::SetThreads(t);
      auto many = ReadRecords(f, 1000 + 333 * t);
      ASSERT_TRUE(many.ok()) << many.error().message;
      EXPECT_EQ(FirstDiff(*one, *many), -1) << f << " on " << t << " threads";
    }
  }
  LazDecoder::SetThreads(0);
}

// Extra-bytes descriptors (LAS 1.4 VLR "LASF_Spec"/4): type and, when given, min/max.
struct ExtraDim {
  int type = 0, size = 0;
  bool has_min = false, has_max = false;
  double min = 0, max = 0;
};

std::vector<ExtraDim> ExtraDims(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::string d((std::istreambuf_iterator<char>(f)), {});
  const auto* u = reinterpret_cast<const uint8_t*>(d.data());
  std::vector<ExtraDim> dims;
  uint16_t hs = LoadLE<uint16_t>(u + 94);
  uint32_t nv = LoadLE<uint32_t>(u + 100);
  size_t p = hs;
  static const int kSize[11] = {0, 1, 1, 2, 2, 4, 4, 8, 8, 4, 8};
  for (uint32_t i = 0; i < nv && p + 54 <= d.size(); ++i) {
    uint16_t id = LoadLE<uint16_t>(u + p + 18), len = LoadLE<uint16_t>(u + p + 20);
    if (id == 4 && d.compare(p + 2, 9, "LASF_Spec") == 0) {
      for (size_t q = p + 54; q + 192 <= p + 54 + len; q += 192) {
        ExtraDim e;
        e.type = u[q + 2];
        int options = u[q + 3];
        e.size = e.type == 0 ? options : (e.type <= 10 ? kSize[e.type] : -1);
        e.has_min = options & 2;
        e.has_max = options & 4;
        bool fp = e.type == 9 || e.type == 10;
        bool sgn = e.type == 2 || e.type == 4 || e.type == 6 || e.type == 8;
        auto val = [&](size_t o) {
          if (fp) return LoadLE<double>(u + o);
          if (sgn) return static_cast<double>(LoadLE<int64_t>(u + o));
          return static_cast<double>(LoadLE<uint64_t>(u + o));
        };
        e.min = val(q + 64);
        e.max = val(q + 88);
        dims.push_back(e);
      }
    }
    p += 54 + len;
  }
  return dims;
}

// Compressor 3: the LAS 1.4 records (formats 6, 7, 8 with extra bytes; from LAS and from LAZ)
// written by CopyLasToLaz and decoded again are the source's records, byte for byte; fixed and
// variable chunks through WriteLazFile too.
void ExpectCopySame(const std::string& in, int fmt) {
  auto a = ReadRecords(in);
  ASSERT_TRUE(a.ok()) << a.error().message;
  ASSERT_EQ(a->info.point_format, fmt);
  std::string out = std::filesystem::temp_directory_path() /
                    ("pw_laz_copy_" + std::to_string(::getpid()) + ".laz");
  auto sum = CopyLasToLaz(in, out);
  ASSERT_TRUE(sum.ok()) << sum.error().message;
  EXPECT_EQ(sum->compressor, 3);
  EXPECT_EQ(sum->points, a->info.points);
  auto c = ReadRecords(out);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_NE(c->scan.format_version.find("compressor 3"), std::string::npos);
  EXPECT_EQ(c->info.version_minor, 4);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(c->info.scale[k], a->info.scale[k]);
    EXPECT_EQ(c->info.offset[k], a->info.offset[k]);
  }
  ASSERT_EQ(c->bytes.size(), a->bytes.size());
  EXPECT_EQ(FirstDiff(*c, *a), -1) << in;
  if (fmt == 8) {
    EXPECT_EQ(ExtraDims(out).size(), ExtraDims(in).size());
  }
  // Compressed: under half the uncompressed records (under their size for the small file).
  EXPECT_LT(std::filesystem::file_size(out), a->bytes.size() / (a->info.points > 10000 ? 2 : 1));
  std::filesystem::remove(out);
  auto st = WriteLazFile(out, a->info, a->bytes.data(), a->info.points, 1000);
  ASSERT_TRUE(st.ok()) << st.error().message;
  c = ReadRecords(out);
  std::filesystem::remove(out);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(FirstDiff(*c, *a), -1) << in << " in chunks of 1000";
}

TEST(LazRealData, Compressor3Format6FromLas) {
  NEED(las, "laz/test1_4.las");
  ExpectCopySame(las, 6);
}
TEST(LazRealData, Compressor3Format7FromLas) {
  NEED(las, "laz/autzen_trim_7.las");
  ExpectCopySame(las, 7);
}
TEST(LazRealData, Compressor3Format7FromCopc) {
  NEED(laz, "laz/1.2-with-color.copc.laz");
  ExpectCopySame(laz, 7);
}
TEST(LazRealData, Compressor3Format8ExtraBytes) {
  NEED(laz, "laz/las_with_several_extra_byte_bloc.laz");
  ExpectCopySame(laz, 8);
}

TEST(LazRealData, Format8ExtraBytes) {
  NEED(laz, "laz/las_with_several_extra_byte_bloc.laz");
  auto a = ReadRecords(laz, 50000);
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(a->info.point_format, 8);
  EXPECT_EQ(a->info.points, 697721u);
  size_t rl = a->info.record_length;
  ASSERT_EQ(a->bytes.size(), 697721u * rl);
  ExpectHeaderBounds(*a);
  auto dims = ExtraDims(laz);
  ASSERT_FALSE(dims.empty());
  int sum = 0;
  for (const auto& d : dims) sum += d.size;
  EXPECT_EQ(static_cast<size_t>(sum), rl - 38);  // format 8 is 38 bytes, the rest are extra
  // Every decoded extra-byte value lies within its descriptor's min/max when it has them, and
  // the values vary (they are decoded, not a repeated first record).
  size_t off = 38;
  for (const auto& d : dims) {
    ASSERT_TRUE(d.size == 1 || d.size == 2) << "test knows 1- and 2-byte dimensions";
    bool sgn = d.type == 2 || d.type == 4;
    double lo = 1e300, hi = -1e300;
    for (size_t i = 0; i < a->info.points; ++i) {
      const uint8_t* p = a->bytes.data() + i * rl + off;
      double v = d.size == 1 ? (sgn ? static_cast<int8_t>(*p) : *p)
                             : (sgn ? LoadLE<int16_t>(p) : LoadLE<uint16_t>(p));
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    if (d.has_min) {
      EXPECT_GE(lo, d.min);
    }
    if (d.has_max) {
      EXPECT_LE(hi, d.max);
    }
    EXPECT_LT(lo, hi);
    off += static_cast<size_t>(d.size);
  }
}

}  // namespace
}  // namespace pw::io
