// Helpers shared by the io unit tests: a per-test temporary directory and byte builders.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "io/reader.h"
#include "io/rtpi.h"
#include "io/writer.h"

namespace pw::io::test {

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info ? info->test_suite_name() : "io") + "_" +
                       (info ? info->name() : "x") + "_" + std::to_string(::getpid());
    for (char& c : name)
      if (c == '/') c = '_';
    path_ = std::filesystem::temp_directory_path() / ("pw_io_" + name);
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

inline std::string ReadBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

// Appends a value's bytes, little or big endian.
template <class T>
void Put(std::string& s, T v, bool big = false) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big) std::reverse(b, b + sizeof(T));
  s.append(b, sizeof(T));
}

// Reads everything through the streaming interface in small chunks (exercises chunking).
inline core::Result<PointChunk> ReadChunked(const std::string& path, size_t chunk,
                                            uint64_t* skipped = nullptr) {
  PW_TRY_ASSIGN(auto r, OpenPointReader(path));
  PointChunk all, part;
  all.attributes = r->info().attributes;
  while (true) {
    PW_TRY_ASSIGN(size_t n, r->Read(part, chunk));
    if (n == 0) break;
    if (part.size() != n || part.attributes != r->info().attributes)
      return core::Fail("chunk size/attributes mismatch");
    for (size_t i = 0; i < n; ++i) all.append_from(part, i);
  }
  if (skipped) *skipped = r->skipped();
  return all;
}

// A small cloud with every attribute set to distinct values.
inline PointChunk SampleCloud(size_t n, uint32_t attrs) {
  PointChunk c;
  c.attributes = attrs;
  for (size_t i = 0; i < n; ++i) {
    double t = static_cast<double>(i);
    c.position.push_back({500000.123456 + t * 0.37, 5000000.654321 - t * 1.25, 12.5 + t * 0.001});
    if (attrs & kIntensity) c.intensity.push_back(static_cast<float>(i % 101) / 100.f);
    if (attrs & kColor)
      c.color.push_back({static_cast<uint16_t>(i * 257 % 65536),
                         static_cast<uint16_t>((i * 31 + 7) % 65536),
                         static_cast<uint16_t>(65535 - i % 65536)});
    if (attrs & kNormal) c.normal.push_back({0.f, 0.6f, static_cast<float>(i % 2 ? 0.8 : -0.8)});
    if (attrs & kRowCol) {
      c.row.push_back(static_cast<int32_t>(i % 7));
      c.col.push_back(static_cast<int32_t>(i / 7));
    }
    if (attrs & kScanIndex) c.scan.push_back(static_cast<uint16_t>(i % 3));
  }
  return c;
}

// Every point and every attribute equal (bit for bit).
inline void ExpectSame(const PointChunk& a, const PointChunk& b) {
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.attributes, b.attributes);
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.position[i], b.position[i]) << i;
    if (a.has(kIntensity)) {
      ASSERT_EQ(a.intensity[i], b.intensity[i]) << i;
    }
    if (a.has(kColor)) {
      ASSERT_EQ(a.color[i], b.color[i]) << i;
    }
    if (a.has(kNormal)) {
      ASSERT_EQ(a.normal[i], b.normal[i]) << i;
    }
    if (a.has(kRowCol)) {
      ASSERT_EQ(a.row[i], b.row[i]) << i;
      ASSERT_EQ(a.col[i], b.col[i]) << i;
    }
    if (a.has(kScanIndex)) {
      ASSERT_EQ(a.scan[i], b.scan[i]) << i;
    }
  }
}

inline ::testing::AssertionResult ExpectError(const core::Error& e,
                                              std::initializer_list<const char*> parts) {
  for (const char* p : parts)
    if (e.message.find(p) == std::string::npos)
      return ::testing::AssertionFailure()
             << "message \"" << e.message << "\" lacks \"" << p << "\"";
  if (e.message.find('\n') != std::string::npos)
    return ::testing::AssertionFailure() << "message has several lines: " << e.message;
  return ::testing::AssertionSuccess();
}

}  // namespace pw::io::test
