// COPC 1.0 (Cloud Optimized Point Cloud) files: a LAZ file (LAS 1.4, point format 6/7/8,
// compressor 3 with one variable-size chunk per octree node), the COPC info VLR and the hierarchy
// EVLR that maps voxel keys to the chunks (docs/formats/copc.md).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/result.h"

namespace pw::io {

class Source;

inline constexpr size_t kCopcInfoBytes = 160;
inline constexpr size_t kCopcEntryBytes = 32;

// A voxel key: level d, and the cell (x, y, z) in [0, 2^d) of the cube halved d times.
struct CopcKey {
  int32_t level = 0, x = 0, y = 0, z = 0;
  bool operator==(const CopcKey&) const = default;
};

// One hierarchy entry: point_count -1 means a child hierarchy page (offset, bytes of the page).
struct CopcEntry {
  CopcKey key;
  uint64_t offset = 0;
  int32_t bytes = 0;
  int32_t point_count = 0;
};

struct CopcInfo {
  double center[3] = {0, 0, 0};
  double halfsize = 0;
  double spacing = 0;
  uint64_t root_hier_offset = 0, root_hier_size = 0;
  double gpstime_min = 0, gpstime_max = 0;
};

std::vector<uint8_t> EncodeCopcInfo(const CopcInfo& info);
core::Result<CopcInfo> ParseCopcInfo(const uint8_t* data, size_t size, const std::string& where);
std::vector<uint8_t> EncodeCopcPage(const std::vector<CopcEntry>& entries);
core::Result<std::vector<CopcEntry>> ParseCopcPage(const uint8_t* data, size_t size,
                                                   const std::string& where);

struct CopcParams {
  int point_format = 6;  // 6, 7 or 8
  uint16_t record_length = 30;
  double scale[3] = {1e-4, 1e-4, 1e-4}, offset[3] = {0, 0, 0};
  double center[3] = {0, 0, 0};  // the root cube
  double halfsize = 0;
  double spacing = 0;  // of the root node
};

struct CopcSummary {
  uint64_t points = 0, nodes = 0, bytes = 0;
  uint64_t hierarchy_offset = 0, hierarchy_bytes = 0;
  int depth = 0;
};

// Writes a COPC file under a temporary name, renamed into place by Finish (an interrupted or
// failed write leaves no file at `path`).
class CopcWriter {
 public:
  static core::Result<std::unique_ptr<CopcWriter>> Create(const std::string& path,
                                                          const CopcParams& params);
  ~CopcWriter();
  // The LAS point records (params.record_length each) of one node, as one chunk; n = 0 gives a
  // hierarchy entry without points. Keys must be distinct and valid for their level.
  core::Status AddNode(const CopcKey& key, const uint8_t* records, size_t n);
  core::Result<CopcSummary> Finish();

 private:
  struct Impl;
  explicit CopcWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// A COPC file's info and its whole hierarchy (all pages followed), checked against the file:
// every entry's chunk lies within the point data and every page within the file.
struct CopcFile {
  CopcInfo info;
  int point_format = 0;
  uint16_t record_length = 0;
  uint64_t points = 0;
  std::vector<CopcEntry> nodes;  // entries with points >= 0, in page order
  uint64_t pages = 0;
};
core::Result<CopcFile> ReadCopcHierarchy(const std::string& path);
core::Result<CopcFile> ReadCopcHierarchy(Source& src);

}  // namespace pw::io
