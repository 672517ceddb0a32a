#version 460
#extension GL_GOOGLE_include_directive : require
// Depth-aware upsampling of half-resolution AO to the frame: the four nearest half-resolution
// texels, bilinear weights times depth similarity, so occlusion stays on its own side of a
// silhouette; where no neighbour is at this depth, the one nearest in depth.
#include "ao.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0) uniform sampler2D g_depth;   // the frame's
layout(set = 1, binding = 1) uniform sampler2D view_z;    // half resolution
layout(set = 1, binding = 2) uniform sampler2D ao_half;   // half resolution, blurred
layout(set = 1, binding = 3, r32f) uniform writeonly image2D ao_out;

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= ao.extent.z || px.y >= ao.extent.w) return;
  float d = texelFetch(g_depth, px, 0).r;
  float zc = d > 0.0 ? view_z_from_depth(d) : 0.0;
  if (zc == 0.0 || isnan(zc) || isinf(zc)) {
    imageStore(ao_out, px, vec4(1.0));
    return;
  }
  vec2 f = vec2(px) * 0.5;  // half texel i stands for frame texel 2i
  ivec2 base = ivec2(floor(f));
  vec2 t = f - vec2(base);
  float sum = 0.0, weight = 0.0, nearest = 1.0, best = 1e30;
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 2; ++x) {
      ivec2 q = min(base + ivec2(x, y), ao.extent.xy - 1);
      float zq = texelFetch(view_z, q, 0).r;
      if (zq == 0.0) continue;
      float a = texelFetch(ao_half, q, 0).r;
      float dz = abs(zq - zc);
      if (dz < best) best = dz, nearest = a;
      float w = (x == 1 ? t.x : 1.0 - t.x) * (y == 1 ? t.y : 1.0 - t.y) * max(0.0, 1.0 - dz / (0.05 * abs(zc)));
      sum += w * a;
      weight += w;
    }
  imageStore(ao_out, px, vec4(weight > 1e-4 ? sum / weight : nearest));
}
