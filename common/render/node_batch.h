// Drawing octree node data without conversion: a DrawBatch that views an octree::NodePoints.
// Header-only (needs no link dependency on pw::octree).
#pragma once

#include <algorithm>
#include <cstdint>

#include "octree/model.h"
#include "render/batch.h"

namespace pw::render {

// `count` is clamped to the points held; `id` must be non-zero (e.g. node index + 1).
inline DrawBatch BatchFromNode(const octree::NodePoints& n, uint32_t id, size_t count,
                               float point_size = 0) {
  DrawBatch b;
  b.id = id;
  b.origin = n.origin;
  b.local = n.local;
  b.rgb16 = n.color;
  b.intensity = n.intensity;
  b.normal = n.normal;
  b.count = std::min(count, n.local.size());
  b.point_size = point_size;
  return b;
}

}  // namespace pw::render
