#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "floor_reflection.glsl"
// PASS 1: the vertical half of the separable blur, over the horizontal half's colour and
// coverage with its sigma. PASS 2: the reference, the same per-point kernels gathered in 2D from
// the mirrored render itself, every texel within three of the largest sigma (no separation, no
// step between taps).
layout(set = 1, binding = 0) uniform sampler2D src;     // PASS 1: the horizontal half's; 2: the mirrored render (alpha sigma)
layout(set = 1, binding = 1) uniform sampler2D spread;  // PASS 1: the horizontal half's sigma
layout(constant_id = 0) const int PASS = 1;
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;

void main() {
  ivec2 size = textureSize(src, 0);
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec3 c = vec3(0.0);
  float coverage = 0.0;
  if (PASS == 1) {
    for (int j = -kTaps; j <= kTaps; ++j) {
      ivec2 q = p + ivec2(0, j * int(kStep));
      if (q.y < 0 || q.y >= size.y) continue;
      vec4 s = finite_premultiplied(texelFetch(src, q, 0));
      if (!(s.a > 0.0)) continue;
      float w = reflection_weight(float(j) * kStep, texelFetch(spread, q, 0).r, kStep);
      c += w * s.rgb;
      coverage += w * s.a;
    }
  } else {
    const int reach = int(3.0 * kMaxSigma);
    for (int y = -reach; y <= reach; ++y)
      for (int x = -reach; x <= reach; ++x) {
        ivec2 q = p + ivec2(x, y);
        if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
        vec4 s = texelFetch(src, q, 0);
        if (!(s.a >= 0.0)) continue;
        float w = reflection_weight(float(x), s.a, 1.0) * reflection_weight(float(y), s.a, 1.0);
        c += w * finite_or_zero(s.rgb);
        coverage += w;
      }
  }
  o_color = reflection_result(c, coverage);
}
