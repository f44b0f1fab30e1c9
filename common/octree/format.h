// The on-disk model format v3 (docs/formats/model.md): file names, the point record layout, the
// integer grid that places points in nodes, and the metadata and hierarchy codecs.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/box.h"
#include "core/result.h"
#include "io/point_chunk.h"
#include "octree/model.h"

namespace pw::octree {

inline constexpr char kMetadataFile[] = "model.json";  // the commit point (renamed into place)
inline constexpr char kMetadataTemp[] = "model.json.tmp";
inline constexpr char kLockFile[] = "lock";
inline constexpr char kFormatName[] = "pointwall-model";
inline constexpr int kMaxCubeLog2 = 32;  // key coordinates are uint32, records int32
inline constexpr size_t kHierarchyHeaderBytes = 64;
inline constexpr size_t kNodeRecordBytes = 128;
inline constexpr char kHierarchyMagic[8] = {'P', 'W', 'M', 'H', 'I', 'E', 'R', '\0'};
inline constexpr uint64_t kPackLimitBytes = 4ull << 30;  // a pack file is not appended past this
inline constexpr double kCompactGarbageFraction = 0.5;   // compact when garbage exceeds this
// Version 3: records per checksummed block of node data as the writers choose it (the reader
// takes the value in the hierarchy header, 1..kMaxBlockRecords).
inline constexpr uint32_t kBlockRecords = 256;
inline constexpr uint32_t kMaxBlockRecords = 1u << 24;
inline constexpr uint32_t kStoredAttributes =
    io::kIntensity | io::kColor | io::kNormal | io::kRowCol | io::kScanIndex;

std::string PackName(uint32_t index);             // "data-<index>.bin"
std::string HierarchyName(uint64_t gen);          // "hierarchy-<gen>.bin"
std::string AttributeNames(uint32_t attributes);  // "intensity,color,scan"

using IVec3 = std::array<int64_t, 3>;

// The quantisation grid: world = origin + q * resolution, q integer; the root cube is
// [cube_min, cube_min + 2^log2) in q units (max faces of the root inclusive).
struct Grid {
  core::Vec3d origin;
  double resolution = 1e-4;
  IVec3 cube_min{};
  int log2 = 0;

  static Grid Of(const Metadata& m);
  int64_t Side(int level) const { return int64_t{1} << (log2 - level); }
  core::Vec3d World(const IVec3& q) const {
    return {origin.x + double(q[0]) * resolution, origin.y + double(q[1]) * resolution,
            origin.z + double(q[2]) * resolution};
  }
  IVec3 Quantize(const core::Vec3d& p) const;  // round to nearest; caller checks the range
  // Cell coordinate of q inside the root, with the root's max face folded into the last cell.
  int64_t Local(const IVec3& q, int axis) const;
  bool InRoot(const IVec3& q) const;  // closed at the max faces
  NodeKey KeyOf(const IVec3& q, int level) const;
  int Octant(const NodeKey& parent, const IVec3& q) const;  // child of `parent` holding q
  bool Contains(const NodeKey& k, const IVec3& q) const;
  IVec3 NodeMin(const NodeKey& k) const;
  core::Box3d NodeBox(const NodeKey& k) const;
  core::Box3d Cube() const { return NodeBox(NodeKey{}); }
};

NodeKey ChildKey(const NodeKey& k, int octant);
NodeKey ParentKey(const NodeKey& k);
int OctantInParent(const NodeKey& k);
struct NodeKeyHash {
  size_t operator()(const NodeKey& k) const {
    uint64_t h = k.level;
    h = h * 0x9E3779B97F4A7C15ull ^ k.x;
    h = h * 0x9E3779B97F4A7C15ull ^ k.y;
    h = h * 0x9E3779B97F4A7C15ull ^ k.z;
    return static_cast<size_t>(h ^ (h >> 29));
  }
};
bool KeyLess(const NodeKey& a, const NodeKey& b);  // level, then z, y, x (file order)

// Fixed-size point record: int32 qx, qy, qz, then the stored attributes in bit order.
struct RecordLayout {
  uint32_t attributes = 0;
  uint32_t bytes = 12;
  uint32_t intensity = 0, color = 0, normal = 0, rowcol = 0, scan = 0;  // byte offsets

  static RecordLayout For(uint32_t attributes);
  void Encode(const io::PointChunk& c, size_t i, const IVec3& q, uint16_t scan_base,
              uint8_t* out) const;
  static IVec3 Q(const uint8_t* rec);
  void DecodeAppend(const uint8_t* rec, const Grid& g, io::PointChunk& out) const;
};

// Blocks of a node of n records: ceil(n / block_records).
inline uint64_t BlockCount(uint64_t n, uint32_t block_records) {
  return n / block_records + (n % block_records != 0);
}

// The block checksums of a node's records (version 3), fed with its bytes in order in pieces
// of any size: CRC-32C of every block_records records, the last block possibly shorter.
class BlockChecksums {
 public:
  explicit BlockChecksums(size_t record_bytes, uint32_t block_records = kBlockRecords)
      : block_bytes_(uint64_t(record_bytes) * block_records) {}
  void Add(const void* data, size_t n);
  // The checksums of everything added (a started block included).
  std::vector<uint32_t> Take();
  // All at once.
  static std::vector<uint32_t> Of(const uint8_t* recs, uint64_t n, size_t record_bytes,
                                  uint32_t block_records = kBlockRecords);

 private:
  uint64_t block_bytes_ = 0, in_block_ = 0;
  uint32_t crc_ = 0;
  std::vector<uint32_t> out_;
};

// Metadata (model.json). ParseMetadata never throws; `where` names the file in errors.
std::string EncodeMetadata(const Metadata& m);
core::Result<Metadata> ParseMetadata(std::string_view text, const std::string& where);

// The intensity fields of the metadata from a histogram of all stored intensities (the range
// is set only when the model stores intensity), and back.
class IntensityHistogram;
void SetIntensityStats(Metadata& m, const IntensityHistogram& h);
void AddIntensityStats(const Metadata& m, IntensityHistogram& h);
// Adds the intensities of n stored records (nothing without the attribute).
void AddRecordIntensities(const RecordLayout& l, const uint8_t* recs, size_t n,
                          IntensityHistogram& h);

// Hierarchy file: a 64-byte header, one 128-byte record per node (file order), and in version 3
// the block checksum table (every node's block_crc in file order; each node must hold
// BlockCount(point_count, block_records) of them). Versions 1-2 are written for tests only.
std::vector<uint8_t> EncodeHierarchy(const std::vector<Node>& nodes, uint64_t generation,
                                     int version = kFormatVersion,
                                     uint32_t block_records = kBlockRecords);
// The size of a version 3 hierarchy file of nodes holding `blocks` block checksums.
inline uint64_t HierarchyBytes(uint64_t nodes, uint64_t blocks) {
  return kHierarchyHeaderBytes + nodes * kNodeRecordBytes + 4 * blocks;
}
// Parses records (keys, counts, locations, tight bounds, spacing, masks, block checksums);
// links nothing. Versions kOldestFormatVersion..kFormatVersion; `version` receives the file's,
// `block_records` its block size (0 before version 3).
core::Result<std::vector<Node>> ParseHierarchy(const uint8_t* data, size_t size,
                                               const std::string& where,
                                               uint64_t* generation = nullptr,
                                               int* version = nullptr,
                                               uint32_t* block_records = nullptr);
// A node's spacing as the writers compute it from its stored records (stats.h MeasureSpacing),
// and as version 1 readers estimate it from its size and point count.
double NodeSpacing(const Grid& g, const NodeKey& k, const uint8_t* records, uint64_t n,
                   size_t record_bytes);
double EstimatedNodeSpacing(const Grid& g, const NodeKey& k, uint64_t n);
// Sets parent/children/box from keys and checks the structure against the grid: every key
// inside the root, unique, its parent present with the matching child_mask bit, subtree counts
// consistent. Returns one line per problem (empty when the structure holds).
std::vector<std::string> LinkHierarchy(std::vector<Node>& nodes, const Grid& g);
// For writers: sorts nodes into file order and derives child_mask, subtree_points, parent,
// children and box from the keys and point counts. Fails when a node's parent is missing.
core::Status FinalizeHierarchy(std::vector<Node>& nodes, const Grid& g);

}  // namespace pw::octree
