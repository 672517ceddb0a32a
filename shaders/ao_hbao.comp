#version 460
#extension GL_GOOGLE_include_directive : require
// Normal-relative HBAO, as in David Lenaerts, "An alternative implementation for HBAO" (Der
// Schmale): horizons marched in DIRECTIONS screen directions of STEPS
// steps, elevation measured against the normal's tangent plane (sin = N.H/|H|, no trig),
// occlusion W * (sin_i - sin_{i-1}) added when a horizon rises, the t.h < 0 case taken as half
// occluded, 4x4 dither of the rotation and jitter of the start between the nearest neighbour and
// the first step. Runs at the frame's resolution or half of it, over linear view z
// (ao_linearize.comp); the depth-aware 4x4 blur follows (ao_blur.comp), then for half
// resolution the depth-aware upsampling (ao_upsample.comp).
#include "ao.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(constant_id = 0) const int DIRECTIONS = 8;
layout(constant_id = 1) const int STEPS = 6;
layout(constant_id = 2) const int STRIDE = 1;  // AO texel to G-buffer texel: 1 or 2
layout(set = 1, binding = 0, r32f) uniform readonly image2D view_z;
layout(set = 1, binding = 1) uniform sampler2D g_normal;
layout(set = 1, binding = 2, r32f) uniform writeonly image2D ao_raw;

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= ao.extent.x || px.y >= ao.extent.y) return;
  float z = imageLoad(view_z, px).r;
  if (z == 0.0) {  // nothing drawn
    imageStore(ao_raw, px, vec4(1.0));
    return;
  }
  ViewXY xy = view_xy_coefficients();
  vec3 P = view_position(xy, vec2(px), z);
  vec3 N = view_normal(texelFetch(g_normal, min(px * STRIDE, ao.extent.zw - 1), 0).xy);
  float radius = ao.params.x, radius2 = radius * radius;
  // At most the frame across: beyond it every step leaves the screen (and floor() of a huge float
  // is undefined).
  float radius_px = min(radius * pixels_per_unit(P.z), float(max(ao.extent.x, ao.extent.y)));
  if (!(radius_px >= 1.0)) {  // smaller than a pixel: nothing to march (also catches NaN)
    imageStore(ao_raw, px, vec4(1.0));
    return;
  }
  float step_px = radius_px / float(STEPS);
  float bias = ao.params.z, inv_radius2 = 1.0 / radius2;
  float rotation = dither4(px, 0) * 6.2831853 / float(DIRECTIONS);
  float jitter = dither4(px, 1) + 1.0 / 32.0;
  vec2 centre = vec2(px) + 0.5;
  // The directions by repeated rotation: one cos and sin per texel instead of one per direction.
  vec2 dir = vec2(cos(rotation), sin(rotation));
  const float turn = 6.2831853 / float(DIRECTIONS);
  const mat2 next = mat2(cos(turn), sin(turn), -sin(turn), cos(turn));
  float occlusion = 0.0;
  for (int d = 0; d < DIRECTIONS; ++d, dir = next * dir) {
    // The march's tangent: the screen direction in view space (y up) in N's tangent plane.
    vec3 D = vec3(dir.x, -dir.y, 0.0);
    vec3 T = D - N * dot(D, N);
    float max_sin = bias, occ = 0.0;
    vec2 at = centre + dir * mix(1.0, step_px, jitter), advance = dir * step_px;
    for (int s = 0; s < STEPS; ++s, at += advance) {
      ivec2 q = ivec2(floor(at));
      if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, ao.extent.xy))) break;
      float zq = imageLoad(view_z, q).r;
      if (zq == 0.0) continue;  // background occludes nothing
      vec3 H = view_position(xy, vec2(q), zq) - P;
      float l2 = dot(H, H);
      if (!(l2 < radius2) || l2 < 1e-20) continue;
      float s_h = dot(N, H) * inversesqrt(l2);
      if (s_h <= max_sin) continue;
      if (dot(T, H) < 0.0) {  // past the zenith: no data this way; half occluded
        occ = max(occ, 0.5 * (1.0 - bias));
        break;
      }
      occ += (1.0 - l2 * inv_radius2) * (s_h - max_sin);  // falloff(): l2 < radius2 here
      max_sin = s_h;
    }
    occlusion += occ;
  }
  float visibility = 1.0 - ao.params.y * occlusion / (float(DIRECTIONS) * (1.0 - bias));
  imageStore(ao_raw, px, vec4(clamp(visibility, 0.0, 1.0)));
}
