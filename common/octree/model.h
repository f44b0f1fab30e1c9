// Reading a pointwall model (format v1, docs/formats/model.md): metadata, the in-memory
// hierarchy, and node data read on demand. Thread-safe for concurrent ReadNode calls.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/box.h"
#include "core/result.h"
#include "io/point_chunk.h"
#include "io/reader.h"

namespace pw::octree {

inline constexpr int kFormatVersion = 3;  // written
// Still read: 1 (spacing estimated, no intensity range), 2 (one checksum per node: whole-node
// reads only).
inline constexpr int kOldestFormatVersion = 1;

// A node's place in the tree: its level (root = 0) and integer cell coordinates at that level.
struct NodeKey {
  uint8_t level = 0;
  uint32_t x = 0, y = 0, z = 0;
  bool operator==(const NodeKey&) const = default;
};
std::string ToString(const NodeKey& k);  // "3-5-1-7" (level-x-y-z)

struct Node {
  NodeKey key;
  core::Box3d box;      // the node's cube in world coordinates (half-open)
  core::Box3d tight;    // tight bounds of the points stored in this node itself
  int32_t parent = -1;  // index into Model::nodes(), -1 for the root
  std::array<int32_t, 8> children{-1, -1, -1, -1, -1, -1, -1, -1};  // octant i: x|y<<1|z<<2
  uint8_t child_mask = 0;       // bit i set when children[i] exists
  uint64_t point_count = 0;     // points stored in this node itself (a uniform subsample)
  uint64_t subtree_points = 0;  // this node and all its descendants
  double spacing = 0;           // 1/sqrt(surface density) of this node's points (splat size;
                                // measured, or estimated in version 1 models: stats.h)
  // Where the node's points are: data file index, byte offset and size, CRC-32C of the bytes.
  uint32_t file = 0;
  uint64_t offset = 0, bytes = 0;
  uint32_t checksum = 0;
  // Version 3: CRC-32C of each block of block_records records (the last block may be shorter),
  // so that a prefix of the node is verified without reading the rest. Empty in versions 1-2.
  std::vector<uint32_t> block_crc;
  bool is_leaf() const { return child_mask == 0; }
};

// One append-only pack file of node data: data-<index>.bin, of which the first `bytes` bytes are
// committed (anything after them is the leftover of an interrupted update and is ignored).
struct PackFile {
  uint32_t index = 0;
  uint64_t bytes = 0;
  bool operator==(const PackFile&) const = default;
};

struct Metadata {
  int version = kFormatVersion;
  core::Box3d bounds;        // tight bounds of all points
  core::Box3d cube;          // the root node's cube
  core::Vec3d origin;        // quantisation origin
  double resolution = 1e-4;  // position step in metres: exact to resolution/2
  uint32_t attributes = 0;   // io::Attribute flags stored per point
  uint64_t total_points = 0;
  uint32_t node_capacity = 0;  // build parameter: max points kept in a node before it splits
  std::vector<io::ScanDesc> scans;
  std::string generator;  // "pw-prep <version>"

  // Versioning, grid and layout of the stored model (docs/formats/model.md):
  uint64_t generation = 0;            // increases by one with every committed update
  std::array<int64_t, 3> cube_min{};  // root cube in quantisation units, relative to origin
  int cube_log2 = 0;                  // root side = 2^cube_log2 units
  uint32_t record_bytes = 0;          // bytes per stored point
  uint64_t node_count = 0;
  std::string hierarchy_file;  // "hierarchy-<generation>.bin"
  uint64_t hierarchy_bytes = 0;
  uint32_t hierarchy_crc = 0;  // CRC-32C of the whole hierarchy file
  std::vector<PackFile> packs;
  uint64_t garbage_bytes = 0;  // pack bytes no node refers to (freed by compaction)
  uint64_t seed = 0;           // build parameter: random seed of the sampling
  uint32_t block_records = 0;  // version 3: records per checksummed block (hierarchy header)
  uint64_t memory_budget = 0;  // build parameter: --memory of the last build/update
  // Version 2, with the intensity attribute: the histogram of all stored intensities
  // (IntensityHistogram::Sparse(): lowest 16-bit value of each non-empty bin, count) and its
  // robust range (1st and 99th percentiles, intensity units in [0, 1]).
  std::vector<std::pair<uint32_t, uint64_t>> intensity_histogram;
  bool has_intensity_range = false;
  double intensity_low = 0, intensity_high = 0;
};

// A node's points for drawing: float positions relative to `origin` (the node box min, in
// double), so that precision does not depend on the model's world coordinates.
struct NodePoints {
  core::Vec3d origin;
  std::vector<core::Vec3f> local;
  std::vector<float> intensity;     // when metadata().attributes has io::kIntensity
  std::vector<io::Rgb16> color;     // when io::kColor
  std::vector<core::Vec3f> normal;  // when io::kNormal
  size_t size() const { return local.size(); }
  size_t bytes() const;  // memory held, for cache accounting
  // Appends the points of `tail` (read from the same node: the same origin and attributes).
  void Append(const NodePoints& tail);
};

class Model {
 public:
  // Opens the committed generation. A writer may commit a newer one and remove the files of
  // this one while it is being opened: then it opens the newer one (a few tries at most).
  static core::Result<Model> Open(const std::string& dir);
  Model(Model&&) noexcept;
  Model& operator=(Model&&) noexcept;
  ~Model();

  const std::string& path() const;
  const Metadata& metadata() const;
  const std::vector<Node>& nodes() const;  // nodes()[0] is the root

  // The first min(max_points, point_count) points of node i: a uniform random subsample,
  // because points are shuffled within each node. Version 3 reads the blocks that hold them
  // and verifies each; versions 1-2 read and verify the whole node.
  core::Result<NodePoints> ReadNode(size_t i,
                                    size_t max_points = std::numeric_limits<size_t>::max()) const;
  // Points [first, first + count) of node i (clamped to the node), verified as ReadNode does:
  // a prefix grows by reading only the records after it.
  // `read` (optional) receives the bytes read from the pack file.
  core::Result<NodePoints> ReadNodeRange(size_t i, uint64_t first, uint64_t count,
                                         uint64_t* read = nullptr) const;
  // How many points a read of the first k points of node i verifies anyway: k rounded up to
  // whole blocks (version 3) or the whole node (versions 1-2), at most point_count.
  uint64_t VerifiedPrefix(size_t i, uint64_t k) const;
  // Bytes read from pack files by this object so far (all threads).
  uint64_t bytes_read() const;
  // All points of node i with exact double positions and every stored attribute.
  core::Result<io::PointChunk> ReadNodeExact(size_t i) const;
  // Points [first, first + count) of node i (clamped to the node), as ReadNodeExact gives them:
  // version 3 reads and verifies only the blocks that hold them, versions 1-2 the whole node.
  core::Result<io::PointChunk> ReadNodeExactRange(size_t i, uint64_t first, uint64_t count) const;
  // The stored records of node i (record_bytes each, docs/formats/model.md), checksum verified.
  core::Result<std::vector<uint8_t>> ReadNodeRaw(size_t i) const;
  // Index of the node with key k, or -1.
  int64_t Find(const NodeKey& k) const;

 private:
  struct Impl;
  explicit Model(std::unique_ptr<Impl> impl);
  // The verified records that hold points [first, first + count) of node i (first and count
  // already clamped): whole blocks (version 3) or the whole node; raw_first is the point that
  // `raw` starts with.
  core::Status ReadRecords(size_t i, uint64_t first, uint64_t count, std::vector<uint8_t>& raw,
                           uint64_t& raw_first, uint64_t* read) const;
  // The generation that `text` (model.json as read) describes.
  static core::Result<Model> OpenCommitted(const std::string& dir, const std::string& text);
  std::unique_ptr<Impl> impl_;
};

}  // namespace pw::octree
