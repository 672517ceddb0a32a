#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
// The aa effect's resolve: the filtered sums of every sample over their weights, as the frame's
// HDR image (renderer/effects/aa.cpp).
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0) uniform sampler2D sum;
layout(set = 1, binding = 1) uniform sampler2D weight;
layout(set = 1, binding = 2, rgba16f) uniform writeonly image2D o_hdr;
layout(push_constant) uniform Push { ivec4 extent; } push;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= push.extent.x || p.y >= push.extent.y) return;
  float w = texelFetch(weight, p, 0).r;
  vec4 c = w > 0.0 ? texelFetch(sum, p, 0) / w : vec4(0.0);
  imageStore(o_hdr, p, vec4(min(finite_or_zero(c.rgb), vec3(SR_HDR_MAX)), clamp(c.a, 0.0, 1.0)));
}
