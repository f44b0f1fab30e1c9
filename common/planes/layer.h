// The hybrid layer beside a model (docs/formats/hybrid.md): MODEL/hybrid/hybrid.bin (header,
// one record per model node, the atlas table, then the quads and remaining points of every
// node) and the atlases atlas-<generation>-<index>.png. hybrid.bin is written last and renamed
// into place: it is the commit point of a run.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/box.h"
#include "core/result.h"
#include "octree/model.h"
#include "planes/encoding.h"

namespace pw::planes {

inline constexpr char kLayerDir[] = "hybrid";
inline constexpr char kLayerFile[] = "hybrid.bin";
inline constexpr char kLayerMagic[8] = {'P', 'W', 'H', 'Y', 'B', 'R', 'D', '\0'};
inline constexpr uint32_t kLayerVersion = 1;
inline constexpr size_t kLayerHeaderBytes = 96;
inline constexpr size_t kLayerNodeBytes = 96;
inline constexpr size_t kLayerAtlasBytes = 48;
inline constexpr uint32_t kNoAtlas = 0xFFFFFFFFu;

struct LayerHeader {
  uint32_t res = 64;
  uint32_t planes = 5;  // k
  double phi = 8;
  double failure_prob = 1e-6;
  uint64_t model_generation = 0;
  uint64_t generation = 1;  // of this layer; names its atlas files
  uint64_t seed = 0;
  uint32_t candidates = 0;  // l of every round
};

struct LayerNode {
  octree::NodeKey key;
  core::Box3d cube;  // the node's cube (min and side)
  uint32_t simplified = 0, quads = 0, remaining = 0, atlas = kNoAtlas;
  uint64_t texels = 0;
  uint64_t quad_offset = 0, point_offset = 0;  // into the data section
};

struct LayerAtlas {
  octree::NodeKey key;  // the grandparent node whose descendants' quads it holds
  uint32_t width = 0, height = 0;
  uint64_t png_bytes = 0;
  uint32_t png_crc = 0;  // CRC-32C of the PNG file
};

struct Layer {
  LayerHeader header;
  std::vector<LayerNode> nodes;  // in the model's node order
  std::vector<LayerAtlas> atlases;
  std::vector<uint8_t> data;

  std::string AtlasFile(size_t i) const;  // "atlas-<generation>-<i>.png"
  // The node's quads and remaining points; errors name `where` and the node.
  core::Result<std::vector<QuadRecord>> Quads(size_t node, const std::string& where) const;
  core::Result<std::vector<RemainingPoint>> Points(size_t node, const std::string& where) const;
};

std::vector<uint8_t> EncodeLayer(const Layer& l);
// Checks the structure: magic, version, sizes, both CRCs, offsets and counts in range, atlas
// indices, reserved bytes zero. `where` names the file in errors.
core::Result<Layer> ParseLayer(const uint8_t* data, size_t size, const std::string& where);

// hybrid.bin: written to a temporary file, fsynced, renamed into place, directory fsynced.
core::Status WriteLayerFile(const std::string& layer_dir, const Layer& l);
core::Result<Layer> ReadLayer(const std::string& layer_dir);
// For readers of a layer beside a model: the layer was built from this model generation and
// has one record per model node with the same key and cube. `where` names the layer file.
core::Status CheckLayerMatchesModel(const Layer& l, const octree::Model& m,
                                    const std::string& where);
// Reads atlas i's PNG file and checks its size and CRC against the table.
core::Status VerifyAtlasFile(const std::string& layer_dir, const Layer& l, size_t i);

// What `pw-prep info` and `oct-verify` say about the layer beside a model (MODEL/hybrid).
struct LayerLevel {
  int level = 0;
  uint64_t nodes = 0, simplified = 0, quads = 0, texels = 0, remaining = 0;
};
struct LayerReport {
  bool present = false;  // MODEL/hybrid/hybrid.bin exists
  bool stale = false;    // built from another model generation (after oct-add): not used
  uint64_t generation = 0, model_generation = 0;
  uint32_t res = 0;
  uint64_t atlases = 0, atlas_bytes = 0, layer_bytes = 0;
  std::vector<LayerLevel> levels;
  std::vector<std::string> problems;  // one line each, naming the file (and node or atlas)
  bool ok() const { return problems.empty(); }
};
// Reads the layer; with `deep`, also decodes every node's quads and points and checks every
// atlas file (size and CRC-32C) and, unless stale, the node records against the model.
LayerReport InspectLayer(const octree::Model& m, bool deep);

}  // namespace pw::planes
