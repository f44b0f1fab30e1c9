// Internal to pw::render: GLSL text shared by the GL backends. It mirrors raster.h line for
// line (same operations, same order, `precise` so that nothing is fused or reordered).
#pragma once

namespace pw::render::detail {

// uniform int u_mode; uniform uint u_flags; uniform float u_elev_a, u_elev_b; uniform vec3 u_light;
// uniform uint u_ramp[256]; uniform float u_ilo, u_iscale (intensity stretch); and
// uint pw_color(vec3 local, uvec3 rgb16, uint rgba8, float intensity, vec3 normal)
extern const char* const kGlslColor;
// uniform mat4 u_T; struct PwProj { float xw, yw, inv; uint depth; bool keep; };
// PwProj pw_project(vec3 p); int pw_splat_start(float v, int n);
// int pw_adaptive_splat(float k, float inv, int max); bool pw_round_covers(int i, int j, int n)
extern const char* const kGlslProject;

// Attribute flags of a batch (u_flags).
inline constexpr unsigned kHasRgb16 = 1, kHasRgba8 = 2, kHasIntensity = 4, kHasNormal = 8;

}  // namespace pw::render::detail
