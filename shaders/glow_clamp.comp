#version 460
#extension GL_GOOGLE_include_directive : require
#include "shared_structs.h"
// After the glow sprites were added to the HDR image (renderer/effects/glow.cpp), over the
// rectangle they cover: a sum past half float's largest value became +Inf in the blend (both
// terms are finite and positive, so never NaN); it is put back to that value, which saturating
// addition would have given.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0, rgba16f) uniform image2D hdr;
layout(push_constant) uniform Push {
  ivec4 rect;  // xy: the first pixel, zw: the size
} p;
void main() {
  ivec2 px = p.rect.xy + ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(gl_GlobalInvocationID.xy, uvec2(p.rect.zw)))) return;
  vec4 c = imageLoad(hdr, px);
  if (any(isinf(c))) imageStore(hdr, px, min(c, vec4(SR_HDR_MAX, SR_HDR_MAX, SR_HDR_MAX, 1.0)));
}
