#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
// The glow sprites over the HDR image (renderer/effects/glow.cpp): light added, coverage over,
// clamped to half float's largest value (the sprites are drawn apart, so their sum with a bright
// surface cannot overflow to Inf in the blend).
layout(set = 1, binding = 0) uniform sampler2D hdr;
layout(set = 1, binding = 1) uniform sampler2D sprites;
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec4 base = finite_premultiplied(texelFetch(hdr, p, 0));
  vec4 glow = finite_premultiplied(texelFetch(sprites, p, 0));
  o_color = vec4(min(base.rgb + glow.rgb, vec3(SR_HDR_MAX)), glow.a + base.a * (1.0 - glow.a));
}
