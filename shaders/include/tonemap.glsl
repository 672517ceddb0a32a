// HDR -> display: exposure and the frame's tone mapper (frame.counts.y), for tonemap.frag and for
// the passes that write the display image themselves (SR_FEATURE_DISPLAY). Needs frame.glsl and
// packing.glsl. The target is an sRGB format, so the hardware applies the sRGB curve.
// ACES filmic, Stephen Hill's fit of the RRT+ODT with its sRGB->AP1 input and output matrices.
vec3 rrt_odt_fit(vec3 v) {
  vec3 a = v * (v + 0.0245786) - 0.000090537;
  vec3 b = v * (0.983729 * v + 0.4329510) + 0.238081;
  return a / b;
}
vec3 aces(vec3 c) {
  // Rows of the matrices as published (row-major, applied as M * v).
  c = vec3(dot(vec3(0.59719, 0.35458, 0.04823), c), dot(vec3(0.07600, 0.90834, 0.01566), c),
           dot(vec3(0.02840, 0.13383, 0.83777), c));
  c = rrt_odt_fit(c);
  c = vec3(dot(vec3(1.60475, -0.53108, -0.07367), c), dot(vec3(-0.10208, 1.10813, -0.00605), c),
           dot(vec3(-0.00327, -0.07276, 1.07602), c));
  return clamp(c, 0.0, 1.0);
}
// Khronos PBR Neutral tone mapper (Khronos 3D Commerce working group, 2024).
vec3 pbr_neutral(vec3 color) {
  const float start_compression = 0.8 - 0.04;
  const float desaturation = 0.15;
  float x = min(color.r, min(color.g, color.b));
  float offset = x < 0.08 ? x - 6.25 * x * x : 0.04;
  color -= offset;
  float peak = max(color.r, max(color.g, color.b));
  if (peak < start_compression) return color;
  float d = 1.0 - start_compression;
  float new_peak = 1.0 - d * d / (peak + d - start_compression);
  color *= new_peak / peak;
  float g = 1.0 - 1.0 / (desaturation * (peak - new_peak) + 1.0);
  return mix(color, vec3(new_peak), g);
}

// The HDR image is premultiplied (alpha below 1 only around a shadow catcher); the display image
// (PNG) has straight alpha, so the colour is divided out before tone mapping.
vec4 display_from_hdr(vec4 h) {
  float a = h.a >= 0.0 && h.a <= 1.0 ? h.a : 1.0;
  vec3 c = max(finite_or_zero(h.rgb / (a > 0.0 ? a : 1.0)), vec3(0.0)) * frame.tonemap.x;
  int op = frame.counts.y;
  if (op == SR_TONEMAP_ACES) c = aces(c);
  else if (op == SR_TONEMAP_PBR_NEUTRAL) c = pbr_neutral(c);
  return vec4(clamp(c, 0.0, 1.0), a);
}

// What a pass that may write either image stores: the HDR value, or with SR_FEATURE_DISPLAY its
// display value.
vec4 hdr_or_display(vec4 h) { return feature(SR_FEATURE_DISPLAY, false) ? display_from_hdr(h) : h; }
