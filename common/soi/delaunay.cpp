#include "soi/delaunay.h"

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace pw::soi {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<int, Kernel>;
using Tds = CGAL::Triangulation_data_structure_2<Vb>;
using Dt = CGAL::Delaunay_triangulation_2<Kernel, Tds>;
using P2 = std::array<double, 2>;

double Cross(const P2& o, const P2& a, const P2& b) {
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

P2 ToP2(const Dt::Point& p) { return {p.x(), p.y()}; }

// Nearest point of segment ab to p as the parameter t in [0, 1] and its squared distance.
std::pair<double, double> NearestOnSegment(const P2& a, const P2& b, const P2& p) {
  const double dx = b[0] - a[0], dy = b[1] - a[1];
  const double len2 = dx * dx + dy * dy;
  double t = len2 > 0 ? ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const double qx = a[0] + t * dx - p[0], qy = a[1] + t * dy - p[1];
  return {t, qx * qx + qy * qy};
}

}  // namespace

std::array<double, 3> Barycentric(const P2& a, const P2& b, const P2& c, const P2& p) {
  const double area = Cross(a, b, c);
  if (!(std::abs(area) > 0) || !std::isfinite(area)) {
    const double da = std::hypot(p[0] - a[0], p[1] - a[1]);
    const double db = std::hypot(p[0] - b[0], p[1] - b[1]);
    const double dc = std::hypot(p[0] - c[0], p[1] - c[1]);
    if (da <= db && da <= dc) return {1, 0, 0};
    return db <= dc ? std::array<double, 3>{0, 1, 0} : std::array<double, 3>{0, 0, 1};
  }
  double wb = std::max(0.0, Cross(a, p, c) / area);
  double wc = std::max(0.0, Cross(a, b, p) / area);
  double wa = std::max(0.0, Cross(p, b, c) / area);
  const double s = wa + wb + wc;
  wa /= s;
  wb /= s;
  wc /= s;
  return {wa, wb, wc};
}

struct Delaunay::Impl {
  Dt dt;
  std::unordered_map<int, Dt::Vertex_handle> handles;
};

Delaunay::Delaunay() : impl_(std::make_unique<Impl>()) {}
Delaunay::~Delaunay() = default;

bool Delaunay::Insert(double x, double y, int id) {
  if (impl_->handles.count(id)) return false;
  const size_t before = impl_->dt.number_of_vertices();
  Dt::Vertex_handle v = impl_->dt.insert(Dt::Point(x, y));
  if (impl_->dt.number_of_vertices() == before) return false;  // an existing site at this point
  v->info() = id;
  impl_->handles[id] = v;
  return true;
}

void Delaunay::Remove(int id) {
  auto it = impl_->handles.find(id);
  if (it == impl_->handles.end()) return;
  impl_->dt.remove(it->second);
  impl_->handles.erase(it);
}

bool Delaunay::Contains(int id) const { return impl_->handles.count(id) != 0; }
size_t Delaunay::size() const { return impl_->dt.number_of_vertices(); }
int Delaunay::dimension() const {
  return impl_->dt.number_of_vertices() == 0 ? -1 : impl_->dt.dimension();
}

std::vector<int> Delaunay::Neighbours(int id) const {
  std::vector<int> out;
  auto it = impl_->handles.find(id);
  if (it == impl_->handles.end() || impl_->dt.dimension() < 1) return out;
  auto c = impl_->dt.incident_vertices(it->second), done = c;
  if (c == nullptr) return out;
  do {
    if (!impl_->dt.is_infinite(c)) out.push_back(c->info());
  } while (++c != done);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<std::pair<int, int>> Delaunay::Edges() const {
  std::vector<std::pair<int, int>> out;
  for (auto e = impl_->dt.finite_edges_begin(); e != impl_->dt.finite_edges_end(); ++e) {
    const int a = e->first->vertex(Dt::cw(e->second))->info();
    const int b = e->first->vertex(Dt::ccw(e->second))->info();
    out.emplace_back(std::min(a, b), std::max(a, b));
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::array<int, 3>> Delaunay::Triangles() const {
  std::vector<std::array<int, 3>> out;
  if (impl_->dt.dimension() < 2) return out;
  for (auto f = impl_->dt.finite_faces_begin(); f != impl_->dt.finite_faces_end(); ++f)
    out.push_back({f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()});
  return out;
}

Location Delaunay::Locate(double x, double y) const {
  Location loc;
  const Dt& dt = impl_->dt;
  const P2 p{x, y};
  if (dt.number_of_vertices() == 0) return loc;
  if (dt.number_of_vertices() == 1 || dt.dimension() == 0) {
    loc.count = 1;
    loc.id[0] = dt.finite_vertices_begin()->info();
    loc.weight[0] = 1;
    loc.clamped = !(dt.finite_vertices_begin()->point() == Dt::Point(x, y));
    return loc;
  }
  if (dt.dimension() == 2 && std::isfinite(x) && std::isfinite(y)) {
    Dt::Face_handle f = dt.locate(Dt::Point(x, y));
    if (f != nullptr && !dt.is_infinite(f)) {
      const auto w = Barycentric(ToP2(f->vertex(0)->point()), ToP2(f->vertex(1)->point()),
                                 ToP2(f->vertex(2)->point()), p);
      loc.count = 3;
      for (int i = 0; i < 3; ++i) {
        loc.id[i] = f->vertex(i)->info();
        loc.weight[i] = w[i];
      }
      return loc;
    }
  }
  // Outside the hull (or collinear sites): the nearest point on a hull edge / segment.
  double best = std::numeric_limits<double>::infinity(), best_t = 0;
  int ia = -1, ib = -1;
  auto consider = [&](Dt::Vertex_handle a, Dt::Vertex_handle b) {
    const auto [t, d2] = NearestOnSegment(ToP2(a->point()), ToP2(b->point()), p);
    if (d2 < best) {
      best = d2;
      best_t = t;
      ia = a->info();
      ib = b->info();
    }
  };
  if (dt.dimension() == 1) {
    for (auto e = dt.finite_edges_begin(); e != dt.finite_edges_end(); ++e)
      consider(e->first->vertex(Dt::cw(e->second)), e->first->vertex(Dt::ccw(e->second)));
  } else {
    auto c = dt.incident_faces(dt.infinite_vertex()), done = c;
    do {
      const int inf = c->index(dt.infinite_vertex());
      consider(c->vertex(Dt::ccw(inf)), c->vertex(Dt::cw(inf)));
    } while (++c != done);
  }
  if (ia < 0) {  // non-finite query: the first site
    loc.count = 1;
    loc.id[0] = dt.finite_vertices_begin()->info();
    loc.weight[0] = 1;
    loc.clamped = true;
    return loc;
  }
  loc.clamped = best > 0 || !std::isfinite(x) || !std::isfinite(y);
  if (best_t <= 0 || best_t >= 1) {
    loc.count = 1;
    loc.id[0] = best_t <= 0 ? ia : ib;
    loc.weight[0] = 1;
  } else {
    loc.count = 2;
    loc.id[0] = ia;
    loc.id[1] = ib;
    loc.weight[0] = 1 - best_t;
    loc.weight[1] = best_t;
  }
  return loc;
}

}  // namespace pw::soi
