#version 460
// The moments' mip chain for `vsm-soft` (renderer/effects/shadows.cpp): 2x2 averages, four
// levels per pass. Each invocation averages a 2x2 quad of the source mip, then the 16x16 group
// reduces its values in shared memory; out1..outLEVELS are the next LEVELS mips.
layout(local_size_x = 16, local_size_y = 16) in;
layout(constant_id = 0) const int LEVELS = 4;  // 1..4
layout(set = 1, binding = 0) uniform sampler2D src;
layout(set = 1, binding = 1, rg32f) uniform writeonly image2D out1;
layout(set = 1, binding = 2, rg32f) uniform writeonly image2D out2;
layout(set = 1, binding = 3, rg32f) uniform writeonly image2D out3;
layout(set = 1, binding = 4, rg32f) uniform writeonly image2D out4;

shared vec2 level[16 * 16];  // the reduction, in place

void store(int l, ivec2 p, vec2 m) {
  vec4 v = vec4(m, 0.0, 0.0);
  if (l == 1) imageStore(out1, p, v);
  else if (l == 2) imageStore(out2, p, v);
  else if (l == 3) imageStore(out3, p, v);
  else imageStore(out4, p, v);
}

void main() {
  ivec2 lp = ivec2(gl_LocalInvocationID.xy);
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);  // a texel of the first level made
  ivec2 src_size = textureSize(src, 0);
  ivec2 q = min(2 * p, src_size - 1), r = min(2 * p + 1, src_size - 1);
  vec2 m = 0.25 * (texelFetch(src, q, 0).rg + texelFetch(src, ivec2(r.x, q.y), 0).rg +
                   texelFetch(src, ivec2(q.x, r.y), 0).rg + texelFetch(src, r, 0).rg);
  ivec2 size = max(src_size >> 1, ivec2(1));
  if (all(lessThan(p, size))) store(1, p, m);
  level[gl_LocalInvocationIndex] = m;
  // Level l keeps its value at the group's texels whose coordinates are multiples of 2^(l-1).
  for (int l = 2; l <= LEVELS; ++l) {
    barrier();
    int step = 1 << (l - 1), half_step = step >> 1;
    bool mine = (lp.x % step) == 0 && (lp.y % step) == 0;
    vec2 v = vec2(0.0);
    if (mine) {
      int i = lp.y * 16 + lp.x;
      v = 0.25 * (level[i] + level[i + half_step] + level[i + half_step * 16] + level[i + half_step * 17]);
    }
    barrier();
    if (mine) {
      level[lp.y * 16 + lp.x] = v;
      ivec2 t = p >> (l - 1);
      if (all(lessThan(t, max(src_size >> l, ivec2(1))))) store(l, t, v);
    }
  }
}
