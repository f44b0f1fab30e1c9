// Format dispatch: magic first, extension second; unknown formats; writer extensions.
#include <gtest/gtest.h>

#include <filesystem>

#include "io/source.h"
#include "io_test_util.h"

namespace pw::io {
namespace {

using test::ExpectError;
using test::TempDir;

TEST(Open, MagicBeatsExtension) {
  TempDir dir;
  // A PLY file named .las, a PCD named .txt, an rtpi named .bin.
  WriterOptions o;
  o.attributes = kIntensity;
  std::string ply = dir.File("real.ply");
  auto w = CreatePointWriter(ply, o);
  ASSERT_TRUE(w.ok());
  ASSERT_TRUE((*w)->Write(test::SampleCloud(5, kIntensity)).ok());
  ASSERT_TRUE((*w)->Close().ok());
  std::filesystem::copy_file(ply, dir.File("fake.las"));
  auto r = OpenPointReader(dir.File("fake.las"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)->info().format, "ply");

  test::WriteBytes(dir.File("cloud.txt"),
                   "# .PCD v0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
                   "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  r = OpenPointReader(dir.File("cloud.txt"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)->info().format, "pcd");

  RtpiScan s;
  s.strips.resize(1);
  s.strips[0].samples.push_back({1, 0, 0, 0.5f});
  ASSERT_TRUE(WriteRtpi(dir.File("scan.bin"), s).ok());
  r = OpenPointReader(dir.File("scan.bin"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)->info().format, "rtpi");
}

TEST(Open, ExtensionFallbackAndErrors) {
  TempDir dir;
  test::WriteBytes(dir.File("a.XYZ"), "1 2 3\n");
  auto r = OpenPointReader(dir.File("a.XYZ"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)->info().format, "xyz");
  test::WriteBytes(dir.File("a.dat"), "1 2 3\n");
  r = OpenPointReader(dir.File("a.dat"));
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(ExpectError(r.error(), {"a.dat", "unknown point format"}));
  r = OpenPointReader(dir.File("missing.ply"));
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(ExpectError(r.error(), {"missing.ply", "cannot open"}));
  test::WriteBytes(dir.File("wrong.ply"), "PLY\nformat ascii 1.0\n");
  r = OpenPointReader(dir.File("wrong.ply"));
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(ExpectError(r.error(), {"wrong.ply", "offset 0", "not a PLY file"}));
  auto w = CreatePointWriter(dir.File("x.obj"), {});
  ASSERT_FALSE(w.ok());
  EXPECT_TRUE(ExpectError(w.error(), {"x.obj", "unknown output format"}));
  w = CreatePointWriter(dir.File("no/such/dir/x.ply"), {});
  ASSERT_FALSE(w.ok());
  EXPECT_TRUE(ExpectError(w.error(), {"x.ply.tmp", "cannot create"}));
}

TEST(Open, EveryWriterExtensionReadsBack) {
  TempDir dir;
  WriterOptions o;
  o.attributes = kIntensity | kColor;
  PointChunk cloud = test::SampleCloud(50, o.attributes);
  for (const char* ext : {"ply", "las", "xyz", "e57"}) {
    std::string path = dir.File(std::string("cloud.") + ext);
    auto w = CreatePointWriter(path, o);
    ASSERT_TRUE(w.ok()) << ext << ": " << w.error().message;
    ASSERT_TRUE((*w)->Write(cloud).ok()) << ext;
    ASSERT_TRUE((*w)->Close().ok()) << ext;
    auto back = ReadAll(path);
    ASSERT_TRUE(back.ok()) << ext << ": " << back.error().message;
    ASSERT_EQ(back->size(), cloud.size()) << ext;
    for (size_t i = 0; i < cloud.size(); ++i)
      EXPECT_NEAR(core::Norm(back->position[i] - cloud.position[i]), 0, 1e-3)
          << ext << " point " << i;
  }
}

TEST(Open, ReadAllMatchesChunkedReading) {
  TempDir dir;
  std::string path = dir.File("c.ply");
  uint32_t attrs = kColor | kNormal;
  WriterOptions o;
  o.attributes = attrs;
  auto w = CreatePointWriter(path, o);
  ASSERT_TRUE(w.ok());
  PointChunk src = test::SampleCloud(3000, attrs);
  ASSERT_TRUE((*w)->Write(src).ok());
  ASSERT_TRUE((*w)->Close().ok());
  auto all = ReadAll(path);
  ASSERT_TRUE(all.ok());
  test::ExpectSame(src, *all);
  auto chunked = test::ReadChunked(path, 1);
  ASSERT_TRUE(chunked.ok());
  test::ExpectSame(src, *chunked);
}

}  // namespace
}  // namespace pw::io

namespace pw::io {
namespace {

TEST(Source, LinesSkipsAndTruncation) {
  const std::string text = "one\r\ntwo\n\nlast";
  auto s = Source::OpenMemory(text.data(), text.size(), "mem");
  std::string line;
  std::vector<std::string> got;
  while (true) {
    auto r = s->ReadLine(line);
    ASSERT_TRUE(r.ok());
    if (!*r) break;
    got.push_back(line);
  }
  EXPECT_EQ(got, (std::vector<std::string>{"one", "two", "", "last"}));
  auto b = Source::OpenMemory(text.data(), text.size(), "mem");
  ASSERT_TRUE(b->Skip(5, "x").ok());
  EXPECT_EQ(b->tell(), 5u);
  char buf[32];
  auto st = b->ReadExact(buf, 20, "record");
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().message, "mem: offset 5: truncated record (needs 20 bytes, 9 left)");
  auto c = Source::OpenMemory(text.data(), text.size(), "mem");
  EXPECT_FALSE(c->Skip(100, "x").ok());
  auto d = Source::OpenMemory(text.data(), text.size(), "mem");
  EXPECT_FALSE(d->ReadLine(line, 2).ok());  // longer than the limit
}

TEST(Source, FileSourceCrossesBufferBoundaries) {
  test::TempDir dir;
  std::string path = dir.File("big.bin");
  std::string data;
  for (int i = 0; i < 3 << 20; ++i) data += static_cast<char>(i * 7);
  test::WriteBytes(path, data);
  auto s = Source::OpenFile(path);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ((*s)->size(), data.size());
  std::string part(1000, '\0');
  ASSERT_TRUE((*s)->Skip((1 << 20) - 10, "x").ok());
  ASSERT_TRUE((*s)->ReadExact(part.data(), part.size(), "x").ok());
  EXPECT_EQ(part, data.substr((1 << 20) - 10, 1000));
  ASSERT_TRUE((*s)->Skip(1 << 20, "x").ok());  // seek past the buffer
  ASSERT_TRUE((*s)->ReadExact(part.data(), part.size(), "x").ok());
  EXPECT_EQ(part, data.substr((2 << 20) - 10 + 1000, 1000));
}

}  // namespace
}  // namespace pw::io
