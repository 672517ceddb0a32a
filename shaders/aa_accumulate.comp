#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
// The aa effect's sample accumulation (renderer/effects/aa.cpp): this sample's HDR image, taken
// at pixel centres shifted by the sample's jitter, splatted into the running sums with the
// effect's separable pixel filter, gathered per output pixel from its 5x5 neighbours (whose
// samples lie at q + 0.5 + jitter). The filter's taps are the same for every pixel, so the CPU
// computes them (push constants).
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0) uniform sampler2D hdr;          // this sample
layout(set = 1, binding = 1) uniform sampler2D prev_sum;     // the sums so far (history)
layout(set = 1, binding = 2) uniform sampler2D prev_weight;
layout(set = 1, binding = 3, rgba32f) uniform writeonly image2D o_sum;
layout(set = 1, binding = 4, r32f) uniform writeonly image2D o_weight;
layout(push_constant) uniform Push {
  vec4 wx;       // the filter at dx = -2..1 (+ jitter.x)
  vec4 wy;       // at dy = -2..1 (+ jitter.y)
  vec4 w2;       // x: at dx = 2, y: at dy = 2, z: 1 for the first sample
  ivec4 extent;  // xy: frame size
} push;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= push.extent.x || p.y >= push.extent.y) return;
  float wx[5] = float[5](push.wx.x, push.wx.y, push.wx.z, push.wx.w, push.w2.x);
  float wy[5] = float[5](push.wy.x, push.wy.y, push.wy.z, push.wy.w, push.w2.y);
  vec4 sum = vec4(0.0);
  float weight = 0.0;
  for (int dy = -2; dy <= 2; ++dy) {
    if (wy[dy + 2] <= 0.0) continue;
    for (int dx = -2; dx <= 2; ++dx) {
      ivec2 q = p + ivec2(dx, dy);
      float w = wx[dx + 2] * wy[dy + 2];
      if (w <= 0.0 || any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, push.extent.xy))) continue;
      vec4 c = texelFetch(hdr, q, 0);
      sum += w * vec4(finite_or_zero(c.rgb), isnan(c.a) || isinf(c.a) ? 0.0 : c.a);
      weight += w;
    }
  }
  if (push.w2.z < 0.5) {
    sum += texelFetch(prev_sum, p, 0);
    weight += texelFetch(prev_weight, p, 0).r;
  }
  imageStore(o_sum, p, sum);
  imageStore(o_weight, p, vec4(weight));
}
