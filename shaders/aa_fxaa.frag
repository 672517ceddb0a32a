#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
// The aa effect's fxaa rung: FXAA on the tone-mapped image, after Lottes' FXAA 3.11 "quality"
// algorithm (NVIDIA whitepaper, 2011): find pixels on a luma edge, its direction from the 3x3
// neighbourhood, search along it for both ends, and resample the pixel moved across the edge by
// how close it is to the nearer end; a sub-pixel term for isolated pixels. The image is sRGB
// storage, so the sampler returns linear colour; luma is taken perceptually (its square root).
layout(set = 1, binding = 0) uniform sampler2D display;
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;

const float EDGE_THRESHOLD = 0.125;   // of the local maximum luma
const float EDGE_THRESHOLD_MIN = 0.0312;
const float SUBPIXEL = 0.75;
const int SEARCH_STEPS = 10;
const float STEP[SEARCH_STEPS] = float[](1.0, 1.0, 1.0, 1.0, 1.5, 2.0, 2.0, 2.0, 4.0, 8.0);

float luma(vec3 c) { return sqrt(max(dot(c, vec3(0.299, 0.587, 0.114)), 0.0)); }
float luma_at(vec2 uv) { return luma(textureLod(display, uv, 0.0).rgb); }
// The 3x3 neighbourhood's texels are fetched, not filtered: at a texel's centre the bilinear tap
// is that texel, and lavapipe's filtering reads four (issue 40). The edge search between pixels
// keeps the filter.
ivec2 g_texel;
float luma_of(int dx, int dy) {
  return luma(texelFetch(display, clamp(g_texel + ivec2(dx, dy), ivec2(0), textureSize(display, 0) - 1), 0).rgb);
}

void main() {
  vec2 px = frame.viewport.zw;
  vec2 uv = gl_FragCoord.xy * px;
  g_texel = ivec2(gl_FragCoord.xy);
  vec4 centre = texelFetch(display, g_texel, 0);
  float m = luma(centre.rgb);
  float n = luma_of(0, -1), s = luma_of(0, 1);
  float e = luma_of(1, 0), w = luma_of(-1, 0);
  float hi = max(m, max(max(n, s), max(e, w))), lo = min(m, min(min(n, s), min(e, w)));
  float range = hi - lo;
  if (range < max(EDGE_THRESHOLD_MIN, hi * EDGE_THRESHOLD)) {
    o_color = centre;
    return;
  }
  float nw = luma_of(-1, -1), ne = luma_of(1, -1);
  float sw = luma_of(-1, 1), se = luma_of(1, 1);
  // Second differences across rows (a horizontal edge) and across columns (a vertical one).
  float horizontal = abs(nw + sw - 2.0 * w) + 2.0 * abs(n + s - 2.0 * m) + abs(ne + se - 2.0 * e);
  float vertical = abs(nw + ne - 2.0 * n) + 2.0 * abs(w + e - 2.0 * m) + abs(sw + se - 2.0 * s);
  bool is_horizontal = horizontal >= vertical;
  // The side of the edge the pixel blends with: the neighbour across it with the larger step.
  float l1 = is_horizontal ? n : w, l2 = is_horizontal ? s : e;
  float g1 = abs(l1 - m), g2 = abs(l2 - m);
  float step_across = is_horizontal ? px.y : px.x;
  float local = 0.5 * (m + (g1 >= g2 ? l1 : l2));
  float gradient = 0.25 * max(g1, g2);
  if (g1 >= g2) step_across = -step_across;
  // Search both ways along the edge, half a pixel across it (the bilinear tap averages both sides).
  vec2 along = is_horizontal ? vec2(px.x, 0.0) : vec2(0.0, px.y);
  vec2 on_edge = uv + (is_horizontal ? vec2(0.0, 0.5 * step_across) : vec2(0.5 * step_across, 0.0));
  vec2 uv1 = on_edge - along, uv2 = on_edge + along;
  float end1 = luma_at(uv1) - local, end2 = luma_at(uv2) - local;
  bool done1 = abs(end1) >= gradient, done2 = abs(end2) >= gradient;
  for (int i = 1; i < SEARCH_STEPS && !(done1 && done2); ++i) {
    if (!done1) {
      uv1 -= along * STEP[i];
      end1 = luma_at(uv1) - local;
      done1 = abs(end1) >= gradient;
    }
    if (!done2) {
      uv2 += along * STEP[i];
      end2 = luma_at(uv2) - local;
      done2 = abs(end2) >= gradient;
    }
  }
  float d1 = is_horizontal ? uv.x - uv1.x : uv.y - uv1.y;
  float d2 = is_horizontal ? uv2.x - uv.x : uv2.y - uv.y;
  bool nearer1 = d1 < d2;
  // Only the end whose luma moves the way the centre's does away from the local average is
  // where the edge really turns.
  bool good = ((nearer1 ? end1 : end2) < 0.0) != (m - local < 0.0);
  float edge_offset = good ? 0.5 - min(d1, d2) / (d1 + d2) : 0.0;
  float average = (2.0 * (n + s + e + w) + nw + ne + sw + se) / 12.0;
  float sub = clamp(abs(average - m) / range, 0.0, 1.0);
  sub = (-2.0 * sub + 3.0) * sub * sub;
  float offset = max(edge_offset, sub * sub * SUBPIXEL);
  vec2 final_uv = uv + (is_horizontal ? vec2(0.0, offset * step_across) : vec2(offset * step_across, 0.0));
  o_color = vec4(textureLod(display, final_uv, 0.0).rgb, centre.a);
}
