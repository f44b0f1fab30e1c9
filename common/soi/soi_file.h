// The SOI file (docs/formats/soi.md): header, node table, proxy mesh and the coded frames, each
// part CRC-32C checked, frames in pre-order of the tree so that a subtree's data lies together.
// Written crash-safe (a temporary beside it, then a rename).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/result.h"
#include "soi/coding.h"
#include "soi/omni_camera.h"
#include "soi/proxy.h"
#include "soi/tree.h"

namespace pw::soi {

inline constexpr uint32_t kSoiVersion = 1;
inline constexpr size_t kSoiHeaderBytes = 160;
inline constexpr size_t kSoiNodeBytes = 72;

struct SoiHeader {
  uint32_t version = kSoiVersion;
  OmniCamera camera;
  CodingOptions coding;
  int levels = 5;
  Priority priority = Priority::kLength;
  uint32_t input_views = 0;  // views in the capture (before deduplication)
  uint32_t root = 0;
  // The flat baseline measured when the file was built: every distinct image as JPEG at
  // flat_quality, its bytes and mean PSNR, and the mean PSNR of this file's decoded frames.
  uint32_t flat_quality = 75;
  uint64_t flat_bytes = 0;
  double flat_psnr = 0, soi_psnr = 0;
};

struct SoiNode {
  TreeNode tree;
  Pose pose;
  uint64_t offset = 0;  // frame data (0 / 0 for reference nodes)
  uint32_t size = 0;
  uint32_t crc = 0;
};

// Everything but the frames, as read from a file (or to be written).
struct SoiIndex {
  SoiHeader header;
  std::vector<SoiNode> nodes;
  std::vector<core::Vec3d> proxy_vertices;
  std::vector<std::array<uint32_t, 3>> proxy_faces;
  uint64_t data_offset = 0, file_bytes = 0;
  Tree AsTree() const;  // the tree part of the nodes
};

// Writes header, nodes (offset/size/crc filled from `frames`, one per node, empty for reference
// nodes), proxy and frames in pre-order.
core::Status WriteSoi(const std::string& path, SoiIndex index,
                      const std::vector<std::vector<uint8_t>>& frames);

class SoiReader {
 public:
  // Reads and checks header, node table (structure and frame roles) and proxy; frames are read
  // on demand. Errors: "<file>: <part or record>: <what>".
  static core::Result<std::unique_ptr<SoiReader>> Open(const std::string& path);
  // The same over bytes in memory (`name` in messages): the fuzz target's entry.
  static core::Result<std::unique_ptr<SoiReader>> FromMemory(std::string bytes,
                                                             const std::string& name);
  ~SoiReader();
  const SoiIndex& index() const { return index_; }
  const std::string& name() const { return name_; }
  const Proxy& proxy() const { return proxy_; }
  // The coded bytes of a node, CRC checked. Thread-safe.
  core::Result<std::vector<uint8_t>> ReadFrame(int node) const;
  // Disk-speed emulation (benchmarks; 0 = off): ReadFrame returns no earlier than one disk of
  // this many bytes a second, shared by every thread reading through this reader and busy with
  // the reads before, would have delivered the frame. A file in the page cache then reads like
  // a disk (the pattern of cache::CacheOptions::read_bytes_per_second).
  void SetReadBytesPerSecond(uint64_t rate) { read_rate_.store(rate); }
  uint64_t read_bytes_per_second() const { return read_rate_.load(); }
  // Frame bytes ReadFrame has delivered so far (all threads).
  uint64_t frame_bytes_read() const { return frame_bytes_read_.load(); }
  // Decodes a node's image: `reference` is the decoded image of its reference node for
  // P-frames (ignored otherwise).
  core::Result<Pixels8> DecodeFrame(int node, const std::vector<uint8_t>& bytes,
                                    const Pixels8* reference) const;
  // The node that codes the image a node holds (itself, or its nearest owner ancestor).
  int Owner(int node) const;
  // Decodes every frame top-down (`fn` sees each decoded owner image) and checks all records.
  core::Status DecodeAll(const std::function<void(int node, const Pixels8& img)>& fn) const;

 private:
  SoiReader() = default;
  static core::Result<std::unique_ptr<SoiReader>> Parse(std::unique_ptr<SoiReader> r);
  core::Status ReadAt(uint64_t offset, size_t size, uint8_t* out) const;
  void Throttle(uint64_t bytes) const;
  std::string name_;
  std::string memory_;
  bool in_memory_ = false;
  int fd_ = -1;
  SoiIndex index_;
  Proxy proxy_;
  std::atomic<uint64_t> read_rate_{0};
  mutable std::atomic<uint64_t> frame_bytes_read_{0};
  mutable std::mutex disk_mu_;  // the emulated disk's schedule
  mutable std::chrono::steady_clock::time_point disk_free_{};
};

}  // namespace pw::soi
