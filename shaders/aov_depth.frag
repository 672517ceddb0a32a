#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "reconstruct.glsl"
// Linear depth along the camera's view axis, in meters (-z_view); 0 where nothing was drawn.
layout(set = 1, binding = 0) uniform sampler2D g_depth;
layout(location = 0) in vec2 v_uv;
layout(location = 0) out float o_depth;

void main() {
  float depth = texelFetch(g_depth, ivec2(gl_FragCoord.xy), 0).r;
  float z = depth > 0.0 ? -view_z_from_depth(depth) : 0.0;
  o_depth = (isnan(z) || isinf(z)) ? 0.0 : z;
}
