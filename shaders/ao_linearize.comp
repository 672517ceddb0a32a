#version 460
#extension GL_GOOGLE_include_directive : require
// View z of the G-buffer depth at the AO resolution (the frame's, or every other texel of it),
// 0 where nothing was drawn: the AO passes then read one float per sample, no depth-format
// fetch and no division (as HBAO+ linearizes first).
#include "ao.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(constant_id = 0) const int STRIDE = 1;  // 1: full resolution, 2: half
layout(set = 1, binding = 0) uniform sampler2D g_depth;
layout(set = 1, binding = 1, r32f) uniform writeonly image2D view_z;

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= ao.extent.x || px.y >= ao.extent.y) return;
  ivec2 src = min(px * STRIDE, ao.extent.zw - 1);
  float d = texelFetch(g_depth, src, 0).r;
  float z = d > 0.0 ? view_z_from_depth(d) : 0.0;
  imageStore(view_z, px, vec4(isnan(z) || isinf(z) ? 0.0 : z));
}
