// LAZ decoding on the real files of ../shared/data/laz (skipped when the folder is absent): the
// decoded point records against their uncompressed twins.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "io/laz.h"
#include "io/reader.h"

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

}  // namespace
}  // namespace pw::io
