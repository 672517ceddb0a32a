#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"
// World-space position rebuilt from depth (the G-buffer holds none); 0 where nothing was drawn.
layout(set = 1, binding = 0) uniform sampler2D g_depth;
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_position;

void main() {
  float depth = texelFetch(g_depth, ivec2(gl_FragCoord.xy), 0).r;
  vec3 p = depth > 0.0 ? world_position(gl_FragCoord.xy * frame.viewport.zw, depth) : vec3(0.0);
  o_position = vec4(finite_or_zero(p), depth > 0.0 ? 1.0 : 0.0);
}
