// Helpers for the octree tests: temporary directories, generated points, model contents.
#pragma once

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/crc32c.h"
#include "io/point_chunk.h"
#include "octree/builder.h"
#include "octree/format.h"
#include "octree/model.h"
#include "octree/store.h"

namespace pw::octree::test {

class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = (std::filesystem::temp_directory_path() /
             ("pw-octree-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++)))
                .string();
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// n points uniform in [lo, hi)^3 with intensity, on a 1 mm grid offset by 0.2 mm (so that
// quantisation never sits on a rounding tie and models on different origins agree).
inline io::PointChunk RandomPoints(size_t n, double lo, double hi, uint32_t seed,
                                   core::Vec3d offset = {}) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> d(lo, hi);
  io::PointChunk c;
  c.attributes = io::kIntensity;
  for (size_t i = 0; i < n; ++i) {
    auto snap = [](double v) { return std::floor(v * 1000.0) / 1000.0 + 0.0002; };
    c.position.push_back(
        {snap(d(rng)) + offset.x, snap(d(rng)) + offset.y, snap(d(rng)) + offset.z});
    c.intensity.push_back(float(i % 1000) / 1000.f);
  }
  return c;
}

inline io::PointChunk Concat(const io::PointChunk& a, const io::PointChunk& b) {
  io::PointChunk c;
  c.attributes = a.attributes | b.attributes;
  for (size_t i = 0; i < a.size(); ++i) c.append_from(a, i);
  for (size_t i = 0; i < b.size(); ++i) c.append_from(b, i);
  return c;
}

inline BuildOptions SmallOptions(uint32_t capacity) {
  BuildOptions o;
  o.capacity = capacity;
  o.threads = 2;
  o.memory = 64ull << 20;
  return o;
}

// Every point of a model as integer millimetres (world), with its intensity, sorted.
using PointKey = std::array<int64_t, 4>;
inline std::vector<PointKey> Contents(const Model& m) {
  std::vector<PointKey> out;
  for (size_t i = 0; i < m.nodes().size(); ++i) {
    auto c = m.ReadNodeExact(i);
    EXPECT_TRUE(c.ok()) << (c.ok() ? "" : c.error().message);
    if (!c.ok()) continue;
    for (size_t k = 0; k < c->size(); ++k) {
      const auto& p = c->position[k];
      int64_t inten = c->has(io::kIntensity) ? std::llround(c->intensity[k] * 1000) : 0;
      out.push_back({std::llround(p.x * 1000 - 0.2), std::llround(p.y * 1000 - 0.2),
                     std::llround(p.z * 1000 - 0.2), inten});
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

inline std::vector<PointKey> Contents(const io::PointChunk& c) {
  std::vector<PointKey> out;
  for (size_t k = 0; k < c.size(); ++k) {
    const auto& p = c.position[k];
    int64_t inten = c.has(io::kIntensity) ? std::llround(c.intensity[k] * 1000) : 0;
    out.push_back({std::llround(p.x * 1000 - 0.2), std::llround(p.y * 1000 - 0.2),
                   std::llround(p.z * 1000 - 0.2), inten});
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Per node of a model: the points of scan `scan` and all points, in the node itself and in its
// subtree (for the fairness of coarse levels: a node's own share should be its subtree's).
struct ScanShare {
  uint64_t own = 0, own_total = 0, sub = 0, sub_total = 0;
  double OwnFraction() const { return own_total ? double(own) / double(own_total) : 0.0; }
  double SubFraction() const { return sub_total ? double(sub) / double(sub_total) : 0.0; }
};
inline std::vector<ScanShare> ScanShares(const Model& m, uint16_t scan) {
  std::vector<ScanShare> s(m.nodes().size());
  for (size_t i = 0; i < m.nodes().size(); ++i) {
    auto c = m.ReadNodeExact(i);
    EXPECT_TRUE(c.ok()) << (c.ok() ? "" : c.error().message);
    if (!c.ok()) continue;
    s[i].own_total = c->size();
    for (size_t k = 0; k < c->size(); ++k) s[i].own += c->scan[k] == scan;
  }
  // Parents come before children in file order (level first).
  for (size_t i = m.nodes().size(); i-- > 0;) {
    s[i].sub += s[i].own;
    s[i].sub_total += s[i].own_total;
    const int32_t p = m.nodes()[i].parent;
    if (p >= 0) {
      s[size_t(p)].sub += s[i].sub;
      s[size_t(p)].sub_total += s[i].sub_total;
    }
  }
  return s;
}

inline Model OpenOrDie(const std::string& dir) {
  auto m = Model::Open(dir);
  if (!m.ok()) ADD_FAILURE() << m.error().message;
  return std::move(m).value();
}

// Rewrites a model's committed generation as an older format version (1 or 2), as the writers
// of that version stored it: the hierarchy without block checksums, and for version 1 no
// intensity fields in model.json. Fails the test on any error.
inline void RewriteAsVersion(const std::string& dir, int version) {
  auto text = ReadWholeFile(dir + "/model.json");
  ASSERT_TRUE(text.ok());
  auto meta = ParseMetadata(*text, "m");
  ASSERT_TRUE(meta.ok()) << meta.error().message;
  Metadata m = *meta;
  auto hb = ReadWholeFile(dir + "/" + m.hierarchy_file);
  ASSERT_TRUE(hb.ok());
  auto nodes = ParseHierarchy(reinterpret_cast<const uint8_t*>(hb->data()), hb->size(), "h");
  ASSERT_TRUE(nodes.ok()) << nodes.error().message;
  std::vector<uint8_t> h = EncodeHierarchy(*nodes, m.generation, version);
  ASSERT_TRUE(WriteFileDurable(dir + "/" + m.hierarchy_file, h.data(), h.size()).ok());
  m.hierarchy_crc = core::Crc32c(h.data(), h.size());
  m.hierarchy_bytes = h.size();
  m.version = version;
  if (version < 2) {
    m.has_intensity_range = false;
    m.intensity_histogram.clear();
  }
  std::string out = EncodeMetadata(m);
  ASSERT_TRUE(WriteFileDurable(dir + "/model.json", out.data(), out.size()).ok());
}

}  // namespace pw::octree::test
