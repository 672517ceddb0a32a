// Shared by the AO passes (renderer/effects/ao.cpp): view-space positions and normals from the
// G-buffer, the 4x4 dither, and the push constants.
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"

layout(push_constant) uniform AoPush {
  vec4 params;   // x: radius (world units), y: strength, z: sin of the bias angle, w: AO texel to frame texel (1 or 2)
  ivec4 extent;  // xy: the AO images' size (the frame's, or half of it), zw: the frame's size
} ao;

vec3 view_normal(vec2 encoded) {
  vec3 n = mat3(frame.view) * decode_normal(encoded);
  float l = length(n);
  return l > 1e-6 ? n / l : vec3(0.0, 0.0, 1.0);  // a zero normal faces the camera
}

// The view-space position of AO texel q (taken from frame texel q * stride, ao_linearize.comp)
// whose view z is z: the projection's x and y rows inverted at that z, folded into
// z * (a * q + b) + (c * q + d) so that a march pays four multiply-adds per sample.
struct ViewXY { vec2 a, b, c, d; };
ViewXY view_xy_coefficients() {
  mat4 P = frame.proj;
  vec2 diag = vec2(P[0][0], P[1][1]), shear = vec2(P[2][0], P[2][1]), offset = vec2(P[3][0], P[3][1]);
  vec2 k = 2.0 * ao.params.w / vec2(ao.extent.zw), m = 1.0 / vec2(ao.extent.zw) - 1.0;  // ndc = k q + m
  if (frame.camera_pos.w > 0.5)  // orthographic: clip w is 1
    return ViewXY(vec2(0.0), -shear / diag, k / diag, (m - offset) / diag);
  return ViewXY(-k / diag, (-m - shear) / diag, vec2(0.0), -offset / diag);
}
vec3 view_position(ViewXY c, vec2 q, float z) { return vec3(z * (c.a * q + c.b) + (c.c * q + c.d), z); }

// 4x4 ordered dither (Bayer), tiled 1:1 over the screen: 16 values in [0, 1).
float dither4(ivec2 px, int permutation) {
  const int bayer[16] = int[16](0, 8, 2, 10, 12, 4, 14, 6, 3, 11, 1, 9, 15, 7, 13, 5);
  int i = (px.x & 3) + 4 * (px.y & 3);
  // Each jittered sample of a frame (frame.shading.z) shifts the pattern by the golden ratio, so
  // that accumulated samples average over rotations instead of repeating one.
  return fract(float(bayer[(i * (1 + 2 * permutation) + 5 * permutation) & 15]) / 16.0 + 0.61803399 * float(frame.shading.z));
}

// How many pixels a world-space length at view depth z spans.
float pixels_per_unit(float view_z) {
  float scale = abs(frame.proj[1][1]) * 0.5 * float(ao.extent.y);
  return frame.camera_pos.w > 0.5 ? scale : scale / max(-view_z, 1e-20);
}

// The falloff every rung and the reference share: 1 at the point, 0 at the radius.
float falloff(float dist2, float radius2) { return clamp(1.0 - dist2 / radius2, 0.0, 1.0); }
