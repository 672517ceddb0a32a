#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "floor_reflection.glsl"
// The horizontal half of the separable blur (include/floor_reflection.glsl): from the mirrored
// render to premultiplied colour and coverage, and the coverage-weighted sigma of what it gathered
// for the vertical half.
layout(set = 1, binding = 0) uniform sampler2D raw;  // the mirrored render: rgb, alpha sigma (below 0: nothing)
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;
layout(location = 1) out vec4 o_sigma;

void main() {
  ivec2 size = textureSize(raw, 0);
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec3 c = vec3(0.0);
  float coverage = 0.0, sigma = 0.0;
  for (int j = -kTaps; j <= kTaps; ++j) {
    ivec2 q = p + ivec2(j * int(kStep), 0);
    if (q.x < 0 || q.x >= size.x) continue;
    vec4 s = texelFetch(raw, q, 0);
    if (!(s.a >= 0.0)) continue;
    float w = reflection_weight(float(j) * kStep, s.a, kStep);
    c += w * finite_or_zero(s.rgb);
    coverage += w;
    sigma += w * s.a;
  }
  o_color = reflection_result(c, coverage);
  o_sigma = vec4(coverage > 0.0 ? sigma / coverage : 0.0, 0.0, 0.0, 0.0);
}
