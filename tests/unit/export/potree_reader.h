// A reader of Potree 2.0 point clouds (encoding DEFAULT) written from the format's description
// (docs/formats/potree.md), independent of the exporter: it follows the hierarchy as Potree's
// loader does (chunks, proxies), derives every node's box by halving the root box, and decodes
// the interleaved point records.
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace pw::exporter::test {

struct PotreeAttribute {
  std::string name, type;
  int size = 0, num_elements = 0, element_size = 0;
  int offset = 0;  // in the point record
};

struct PotreePoint {
  std::array<int32_t, 3> q{};     // stored integers
  std::array<double, 3> world{};  // q * scale + offset
  uint16_t intensity = 0, source = 0;
  std::array<uint16_t, 3> rgb{};
};

struct PotreeNode {
  std::string name;  // "r", "r0", "r04", ...
  int type = 0;      // 0 normal, 1 leaf (2 proxy only while loading)
  uint8_t child_mask = 0;
  uint32_t num_points = 0;
  uint64_t byte_offset = 0, byte_size = 0;
  std::array<double, 3> min{}, max{};  // the node's box (world)
  std::vector<PotreePoint> points;
};

struct PotreeCloud {
  nlohmann::json metadata;
  std::vector<PotreeAttribute> attributes;
  int point_bytes = 0;
  std::map<std::string, PotreeNode> nodes;
  int proxies_resolved = 0;
  std::string error;  // empty when read completely
};

inline std::vector<uint8_t> ReadAll(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(f)),
                              std::istreambuf_iterator<char>());
}

template <class T>
T Get(const std::vector<uint8_t>& b, uint64_t at) {
  T v{};
  std::memcpy(&v, b.data() + at, sizeof v);
  return v;
}

inline PotreeCloud ReadPotree(const std::string& dir) {
  PotreeCloud c;
  {
    std::ifstream f(dir + "/metadata.json");
    c.metadata = nlohmann::json::parse(f);
  }
  const auto& m = c.metadata;
  if (m["version"] != "2.0" || m["encoding"] != "DEFAULT") {
    c.error = "not a Potree 2.0 DEFAULT cloud";
    return c;
  }
  for (const auto& a : m["attributes"]) {
    PotreeAttribute at;
    at.name = a["name"];
    at.type = a["type"];
    at.size = a["size"];
    at.num_elements = a["numElements"];
    at.element_size = a["elementSize"];
    at.offset = c.point_bytes;
    c.point_bytes += at.size;
    c.attributes.push_back(at);
  }
  const auto hier = ReadAll(dir + "/hierarchy.bin");
  const auto data = ReadAll(dir + "/octree.bin");
  const std::array<double, 3> scale = {m["scale"][0], m["scale"][1], m["scale"][2]};
  const std::array<double, 3> offset = {m["offset"][0], m["offset"][1], m["offset"][2]};

  // Potree's loader: the root is a proxy of the first chunk; each chunk's first record describes
  // the proxy it replaces; children follow breadth first in child-index order.
  struct Pending {
    std::string name;
    uint64_t offset, size;
  };
  std::vector<Pending> chunks{{"r", 0, m["hierarchy"]["firstChunkSize"].get<uint64_t>()}};
  PotreeNode root;
  root.name = "r";
  for (int k = 0; k < 3; ++k) {
    root.min[size_t(k)] = m["boundingBox"]["min"][size_t(k)];
    root.max[size_t(k)] = m["boundingBox"]["max"][size_t(k)];
  }
  std::map<std::string, PotreeNode> boxes{{"r", root}};  // nodes known from their parents
  for (size_t ci = 0; ci < chunks.size(); ++ci) {
    const Pending ch = chunks[ci];
    if (ch.size % 22 != 0 || ch.offset + ch.size > hier.size()) {
      c.error = "hierarchy chunk of " + ch.name + " out of the file";
      return c;
    }
    std::vector<std::string> order{ch.name};
    for (size_t i = 0; i < ch.size / 22; ++i) {
      if (i >= order.size()) {
        c.error = "hierarchy chunk of " + ch.name + " has more records than nodes";
        return c;
      }
      PotreeNode n = boxes.at(order[i]);
      const uint64_t at = ch.offset + i * 22;
      n.type = hier[at];
      n.child_mask = hier[at + 1];
      n.num_points = Get<uint32_t>(hier, at + 2);
      const uint64_t off = Get<uint64_t>(hier, at + 6), size = Get<uint64_t>(hier, at + 14);
      if (n.type == 2) {
        chunks.push_back({n.name, off, size});
        continue;
      }
      if (i == 0 && ci > 0) ++c.proxies_resolved;
      n.byte_offset = off;
      n.byte_size = size;
      for (int child = 0; child < 8; ++child) {
        if (!(n.child_mask & (1 << child))) continue;
        PotreeNode k;
        k.name = n.name + char('0' + child);
        k.min = n.min;
        k.max = n.max;
        const int axis_bit[3] = {4, 2, 1};  // x, y, z
        for (int a = 0; a < 3; ++a) {
          const double mid = n.min[size_t(a)] + (n.max[size_t(a)] - n.min[size_t(a)]) / 2;
          if (child & axis_bit[a])
            k.min[size_t(a)] = mid;
          else
            k.max[size_t(a)] = mid;
        }
        boxes[k.name] = k;
        order.push_back(k.name);
      }
      if (n.byte_size != uint64_t(n.num_points) * uint64_t(c.point_bytes) ||
          n.byte_offset + n.byte_size > data.size()) {
        c.error = "node " + n.name + ": byte range does not hold its points";
        return c;
      }
      for (uint32_t p = 0; p < n.num_points; ++p) {
        const uint64_t r = n.byte_offset + uint64_t(p) * uint64_t(c.point_bytes);
        PotreePoint pt;
        for (const auto& a : c.attributes) {
          if (a.name == "position") {
            for (int k = 0; k < 3; ++k) {
              pt.q[size_t(k)] = Get<int32_t>(data, r + uint64_t(a.offset + 4 * k));
              pt.world[size_t(k)] = pt.q[size_t(k)] * scale[size_t(k)] + offset[size_t(k)];
            }
          } else if (a.name == "intensity") {
            pt.intensity = Get<uint16_t>(data, r + uint64_t(a.offset));
          } else if (a.name == "point source id") {
            pt.source = Get<uint16_t>(data, r + uint64_t(a.offset));
          } else if (a.name == "rgb") {
            for (int k = 0; k < 3; ++k)
              pt.rgb[size_t(k)] = Get<uint16_t>(data, r + uint64_t(a.offset + 2 * k));
          }
        }
        n.points.push_back(pt);
      }
      c.nodes[n.name] = std::move(n);
    }
    if (order.size() != ch.size / 22) {
      c.error = "hierarchy chunk of " + ch.name + " lists children it does not describe";
      return c;
    }
  }
  return c;
}

}  // namespace pw::exporter::test
