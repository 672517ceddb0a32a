#version 460
#extension GL_GOOGLE_include_directive : require
// The `ao` output at frame size from half-resolution AO (include/ao_upsample.glsl). The lighting
// upsamples the same way by itself, so this pass runs only when the output is asked for.
#include "ao.glsl"
#include "ao_upsample.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0) uniform sampler2D g_depth;    // the frame's
layout(set = 1, binding = 1) uniform sampler2D ao_packed;  // half resolution: visibility, view z
layout(set = 1, binding = 2, r32f) uniform writeonly image2D ao_out;

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= ao.extent.z || px.y >= ao.extent.w) return;
  float d = texelFetch(g_depth, px, 0).r;
  float zc = d > 0.0 ? view_z_from_depth(d) : 0.0;
  if (zc == 0.0 || isnan(zc) || isinf(zc)) {
    imageStore(ao_out, px, vec4(1.0));
    return;
  }
  imageStore(ao_out, px, vec4(ao_upsample(ao_packed, px, zc)));
}
