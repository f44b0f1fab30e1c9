#include "octree/verify.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <map>

#include "core/crc32c.h"
#include "octree/format.h"
#include "octree/stats.h"
#include "octree/store.h"

namespace pw::octree {

VerifyReport VerifyModel(const std::string& dir, const core::ProgressFn& progress) {
  VerifyReport rep;
  auto problem = [&](std::string s) {
    if (rep.problems.size() < 10000) rep.problems.push_back(std::move(s));
  };
  std::string meta_path = dir + "/" + kMetadataFile;
  auto text = ReadWholeFile(meta_path);
  if (!text.ok()) {
    problem(text.error().message);
    return rep;
  }
  auto meta = ParseMetadata(*text, meta_path);
  if (!meta.ok()) {
    problem(meta.error().message);
    return rep;
  }
  const Metadata& m = *meta;
  rep.generation = m.generation;
  rep.leftovers = ListLeftovers(dir, m);
  std::string hpath = dir + "/" + m.hierarchy_file;
  auto hbytes = ReadWholeFile(hpath);
  if (!hbytes.ok()) {
    problem(hbytes.error().message);
    return rep;
  }
  if (hbytes->size() != m.hierarchy_bytes)
    problem(hpath + ": holds " + std::to_string(hbytes->size()) + " bytes but " + kMetadataFile +
            " says " + std::to_string(m.hierarchy_bytes));
  uint32_t hcrc = core::Crc32c(hbytes->data(), hbytes->size());
  if (hcrc != m.hierarchy_crc)
    problem(hpath + ": checksum differs from the one in " + kMetadataFile);
  uint64_t gen = 0;
  int hversion = 0;
  uint32_t block_records = 0;
  auto parsed = ParseHierarchy(reinterpret_cast<const uint8_t*>(hbytes->data()), hbytes->size(),
                               hpath, &gen, &hversion, &block_records);
  if (!parsed.ok()) {
    problem(parsed.error().message);
    return rep;
  }
  std::vector<Node> nodes = std::move(parsed).value();
  if (gen != m.generation)
    problem(hpath + ": generation " + std::to_string(gen) + " but " + kMetadataFile + " is at " +
            std::to_string(m.generation));
  if (nodes.size() != m.node_count)
    problem(hpath + ": " + std::to_string(nodes.size()) + " nodes but " + kMetadataFile + " says " +
            std::to_string(m.node_count));
  if (hversion != m.version)
    problem(hpath + ": version " + std::to_string(hversion) + " but " + kMetadataFile +
            " is version " + std::to_string(m.version));
  Grid g = Grid::Of(m);
  for (auto& p : LinkHierarchy(nodes, g)) problem(hpath + ": " + p);
  RecordLayout L = RecordLayout::For(m.attributes);
  // Version 2: every node's spacing is the one measured from its records, and the metadata's
  // intensity histogram and range are those of all stored intensities.
  const bool measured = m.version >= 2;
  IntensityHistogram intensities;
  auto check_spacing = [&](const Node& n, const uint8_t* recs) {
    if (!measured) return;
    const double s = n.point_count ? NodeSpacing(g, n.key, recs, n.point_count, L.bytes) : 0.0;
    if (!(s == n.spacing)) {
      char b[160];
      std::snprintf(b, sizeof b, ": stored spacing %.9g m differs from its points' %.9g m",
                    n.spacing, s);
      problem("node " + ToString(n.key) + b);
    }
  };

  // Pack files.
  std::map<uint32_t, int> fds;
  std::map<uint32_t, uint64_t> committed;
  for (const auto& p : m.packs) {
    std::string path = dir + "/" + PackName(p.index);
    committed[p.index] = p.bytes;
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
      problem(path + ": cannot open: " + std::strerror(errno));
      continue;
    }
    struct stat st {};
    if (::fstat(fd, &st) == 0 && uint64_t(st.st_size) < p.bytes)
      problem(path + ": holds " + std::to_string(st.st_size) + " bytes, fewer than the " +
              std::to_string(p.bytes) + " committed");
    fds[p.index] = fd;
  }

  // Every node: location, size, checksum, containment and tight bounds of its points.
  uint64_t total = 0, live = 0;
  std::vector<std::tuple<uint32_t, uint64_t, uint64_t, size_t>> extents;
  for (size_t i = 0; i < nodes.size(); ++i) {
    const Node& n = nodes[i];
    std::string where = "node " + ToString(n.key);
    total += n.point_count;
    ++rep.nodes_checked;
    if (n.bytes != n.point_count * L.bytes) {
      problem(where + ": claims " + std::to_string(n.point_count) + " points but " +
              std::to_string(n.bytes) + " bytes (records are " + std::to_string(L.bytes) +
              " bytes)");
      continue;
    }
    if (n.point_count > m.node_capacity && n.child_mask != 0)
      problem(where + ": an interior node holds " + std::to_string(n.point_count) +
              " points, more than the capacity " + std::to_string(m.node_capacity));
    if (n.point_count > m.node_capacity && n.key.level < g.log2)
      problem(where + ": holds " + std::to_string(n.point_count) +
              " points, more than the capacity " + std::to_string(m.node_capacity) +
              ", above the depth cap");
    if (n.bytes == 0) {
      check_spacing(n, nullptr);
      continue;
    }
    live += n.bytes;
    auto c = committed.find(n.file);
    if (c == committed.end()) {
      problem(where + ": refers to pack " + std::to_string(n.file) +
              " which the model does not list");
      continue;
    }
    if (n.offset > c->second || n.bytes > c->second - n.offset) {
      problem(where + ": bytes [" + std::to_string(n.offset) + ", " +
              std::to_string(n.offset + n.bytes) + ") lie outside the committed " +
              std::to_string(c->second) + " bytes of " + PackName(n.file));
      continue;
    }
    extents.emplace_back(n.file, n.offset, n.bytes, i);
    auto fd = fds.find(n.file);
    if (fd == fds.end()) continue;
    // Version 3: each block's checksum, so that a damaged block is named; then the node's.
    const std::string pack_path = dir + "/" + PackName(n.file);
    auto data = ReadNodeBytes(fd->second, n, pack_path, block_records == 0);
    if (!data.ok()) {
      problem(data.error().message);
      continue;
    }
    if (block_records > 0) {
      const std::vector<uint32_t> crcs =
          BlockChecksums::Of(data->data(), n.point_count, L.bytes, block_records);
      bool damaged = false;
      for (size_t b = 0; b < crcs.size() && b < n.block_crc.size(); ++b)
        if (crcs[b] != n.block_crc[b]) {
          const uint64_t r0 = uint64_t(b) * block_records;
          const uint64_t r1 = std::min<uint64_t>(r0 + block_records, n.point_count) - 1;
          char crc_text[64];
          std::snprintf(crc_text, sizeof crc_text, " (stored %08x, data %08x)", n.block_crc[b],
                        crcs[b]);
          problem(pack_path + ": " + where + ": block " + std::to_string(b) + " (records " +
                  std::to_string(r0) + ".." + std::to_string(r1) + "): checksum mismatch" +
                  crc_text);
          damaged = true;
          break;
        }
      if (damaged) continue;
      if (core::Crc32c(data->data(), data->size()) != n.checksum) {
        problem(pack_path + ": " + where + ": checksum mismatch (its blocks' checksums agree)");
        continue;
      }
    }
    IVec3 lo{INT64_MAX, INT64_MAX, INT64_MAX}, hi{INT64_MIN, INT64_MIN, INT64_MIN};
    uint64_t outside = 0;
    std::string first_outside;
    for (uint64_t k = 0; k < n.point_count; ++k) {
      const uint8_t* r = data->data() + k * L.bytes;
      IVec3 q = RecordLayout::Q(r);
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], q[a]);
        hi[a] = std::max(hi[a], q[a]);
      }
      if (!g.Contains(n.key, q)) {
        if (outside++ == 0) {
          core::Vec3d w = g.World(q);
          char b[160];
          std::snprintf(b, sizeof b, "(%.6f, %.6f, %.6f)", w.x, w.y, w.z);
          first_outside = "point " + std::to_string(k) + " " + b;
        }
      }
      if (L.attributes & io::kScanIndex) {
        uint16_t s;
        std::memcpy(&s, r + L.scan, 2);
        if (s >= m.scans.size() && !m.scans.empty()) {
          if (outside == 0 && first_outside.empty())
            first_outside = "point " + std::to_string(k) + " has scan index " + std::to_string(s) +
                            " but the model lists " + std::to_string(m.scans.size()) + " scans";
        }
      }
    }
    rep.points_checked += n.point_count;
    check_spacing(n, data->data());
    AddRecordIntensities(L, data->data(), size_t(n.point_count), intensities);
    if (outside)
      problem(where + ": " + std::to_string(outside) +
              " points lie outside the node's box (first: " + first_outside + ")");
    else if (!first_outside.empty())
      problem(where + ": " + first_outside);
    core::Box3d t(g.World(lo), g.World(hi));
    if (!(t == n.tight)) problem(where + ": stored tight bounds differ from its points' bounds");
    if (progress) progress({"verifying", i + 1, nodes.size(), "nodes"});
  }
  if (total != m.total_points)
    problem("nodes hold " + std::to_string(total) + " points but " + kMetadataFile + " says " +
            std::to_string(m.total_points));
  if (measured && (m.attributes & io::kIntensity)) {
    IntensityHistogram stored;
    AddIntensityStats(m, stored);
    const auto [lo, hi] = intensities.Range();
    if (!m.has_intensity_range)
      problem(std::string(kMetadataFile) +
              ": the model stores intensity but has no intensity_range");
    else if (!(stored == intensities))
      problem(std::string(kMetadataFile) +
              ": intensity_histogram differs from the stored intensities");
    else if (!(lo == m.intensity_low && hi == m.intensity_high))
      problem(std::string(kMetadataFile) +
              ": intensity_range differs from its histogram's percentiles");
  }
  if (!nodes.empty() && nodes[0].subtree_points != m.total_points)
    problem("the root's subtree count " + std::to_string(nodes[0].subtree_points) +
            " differs from total_points " + std::to_string(m.total_points));
  // No two nodes may share bytes.
  std::sort(extents.begin(), extents.end());
  for (size_t k = 1; k < extents.size(); ++k) {
    auto [f0, o0, b0, i0] = extents[k - 1];
    auto [f1, o1, b1, i1] = extents[k];
    if (f0 == f1 && o0 + b0 > o1)
      problem("nodes " + ToString(nodes[i0].key) + " and " + ToString(nodes[i1].key) +
              " overlap in " + PackName(f0));
  }
  uint64_t pack_total = 0;
  for (const auto& p : m.packs) pack_total += p.bytes;
  if (live + m.garbage_bytes != pack_total)
    problem("pack bytes (" + std::to_string(pack_total) + ") are not live node bytes (" +
            std::to_string(live) + ") plus garbage_bytes (" + std::to_string(m.garbage_bytes) +
            ")");
  for (auto& [i, fd] : fds) ::close(fd);
  return rep;
}

}  // namespace pw::octree
