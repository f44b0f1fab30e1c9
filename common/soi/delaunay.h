// The 2-D Delaunay triangulation of viewpoints (the only file that includes CGAL: exact
// predicates, so nearly collinear capture rows and co-circular grids never break it). Sites carry
// an integer id; the image tree removes sites as it collapses edges, and reconstruction locates
// the triangle around a novel viewpoint. docs/algorithms.md section 8.
#pragma once

#include <array>
#include <memory>
#include <utility>
#include <vector>

namespace pw::soi {

// The sites that surround a point and their barycentric weights: count 3 inside the hull, 2 on
// (or clamped to) a hull edge or the segment of collinear sites, 1 at a lone site, 0 when empty.
// Weights are >= 0 and sum to 1; unused entries have id -1 and weight 0.
struct Location {
  int count = 0;
  std::array<int, 3> id{-1, -1, -1};
  std::array<double, 3> weight{0, 0, 0};
  bool clamped = false;  // the point lay outside the hull and was moved to its nearest hull point
};

class Delaunay {
 public:
  Delaunay();
  ~Delaunay();
  Delaunay(const Delaunay&) = delete;
  Delaunay& operator=(const Delaunay&) = delete;

  // Adds a site; false (and nothing added) when a site already sits at exactly this position or
  // the id is already used.
  bool Insert(double x, double y, int id);
  // Removes the site with this id (no-op when absent) and re-triangulates the hole.
  void Remove(int id);
  bool Contains(int id) const;
  size_t size() const;
  int dimension() const;  // -1 empty, 0 one site, 1 collinear sites, 2 a proper triangulation
  // Ids of the sites joined to `id` by an edge.
  std::vector<int> Neighbours(int id) const;
  // Every edge once, as (smaller id, larger id).
  std::vector<std::pair<int, int>> Edges() const;
  // Triangles as id triples (counter-clockwise).
  std::vector<std::array<int, 3>> Triangles() const;
  Location Locate(double x, double y) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Barycentric weights of p in triangle (a, b, c), clamped to >= 0 and renormalised so they sum to
// 1 (exactly (1, 0, 0) at a, 0 for c on edge ab); a degenerate triangle gives the nearest vertex.
std::array<double, 3> Barycentric(const std::array<double, 2>& a, const std::array<double, 2>& b,
                                  const std::array<double, 2>& c, const std::array<double, 2>& p);

}  // namespace pw::soi
