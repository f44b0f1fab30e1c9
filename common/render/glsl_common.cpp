#include "render/glsl_common.h"

namespace pw::render::detail {

const char* const kGlslColor = R"(
uniform int u_mode;
uniform uint u_flags;
uniform float u_elev_a;
uniform float u_elev_b;
uniform vec3 u_light;
uniform uint u_ramp[256];
uniform float u_ilo;
uniform float u_iscale;
uniform uint u_rgb_mul;

uint pw_unorm8(float v) {
  precise float c = v > 0.0 ? min(v, 1.0) : 0.0;
  precise float s = c * 255.0 + 0.5;
  return uint(s);
}
uint pw_pack(uint r, uint g, uint b, uint a) { return r | (g << 8) | (b << 16) | (a << 24); }
uint pw_rgb16to8(uint v) { return (v * 255u + 32767u) / 65535u; }
uint pw_grey(float inten) {
  precise float t = (inten - u_ilo) * u_iscale;
  uint g = pw_unorm8(t);
  return pw_pack(g, g, g, 255u);
}
uint pw_base(uvec3 c16, uint c8, float inten) {
  if ((u_flags & 1u) != 0u) {
    uvec3 c = min(c16 * u_rgb_mul, uvec3(65535u));
    return pw_pack(pw_rgb16to8(c.x), pw_rgb16to8(c.y), pw_rgb16to8(c.z), 255u);
  }
  if ((u_flags & 2u) != 0u) return c8 | 0xFF000000u;
  if ((u_flags & 4u) != 0u) return pw_grey(inten);
  return 0xFFFFFFFFu;
}
uint pw_shade(uint c, float f) {
  precise float s = float(c) * f + 0.5;
  return uint(s);
}
uint pw_color(vec3 p, uvec3 c16, uint c8, float inten, vec3 n) {
  if (u_mode == 0) return pw_base(c16, c8, inten);
  if (u_mode == 1) {
    if ((u_flags & 4u) != 0u) return pw_grey(inten);
    return pw_base(c16, c8, inten);
  }
  if (u_mode == 2) {
    precise float t = p.z * u_elev_a + u_elev_b;
    return u_ramp[pw_unorm8(t)];
  }
  uint c = pw_base(c16, c8, inten);
  if ((u_flags & 8u) == 0u) return c;
  precise float d = abs(n.x * u_light.x + n.y * u_light.y + n.z * u_light.z);
  precise float f = 0.25 + 0.75 * min(d, 1.0);
  return pw_pack(pw_shade(c & 255u, f), pw_shade((c >> 8) & 255u, f), pw_shade((c >> 16) & 255u, f), 255u);
}
)";

const char* const kGlslProject = R"(
uniform mat4 u_T;
struct PwProj { float xw; float yw; float inv; uint depth; bool keep; };
PwProj pw_project(vec3 p) {
  precise float cx = u_T[0][0] * p.x + u_T[1][0] * p.y + u_T[2][0] * p.z + u_T[3][0];
  precise float cy = u_T[0][1] * p.x + u_T[1][1] * p.y + u_T[2][1] * p.z + u_T[3][1];
  precise float cz = u_T[0][2] * p.x + u_T[1][2] * p.y + u_T[2][2] * p.z + u_T[3][2];
  precise float cw = u_T[0][3] * p.x + u_T[1][3] * p.y + u_T[2][3] * p.z + u_T[3][3];
  precise float inv = 1.0 / cw;
  precise float xw = cx * inv;
  precise float yw = cy * inv;
  PwProj r;
  r.xw = xw;
  r.yw = yw;
  r.inv = inv;
  r.depth = floatBitsToUint(cw);
  r.keep = cw > 0.0 && cz >= -cw && cz <= cw;
  return r;
}
int pw_adaptive_splat(float k, float inv, int maxn) {
  precise float s = k * inv;
  if (!(s >= 1.0)) return 1;
  if (s >= float(maxn)) return maxn;
  precise float h = s + 0.5;
  return int(h);
}
bool pw_round_covers(int i, int j, int n) {
  int a = 2 * i - n + 1, b = 2 * j - n + 1;
  return a * a + b * b <= n * n;
}
int pw_splat_start(float v, int n) {
  if ((n & 1) != 0) return int(floor(v)) - (n - 1) / 2;
  precise float h = v + 0.5;
  return int(floor(h)) - n / 2;
}
)";

}  // namespace pw::render::detail
