#include "render/gpu_cache.h"

#include <algorithm>
#include <chrono>
#include <string>

#include "render/gl_api.h"
#include "render/gl_util.h"
#include "render/glsl_common.h"

namespace pw::render::detail {

unsigned BatchFlags(const DrawBatch& b) {
  unsigned f = 0;
  if (!b.rgb16.empty())
    f |= kHasRgb16;
  else if (!b.rgba8.empty())
    f |= kHasRgba8;
  if (!b.intensity.empty()) f |= kHasIntensity;
  if (!b.normal.empty()) f |= kHasNormal;
  return f;
}

GpuCache::~GpuCache() {
  EvictAll();
  for (unsigned g : graveyard_) glDeleteBuffers(1, &g);
}

core::Result<GpuBatch> GpuCache::Acquire(const DrawBatch& b, FrameCounters& c) {
  unsigned flags = BatchFlags(b);
  auto it = map_.find(b.id);
  if (it != map_.end() && it->second.points >= b.count && it->second.flags == flags) {
    it->second.last_frame = frame_;
    it->second.last_use = ++tick_;
    c.cache_hits++;
    return it->second;
  }
  if (it != map_.end()) Drop(b.id);
  auto t0 = std::chrono::steady_clock::now();
  // Upload everything the spans hold (a later, larger prefix needs no new upload).
  size_t n = b.local.size();
  if (flags & kHasRgb16) n = std::min(n, b.rgb16.size());
  if (flags & kHasRgba8) n = std::min(n, b.rgba8.size());
  if (flags & kHasIntensity) n = std::min(n, b.intensity.size());
  if (flags & kHasNormal) n = std::min(n, b.normal.size());
  GpuBatch g;
  g.points = n;
  g.flags = flags;
  size_t off = 0;
  auto section = [&](size_t bytes, size_t& o, size_t& s) {
    o = off;
    s = (bytes + 15) / 16 * 16;
    off += (s + 255) / 256 * 256;
  };
  section(n * 12, g.off_pos, g.size_pos);
  if (flags & kHasRgb16) section(n * 6, g.off_rgb16, g.size_rgb16);
  if (flags & kHasRgba8) section(n * 4, g.off_rgba8, g.size_rgba8);
  if (flags & kHasIntensity) section(n * 4, g.off_intensity, g.size_intensity);
  if (flags & kHasNormal) section(n * 12, g.off_normal, g.size_normal);
  g.bytes = std::max<size_t>(off, 256);
  glCreateBuffers(1, &g.buffer);
  glNamedBufferStorage(g.buffer, GLsizeiptr(g.bytes), nullptr, GL_DYNAMIC_STORAGE_BIT);
  auto put = [&](size_t o, const void* data, size_t bytes) {
    if (bytes) glNamedBufferSubData(g.buffer, GLintptr(o), GLsizeiptr(bytes), data);
  };
  put(g.off_pos, b.local.data(), n * 12);
  if (flags & kHasRgb16) put(g.off_rgb16, b.rgb16.data(), n * 6);
  if (flags & kHasRgba8) put(g.off_rgba8, b.rgba8.data(), n * 4);
  if (flags & kHasIntensity) put(g.off_intensity, b.intensity.data(), n * 4);
  if (flags & kHasNormal) put(g.off_normal, b.normal.data(), n * 12);
  core::Status st = CheckGl("uploading a batch");
  if (!st.ok()) {
    glDeleteBuffers(1, &g.buffer);
    return core::Fail(st.error().message, " (batch ", std::to_string(b.id), ", ",
                      std::to_string(g.bytes), " bytes)");
  }
  g.last_frame = frame_;
  g.last_use = ++tick_;
  map_[b.id] = g;
  bytes_ += g.bytes;
  c.uploads++;
  c.upload_bytes += g.bytes;
  c.upload_ms +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  Trim(false);
  return g;
}

void GpuCache::Drop(uint32_t id) {
  auto it = map_.find(id);
  if (it == map_.end()) return;
  graveyard_.push_back(it->second.buffer);
  bytes_ -= it->second.bytes;
  map_.erase(it);
  evictions_++;
}

void GpuCache::Evict(uint32_t id) { Drop(id); }

void GpuCache::EvictAll() {
  std::vector<uint32_t> ids;
  ids.reserve(map_.size());
  for (auto& [id, g] : map_) ids.push_back(id);
  for (uint32_t id : ids) Drop(id);
}

void GpuCache::Trim(bool include_current_frame) {
  if (bytes_ <= budget_) return;
  std::vector<std::pair<uint64_t, uint32_t>> cand;
  for (auto& [id, g] : map_)
    if (include_current_frame || g.last_frame < frame_) cand.push_back({g.last_use, id});
  std::sort(cand.begin(), cand.end());
  for (auto& [frame, id] : cand) {
    if (bytes_ <= budget_) break;
    Drop(id);
  }
}

void GpuCache::EndFrame(FrameCounters& c) {
  Trim(true);
  // Buffers evicted during the frame may still be read by queued work: GL keeps a deleted
  // buffer alive until the commands using it have run, so deleting now is safe after dispatch.
  for (unsigned g : graveyard_) glDeleteBuffers(1, &g);
  graveyard_.clear();
  c.evictions = evictions_;
  evictions_ = 0;
  c.cached_bytes = bytes_;
}

}  // namespace pw::render::detail
