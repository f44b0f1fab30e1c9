// Internal to pw::io: the LASzip item coders (docs/formats/laz.md, "Items"). Point-wise items
// (compressors 1 and 2) code one item of a record against the previous record with one shared
// range coder; the layered LAS 1.4 items (compressor 3) code each field group into its own
// layer with its own range coder, with per-scanner-channel contexts.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "io/laz_codec.h"

namespace pw::io::laz {

enum ItemType : uint16_t {
  kByte = 0,
  kPoint10 = 6,
  kGpsTime11 = 7,
  kRgb12 = 8,
  kWavePacket13 = 9,
  kPoint14 = 10,
  kRgb14 = 11,
  kRgbNir14 = 12,
  kWavePacket14 = 13,
  kByte14 = 14,
};

struct Item {
  uint16_t type = 0, size = 0, version = 0;
};

// The RGB coder of RGB12 v2 and of RGB14/RGBNIR14 v3 (byte-wise differences, green and blue
// predicted from red's change).
struct RgbModels {
  explicit RgbModels(bool dec)
      : used(128, dec), diff{SymbolModel(256, dec), SymbolModel(256, dec), SymbolModel(256, dec),
                             SymbolModel(256, dec), SymbolModel(256, dec), SymbolModel(256, dec)} {}
  void Init() {
    used.Init();
    for (auto& m : diff) m.Init();
  }
  // last and out/c: r, g, b.
  void Decode(Decoder& d, const uint16_t* last, uint16_t* out);
  void Encode(Encoder& e, const uint16_t* last, const uint16_t* c);
  SymbolModel used;
  SymbolModel diff[6];
};

// One point-wise item: Init with the chunk's first (raw) item, then Decode or Encode each
// following item. `decoder` selects which side the models are built for.
class PointwiseItem {
 public:
  virtual ~PointwiseItem() = default;
  virtual void Init(const uint8_t* first) = 0;
  virtual void Decode(Decoder& d, uint8_t* item) = 0;
  virtual void Encode(Encoder& e, const uint8_t* item) = 0;
};

// Null when the item type/version/size is not one this coder knows (see ItemSupported).
std::unique_ptr<PointwiseItem> MakePointwiseItem(const Item& item, bool decoder);
// Empty when supported, else why not.
std::string PointwiseItemProblem(const Item& item, bool encoder);

// The layered LAS 1.4 point decoder: all items of a record together (POINT14 + optional
// RGB14/RGBNIR14 + optional BYTE14), one chunk at a time.
class LayeredDecoder {
 public:
  // Empty when the item list is decodable, else why not.
  static std::string Problem(const std::vector<Item>& items);
  explicit LayeredDecoder(const std::vector<Item>& items);
  ~LayeredDecoder();
  size_t num_layers() const { return layer_count_; }
  // Starts a chunk: `first` is the raw first record, `layers[i]` the bytes of layer i.
  void BeginChunk(const uint8_t* first,
                  const std::vector<std::pair<const uint8_t*, size_t>>& layers,
                  uint64_t layers_offset);
  void Decode(uint8_t* record);
  bool overrun() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  size_t layer_count_ = 0;
};

// The layered LAS 1.4 point encoder (the decoder's mirror), items as for LayeredDecoder.
class LayeredEncoder {
 public:
  explicit LayeredEncoder(const std::vector<Item>& items);
  ~LayeredEncoder();
  // Appends one chunk of n >= 1 records: the raw first record, n, the layer sizes, the layers.
  // Layers whose field is the same in all n records stay empty.
  void EncodeChunk(const uint8_t* records, size_t n, std::vector<uint8_t>& out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pw::io::laz
