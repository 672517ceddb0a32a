#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
// One step up the bloom chain (renderer/effects/bloom.cpp): the level below, upsampled with a 3x3
// tent (Jimenez 2014), averaged with this level's downsampled image. Both keep the mean, so their
// average does: the chain's energy is that of the frame. At the frame's size (the last step) the
// bloom is mixed into the HDR image by bloom_strength instead.
layout(set = 1, binding = 0) uniform sampler2D level;  // this level, down the chain (or the HDR image)
layout(set = 1, binding = 1) uniform sampler2D below;  // the level below, up the chain
layout(constant_id = 0) const int LAST = 0;             // 1: this level is the HDR image
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;

vec4 tap(vec2 offset, vec2 texel) { return finite_premultiplied(textureLod(below, v_uv + offset * texel, 0.0)); }

void main() {
  vec2 t = 1.0 / vec2(textureSize(below, 0));
  vec4 up = tap(vec2(0, 0), t) * 4.0;
  up += (tap(vec2(0, 1), t) + tap(vec2(1, 0), t) + tap(vec2(0, -1), t) + tap(vec2(-1, 0), t)) * 2.0;
  up += tap(vec2(1, 1), t) + tap(vec2(-1, 1), t) + tap(vec2(1, -1), t) + tap(vec2(-1, -1), t);
  up *= 1.0 / 16.0;
  if (LAST == 0) {
    vec4 c = 0.5 * (finite_premultiplied(textureLod(level, v_uv, 0.0)) + up);
    o_color = vec4(min(c.rgb, vec3(SR_HDR_MAX)), c.a);
    return;
  }
  // The HDR image is premultiplied: colour and alpha are mixed alike. frame.bloom.x: its strength.
  vec4 c = mix(finite_premultiplied(texelFetch(level, ivec2(gl_FragCoord.xy), 0)), up, clamp(frame.bloom.x, 0.0, 1.0));
  o_color = vec4(min(c.rgb, vec3(SR_HDR_MAX)), clamp(c.a, 0.0, 1.0));
}
