// Internal to pw::render: GPU buffers of batches, keyed by batch id, bounded in bytes (see the
// cache rules in backend.h). One GL buffer per batch holds its sections (positions, colours,
// intensities, normals), each 256-byte aligned so that it can be bound as a vertex buffer or a
// shader storage range.
#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "core/result.h"
#include "render/batch.h"

namespace pw::render::detail {

struct GpuBatch {
  unsigned buffer = 0;
  size_t points = 0;   // points uploaded (>= the count drawn)
  unsigned flags = 0;  // kHas* of glsl_common.h
  size_t off_pos = 0, off_rgb16 = 0, off_rgba8 = 0, off_intensity = 0, off_normal = 0;
  size_t size_pos = 0, size_rgb16 = 0, size_rgba8 = 0, size_intensity = 0, size_normal = 0;
  uint64_t bytes = 0;
  uint64_t last_frame = 0;
  uint64_t last_use = 0;  // acquisition sequence number (LRU order)
};

unsigned BatchFlags(const DrawBatch& b);

class GpuCache {
 public:
  explicit GpuCache(uint64_t budget) : budget_(budget) {}
  ~GpuCache();
  GpuCache(const GpuCache&) = delete;
  GpuCache& operator=(const GpuCache&) = delete;

  void BeginFrame() { ++frame_; }
  // The batch's buffer, uploaded first when missing or short; counts uploads and hits. The copy
  // returned stays usable until EndFrame() even if the entry is evicted meanwhile.
  core::Result<GpuBatch> Acquire(const DrawBatch& b, FrameCounters& c);
  void Evict(uint32_t id);
  void EvictAll();
  // Trims to the budget (least recently used first, this frame's buffers too) and deletes the
  // buffers evicted during the frame.
  void EndFrame(FrameCounters& c);
  void SetBudget(uint64_t bytes) { budget_ = bytes; }
  uint64_t bytes() const { return bytes_; }
  bool contains(uint32_t id) const { return map_.count(id) != 0; }

 private:
  void Drop(uint32_t id);
  void Trim(bool include_current_frame);
  std::unordered_map<uint32_t, GpuBatch> map_;
  std::vector<unsigned> graveyard_;  // buffers to delete at EndFrame
  uint64_t bytes_ = 0, budget_ = 0, frame_ = 0, evictions_ = 0, tick_ = 0;
};

}  // namespace pw::render::detail
