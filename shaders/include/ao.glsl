// Shared by the AO passes (renderer/effects/ao.cpp): view-space positions and normals from the
// G-buffer, the 4x4 dither, and the push constants.
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"

layout(push_constant) uniform AoPush {
  vec4 params;   // x: radius (world units), y: strength, z: sin of the bias angle, w: unused
  ivec4 extent;  // xy: the frame's size
} ao;

// The G-buffer texel's view-space position (depth > 0: something was drawn).
vec3 view_position(ivec2 px, float depth) {
  vec2 uv = (vec2(px) + 0.5) * frame.viewport.zw;
  return (frame.view * vec4(world_position(uv, depth), 1.0)).xyz;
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
