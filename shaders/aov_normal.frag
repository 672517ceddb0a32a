#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
// World-space unit normal from the G-buffer's octahedral encoding; 0 where nothing was drawn.
layout(set = 1, binding = 0) uniform sampler2D g_depth;
layout(set = 1, binding = 1) uniform sampler2D g_normal;
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_normal;

void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  bool hit = texelFetch(g_depth, px, 0).r > 0.0;
  o_normal = hit ? vec4(decode_normal(texelFetch(g_normal, px, 0).xy), 1.0) : vec4(0.0);
}
