#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
// One step down the bloom chain (renderer/effects/bloom.cpp): half the size, with the 13-tap
// filter of Jimenez, "Next Generation Post Processing in Call of Duty: Advanced Warfare"
// (SIGGRAPH 2014): five overlapping 4x4 boxes, read as 13 bilinear taps. Its weights sum to 1,
// so the image's mean, its energy, is kept. No threshold: every pixel blooms.
layout(set = 1, binding = 0) uniform sampler2D src;
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;

// Premultiplied colour and alpha filtered alike (alpha 1 for an opaque frame).
vec4 tap(vec2 offset, vec2 texel) { return finite_premultiplied(textureLod(src, v_uv + offset * texel, 0.0)); }

void main() {
  vec2 t = 1.0 / vec2(textureSize(src, 0));
  vec4 c = tap(vec2(0, 0), t) * 0.125;
  c += (tap(vec2(-2, 2), t) + tap(vec2(2, 2), t) + tap(vec2(-2, -2), t) + tap(vec2(2, -2), t)) * 0.03125;
  c += (tap(vec2(0, 2), t) + tap(vec2(-2, 0), t) + tap(vec2(2, 0), t) + tap(vec2(0, -2), t)) * 0.0625;
  c += (tap(vec2(-1, 1), t) + tap(vec2(1, 1), t) + tap(vec2(-1, -1), t) + tap(vec2(1, -1), t)) * 0.125;
  o_color = vec4(min(c.rgb, vec3(SR_HDR_MAX)), c.a);
}
