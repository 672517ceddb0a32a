#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
// The aa effect's sample accumulation (renderer/effects/aa.cpp): this sample's HDR image, taken
// at pixel centres shifted by the sample's jitter, splatted into the running sums with the
// effect's separable pixel filter, gathered per output pixel from its neighbours (whose samples
// lie at q + 0.5 + jitter). With the jitter in [-0.5, 0.5) and a radius of 1.5 px only the 3x3
// nearest reach a pixel. The taps are the same for every pixel: the CPU computes them.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0) uniform sampler2D hdr;          // this sample
layout(set = 1, binding = 1) uniform sampler2D prev_sum;     // the sums so far (history)
layout(set = 1, binding = 2) uniform sampler2D prev_weight;
layout(set = 1, binding = 3, rgba32f) uniform writeonly image2D o_sum;
layout(set = 1, binding = 4, r32f) uniform writeonly image2D o_weight;
layout(push_constant) uniform Push {
  vec4 wx;       // xyz: the filter at dx = -1, 0, 1 (+ jitter.x); w: 1 for the first sample
  vec4 wy;       // xyz: at dy = -1, 0, 1 (+ jitter.y)
  ivec4 extent;  // xy: frame size
} push;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= push.extent.x || p.y >= push.extent.y) return;
  vec4 sum = vec4(0.0);
  float weight = 0.0;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      ivec2 q = p + ivec2(dx, dy);
      float w = push.wx[dx + 1] * push.wy[dy + 1];
      if (w <= 0.0 || any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, push.extent.xy))) continue;
      vec4 c = texelFetch(hdr, q, 0);
      sum += w * vec4(finite_or_zero(c.rgb), isnan(c.a) || isinf(c.a) ? 0.0 : c.a);
      weight += w;
    }
  if (push.wx.w < 0.5) {
    sum += texelFetch(prev_sum, p, 0);
    weight += texelFetch(prev_weight, p, 0).r;
  }
  imageStore(o_sum, p, sum);
  imageStore(o_weight, p, vec4(weight));
}
