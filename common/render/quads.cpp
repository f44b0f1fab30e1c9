#include "render/quads.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <string>
#include <thread>

#include "raster/raster.h"
#include "render/raster.h"

namespace pw::render::detail {

namespace {

core::Vec3d D(const core::Vec3f& v) { return {double(v.x), double(v.y), double(v.z)}; }

}  // namespace

const uint8_t* QuadTexel(const QuadAtlas& atlas, double u, double v, int u0, int u1, int v0, int v1,
                         bool minified) {
  auto at = [&](int i, int j) {
    i = std::clamp(i, u0, u1);
    j = std::clamp(j, v0, v1);
    return &atlas.rgba[(size_t(j) * size_t(atlas.width) + size_t(i)) * 4];
  };
  const uint8_t* t = at(int(std::floor(u)), int(std::floor(v)));
  if (t[3] >= 128 || !minified) return t[3] >= 128 ? t : nullptr;
  const int i0 = int(std::floor(u - 0.5)), j0 = int(std::floor(v - 0.5));
  for (int k = 0; k < 4; ++k) {
    t = at(i0 + (k & 1), j0 + (k >> 1));
    if (t[3] >= 128) return t;
  }
  return nullptr;
}

std::array<QuadVertex, 4> QuadVertices(const DrawQuad& q, const core::Vec3d& eye_local,
                                       double grow) {
  const core::Vec3d c0 = D(q.corner[0]), c1 = D(q.corner[1]), c3 = D(q.corner[3]);
  const core::Vec3d A = c1 - c0, B = c3 - c0;
  const double la = core::Norm(A), lb = core::Norm(B);
  const double W = double(q.tex_max[0]) - double(q.tex_min[0]);
  const double H = double(q.tex_max[1]) - double(q.tex_min[1]);
  const core::Vec3d ah = la > 0 ? A / la : core::Vec3d{}, bh = lb > 0 ? B / lb : core::Vec3d{};
  // Texels per world unit along each axis (the texture's pitch).
  const double ta = la > 0 ? W / la : 0, tb = lb > 0 ? H / lb : 0;
  const core::Vec3d C = c0 + A * 0.5 + B * 0.5;
  const core::Vec3d HA = A * 0.5 + ah * grow, HB = B * 0.5 + bh * grow;
  core::Vec3d n = core::Cross(A, B);
  const double nn = core::Norm(n);
  double tilt_k = 0;  // displacement along n per unit of t.r
  core::Vec3d t;
  if (grow > 0 && nn > 0) {
    n = n / nn;
    core::Vec3d e = eye_local - C;
    const double ne = core::Norm(e);
    if (ne > 0) {
      e = e / ne;
      if (core::Dot(n, e) < 0) n = -n;
      t = e - n * core::Dot(e, n);
      const double den = std::fabs(core::Dot(t, HA)) + std::fabs(core::Dot(t, HB));
      if (den > 0) tilt_k = -grow * core::Norm(t) / den;
    }
  }
  static constexpr double kSign[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
  std::array<QuadVertex, 4> out;
  for (int i = 0; i < 4; ++i) {
    const double sa = kSign[i][0], sb = kSign[i][1];
    const core::Vec3d r = HA * sa + HB * sb;
    QuadVertex& v = out[size_t(i)];
    v.p = C + r + n * (tilt_k * core::Dot(t, r));
    v.u = (sa < 0 ? double(q.tex_min[0]) : double(q.tex_max[0])) + sa * grow * ta;
    v.v = (sb < 0 ? double(q.tex_min[1]) : double(q.tex_max[1])) + sb * grow * tb;
  }
  return out;
}

core::Status ValidateQuads(const QuadBatch& b, const char* backend) {
  const std::string where = std::string(backend) + ": quad batch " + std::to_string(b.id);
  if (b.id == 0) return core::Fail(backend, ": quad batch id 0 is reserved for the background");
  if (!core::IsFinite(b.origin)) return core::Fail(where, ": origin is not finite");
  if (!(std::isfinite(b.grow) && b.grow >= 0))
    return core::Fail(where, ": crack-hiding size is not a finite value >= 0");
  if (b.quads.empty()) return core::Ok();
  const QuadAtlas& a = b.atlas;
  if (a.key == 0) return core::Fail(where, ": atlas key 0 is reserved");
  if (a.width < 1 || a.height < 1 || a.width > 65535 || a.height > 65535 ||
      a.rgba.size() != size_t(a.width) * size_t(a.height) * 4)
    return core::Fail(where, ": atlas ", std::to_string(a.width), "x", std::to_string(a.height),
                      " does not match its ", std::to_string(a.rgba.size()), " bytes");
  for (size_t i = 0; i < b.quads.size(); ++i) {
    const DrawQuad& q = b.quads[i];
    if (q.tex_min[0] >= q.tex_max[0] || q.tex_min[1] >= q.tex_max[1] || q.tex_max[0] > a.width ||
        q.tex_max[1] > a.height)
      return core::Fail(where, ": quad ", std::to_string(i), ": texels [",
                        std::to_string(q.tex_min[0]), ",", std::to_string(q.tex_max[0]), ") x [",
                        std::to_string(q.tex_min[1]), ",", std::to_string(q.tex_max[1]),
                        ") are empty or outside the atlas");
    for (const core::Vec3f& c : q.corner)
      if (!std::isfinite(c.x) || !std::isfinite(c.y) || !std::isfinite(c.z))
        return core::Fail(where, ": quad ", std::to_string(i), ": a corner is not finite");
  }
  return core::Ok();
}

void QuadRasterizer::Begin(const FrameParams& f) {
  frame_ = f;
  records_.clear();
  quads_ = 0;
}

void QuadRasterizer::Add(const QuadBatch& b) {
  if (b.quads.empty()) return;
  records_.push_back({b, quads_});
  quads_ += b.quads.size();
}

void QuadRasterizer::Run(int threads) {
  const int w = frame_.width, h = frame_.height;
  const size_t px = size_t(w) * size_t(h);
  key_.assign(px, kNoQuad);
  color_.assign(px, 0);
  id_.assign(px, 0);
  if (quads_ == 0) return;
  // The camera of pw::raster (x right, y down, z forward; pixel centres at integers) for this
  // frame: the batch projection is glFrustum-like, so fx = P00 W/2, cx = (1 - P02) W/2 - 1/2,
  // fy = P11 H/2, cy = (1 + P12) H/2 - 1/2 (of the canvas on a wall tile, then shifted to the
  // tile). Positions are taken relative to the eye in double (t = 0).
  const bool canvas = HasCanvas(frame_);
  const core::Mat4d& P = canvas ? frame_.canvas_projection : frame_.projection;
  const double cw = canvas ? frame_.canvas_width : w, ch = canvas ? frame_.canvas_height : h;
  raster::Camera cam;
  cam.width = w;
  cam.height = h;
  cam.fx = P[0] * cw / 2;
  cam.fy = P[5] * ch / 2;
  cam.cx = (1 - P[8]) * cw / 2 - 0.5;
  cam.cy = (1 + P[9]) * ch / 2 - 0.5;
  if (canvas) {
    cam.cx -= frame_.canvas_x;
    cam.cy -= ch - frame_.canvas_y - h;
  }
  const core::Mat4d& V = frame_.view_rotation;
  for (int c = 0; c < 3; ++c) {
    cam.R[size_t(c)] = V[size_t(c) * 4];
    cam.R[3 + size_t(c)] = -V[size_t(c) * 4 + 1];
    cam.R[6 + size_t(c)] = -V[size_t(c) * 4 + 2];
  }
  const double near = std::fabs(P[10] - 1) > 0 ? P[14] / (P[10] - 1) : 0;
  const double far = std::fabs(P[10] + 1) > 0 ? P[14] / (P[10] + 1) : 0;
  cam.near_plane = near > 0 && std::isfinite(near) ? near : 1e-6;
  const double far_limit = far > 0 && std::isfinite(far) ? far : HUGE_VAL;

  const int nt = std::clamp(threads, 1, 64);
  if (thread_key_.size() != size_t(nt)) {
    thread_key_.assign(size_t(nt), {});
    thread_color_.assign(size_t(nt), {});
  }
  auto work = [&](int k) {
    std::vector<uint64_t>& tk = thread_key_[size_t(k)];
    std::vector<uint32_t>& tc = thread_color_[size_t(k)];
    tk.assign(px, kNoQuad);
    tc.resize(px);
    const uint64_t lo = quads_ * uint64_t(k) / uint64_t(nt),
                   hi = quads_ * uint64_t(k + 1) / uint64_t(nt);
    raster::Options ro;
    for (const Record& r : records_) {
      const uint64_t a = std::max(lo, r.first), b = std::min(hi, r.first + r.batch.quads.size());
      if (a >= b) continue;
      const core::Vec3d rel = r.batch.origin - frame_.eye;
      const core::Vec3d eye_local = frame_.eye - r.batch.origin;
      const QuadAtlas& atlas = r.batch.atlas;
      for (uint64_t qi = a; qi < b; ++qi) {
        const DrawQuad& q = r.batch.quads[size_t(qi - r.first)];
        const auto v = QuadVertices(q, eye_local, r.batch.grow);
        const core::Vec3f &qa = q.corner[0], &qb = q.corner[1];
        const double la = core::Norm(D(qb) - D(qa));
        const double texels_per_unit = la > 0 ? (double(q.tex_max[0]) - q.tex_min[0]) / la : 0;
        const int u0 = q.tex_min[0], u1 = q.tex_max[0] - 1, v0 = q.tex_min[1],
                  v1 = q.tex_max[1] - 1;
        static constexpr int kTri[2][3] = {{0, 1, 2}, {0, 2, 3}};
        for (const auto& tri : kTri) {
          const QuadVertex &A = v[size_t(tri[0])], &B = v[size_t(tri[1])], &C = v[size_t(tri[2])];
          raster::RasterizeTriangle(
              cam, rel + A.p, rel + B.p, rel + C.p, ro, [&](const raster::Fragment& f) {
                if (f.z > far_limit) return;
                const double u = f.b[0] * A.u + f.b[1] * B.u + f.b[2] * C.u;
                const double vv = f.b[0] * A.v + f.b[1] * B.v + f.b[2] * C.v;
                const uint8_t* t =
                    QuadTexel(atlas, u, vv, u0, u1, v0, v1, f.z * texels_per_unit >= cam.fy);
                if (!t) return;  // alpha cut-out
                const uint64_t key = (uint64_t(std::bit_cast<uint32_t>(float(f.z))) << 32) | qi;
                const size_t p = size_t(h - 1 - f.y) * size_t(w) + size_t(f.x);
                if (key < tk[p]) {
                  tk[p] = key;
                  tc[p] = uint32_t(t[0]) | uint32_t(t[1]) << 8 | uint32_t(t[2]) << 16 | 0xFF000000u;
                }
              });
        }
      }
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < nt; ++k) pool.emplace_back(work, k);
  work(0);
  for (auto& t : pool) t.join();
  std::vector<uint64_t> firsts(records_.size());
  for (size_t i = 0; i < records_.size(); ++i) firsts[i] = records_[i].first;
  for (size_t p = 0; p < px; ++p) {
    int best = 0;
    for (int k = 1; k < nt; ++k)
      if (thread_key_[size_t(k)][p] < thread_key_[size_t(best)][p]) best = k;
    const uint64_t key = thread_key_[size_t(best)][p];
    if (key == kNoQuad) continue;
    key_[p] = key;
    color_[p] = thread_color_[size_t(best)][p];
    const uint64_t qi = key & 0xFFFFFFFFull;
    const size_t r =
        size_t(std::upper_bound(firsts.begin(), firsts.end(), qi) - firsts.begin()) - 1;
    id_[p] = records_[r].batch.id;
  }
  records_.clear();
}

}  // namespace pw::render::detail
