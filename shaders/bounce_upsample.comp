#version 460
#extension GL_GOOGLE_include_directive : require
// The probe grid's light (bounce_probes.comp at half resolution: rgb, view z in a) at frame size,
// upsampled by depth as the AO is (include/ao_upsample.glsl): `ambient.added`.
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"
#include "ao_upsample.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0) uniform sampler2D g_depth;
layout(set = 1, binding = 1) uniform sampler2D half_added;
layout(set = 1, binding = 2, rgba16f) uniform writeonly image2D o_added;

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= int(frame.viewport.x) || px.y >= int(frame.viewport.y)) return;
  float d = texelFetch(g_depth, px, 0).r;
  float zc = d > 0.0 ? view_z_from_depth(d) : 0.0;
  if (zc == 0.0 || isnan(zc) || isinf(zc)) {
    imageStore(o_added, px, vec4(0.0));
    return;
  }
  vec3 added = depth_aware_upsample(half_added, px, zc, 3, vec4(0.0)).rgb;
  imageStore(o_added, px, vec4(min(finite_or_zero(added), vec3(SR_HDR_MAX)), 1.0));
}
