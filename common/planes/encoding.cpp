#include "planes/encoding.h"

#include <algorithm>
#include <bit>
#include <cmath>

namespace pw::planes {

void BitWriter::Put(uint64_t value, int bits) {
  for (int i = 0; i < bits; ++i, ++bits_) {
    if (bits_ % 8 == 0) bytes_.push_back(0);
    if ((value >> i) & 1u) bytes_.back() = uint8_t(bytes_.back() | (1u << (bits_ % 8)));
  }
}

bool BitReader::Get(int bits, uint64_t* value) {
  *value = 0;
  if (pos_ + size_t(bits) > bytes_ * 8) return false;
  for (int i = 0; i < bits; ++i, ++pos_)
    if ((data_[pos_ / 8] >> (pos_ % 8)) & 1u) *value |= uint64_t{1} << i;
  return true;
}

RemainingPoint QuantizePoint(const core::Vec3d& p, const core::Box3d& cube, Rgb8 color) {
  RemainingPoint r;
  r.color = color;
  const double size = cube.max.x - cube.min.x;
  for (int a = 0; a < 3; ++a) {
    const double t = std::floor((p[a] - cube.min[a]) / size * double(kAxisCells));
    // NaN compares false and ends up in cell 0.
    const double c = t >= 0 ? std::min(t, double(kAxisCells - 1)) : 0.0;
    r.q[size_t(a)] = uint8_t(c);
  }
  return r;
}

core::Vec3d DequantizePoint(const RemainingPoint& r, const core::Box3d& cube) {
  const double cell = (cube.max.x - cube.min.x) / double(kAxisCells);
  return {cube.min.x + (r.q[0] + 0.5) * cell, cube.min.y + (r.q[1] + 0.5) * cell,
          cube.min.z + (r.q[2] + 0.5) * cell};
}

std::vector<uint8_t> EncodePoints(const std::vector<RemainingPoint>& pts) {
  BitWriter w;
  for (const auto& p : pts) {
    for (uint8_t q : p.q) w.Put(q, kAxisBits);
    w.Put(p.color.r, kChannelBits);
    w.Put(p.color.g, kChannelBits);
    w.Put(p.color.b, kChannelBits);
  }
  return std::move(w.bytes());
}

bool DecodePoints(const uint8_t* data, size_t bytes, uint64_t n, std::vector<RemainingPoint>* out) {
  out->clear();
  if (PointStreamBytes(n) > bytes) return false;
  out->reserve(size_t(n));
  BitReader r(data, bytes);
  for (uint64_t i = 0; i < n; ++i) {
    RemainingPoint p;
    uint64_t v = 0;
    for (auto& q : p.q) {
      if (!r.Get(kAxisBits, &v)) return false;
      q = uint8_t(v);
    }
    uint8_t* ch[3] = {&p.color.r, &p.color.g, &p.color.b};
    for (uint8_t* c : ch) {
      if (!r.Get(kChannelBits, &v)) return false;
      *c = uint8_t(v);
    }
    out->push_back(p);
  }
  return true;
}

void EncodeQuad(const QuadRecord& q, BitWriter& w) {
  for (const auto& c : q.corner)
    for (float f : {c.x, c.y, c.z}) w.Put(std::bit_cast<uint32_t>(f), 32);
  for (uint16_t t : {q.tex_min[0], q.tex_min[1], q.tex_max[0], q.tex_max[1]})
    w.Put(t, kTexCoordBits);
}

bool DecodeQuad(BitReader& r, QuadRecord* q) {
  uint64_t v = 0;
  for (auto& c : q->corner)
    for (float* f : {&c.x, &c.y, &c.z}) {
      if (!r.Get(32, &v)) return false;
      *f = std::bit_cast<float>(uint32_t(v));
    }
  for (uint16_t* t : {&q->tex_min[0], &q->tex_min[1], &q->tex_max[0], &q->tex_max[1]}) {
    if (!r.Get(kTexCoordBits, &v)) return false;
    *t = uint16_t(v);
  }
  return true;
}

}  // namespace pw::planes
