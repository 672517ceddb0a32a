// Shared by the AO passes (renderer/effects/ao.cpp): view-space positions and normals from the
// G-buffer, the 4x4 dither, and the push constants.
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"

layout(push_constant) uniform AoPush {
  vec4 params;   // x: radius (world units), y: strength, z: sin of the bias angle, w: AO texel to frame texel (1 or 2)
  ivec4 extent;  // xy: the AO images' size (the frame's, or half of it), zw: the frame's size
} ao;

// The view-space position of AO texel `px` whose view z is `z`: the frame texel it was taken from
// (ao_linearize.comp: px * stride), x and y by inverting the projection's x and y rows at that z.
vec3 view_position_z(ivec2 px, float z) {
  vec2 ndc = (vec2(px * int(ao.params.w)) + 0.5) / vec2(ao.extent.zw) * 2.0 - 1.0;
  mat4 P = frame.proj;
  float w = frame.camera_pos.w > 0.5 ? 1.0 : -z;  // orthographic or perspective clip w
  vec2 xy = (ndc * w - vec2(P[2][0], P[2][1]) * z - vec2(P[3][0], P[3][1])) / vec2(P[0][0], P[1][1]);
  return vec3(xy, z);
}

vec3 view_normal(vec2 encoded) {
  vec3 n = mat3(frame.view) * decode_normal(encoded);
  float l = length(n);
  return l > 1e-6 ? n / l : vec3(0.0, 0.0, 1.0);  // a zero normal faces the camera
}

// 4x4 ordered dither (Bayer), tiled 1:1 over the screen: 16 values in [0, 1).
float dither4(ivec2 px, int permutation) {
  const int bayer[16] = int[16](0, 8, 2, 10, 12, 4, 14, 6, 3, 11, 1, 9, 15, 7, 13, 5);
  int i = (px.x & 3) + 4 * (px.y & 3);
  return float(bayer[(i * (1 + 2 * permutation) + 5 * permutation) & 15]) / 16.0;
}

// How many pixels a world-space length at view depth z spans.
float pixels_per_unit(float view_z) {
  float scale = abs(frame.proj[1][1]) * 0.5 * float(ao.extent.y);
  return frame.camera_pos.w > 0.5 ? scale : scale / max(-view_z, 1e-20);
}

// The falloff every rung and the reference share: 1 at the point, 0 at the radius.
float falloff(float dist2, float radius2) { return clamp(1.0 - dist2 / radius2, 0.0, 1.0); }
