#version 460
#extension GL_GOOGLE_include_directive : require
// Ground-truth AO (Jimenez, Wu, Pesce and Jarabo 2016, "Practical Realtime Strategies for
// Accurate Indirect Occlusion"): in each of DIRECTIONS screen slices through the pixel, the two
// horizons found by STEPS steps either way (their angles from the view vector), clamped to the
// hemisphere of the normal projected into the slice, and the cosine-weighted visibility between
// them integrated in closed form (the paper's equation 10) times the projected normal's length.
// A sample's horizon fades to the slice's bottom with the falloff every rung shares (ao.glsl), and
// the thickness heuristic (the paper's section 4.3): a horizon that a sample lowers falls back
// only partly, so a thin occluder in front does not hide the whole slice behind it. Runs at the
// frame's resolution or half of it over linear view z, as HBAO (ao_hbao.comp), whose blur and
// upsampling follow.
#include "ao.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(constant_id = 0) const int DIRECTIONS = 2;
layout(constant_id = 1) const int STEPS = 8;
layout(constant_id = 2) const int STRIDE = 1;  // AO texel to G-buffer texel: 1 or 2
layout(set = 1, binding = 0, r32f) uniform readonly image2D view_z;
layout(set = 1, binding = 1) uniform sampler2D g_normal;
layout(set = 1, binding = 2, r32f) uniform writeonly image2D ao_raw;

const float kPi = 3.14159265;
const float kThickness = 0.1;  // how far a lowered horizon falls back towards the sample, per step

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= ao.extent.x || px.y >= ao.extent.y) return;
  float z = imageLoad(view_z, px).r;
  if (z == 0.0) {  // nothing drawn
    imageStore(ao_raw, px, vec4(1.0));
    return;
  }
  ViewXY xy = view_xy_coefficients();
  vec3 P = view_position(xy, vec2(px), z);
  vec3 N = view_normal(texelFetch(g_normal, min(px * STRIDE, ao.extent.zw - 1), 0).xy);
  vec3 V = frame.camera_pos.w > 0.5 ? vec3(0.0, 0.0, 1.0) : normalize(-P);
  float radius = ao.params.x, radius2 = radius * radius;
  float radius_px = min(radius * pixels_per_unit(P.z), float(max(ao.extent.x, ao.extent.y)));
  if (!(radius_px >= 1.0)) {  // smaller than a pixel: nothing to march (also catches NaN)
    imageStore(ao_raw, px, vec4(1.0));
    return;
  }
  float step_px = radius_px / float(STEPS);
  float rotation = dither4(px, 0) * kPi / float(DIRECTIONS);
  float jitter = dither4(px, 1) + 1.0 / 32.0;
  vec2 centre = vec2(px) + 0.5;
  float visibility = 0.0, slices = 0.0;
  for (int d = 0; d < DIRECTIONS; ++d) {
    float phi = rotation + float(d) * kPi / float(DIRECTIONS);
    vec2 dir = vec2(cos(phi), sin(phi));
    // The slice's plane holds V and the screen direction (view space, y up).
    vec3 D = vec3(dir.x, -dir.y, 0.0);
    vec3 ortho = D - V * dot(D, V);          // the slice's axis across V, towards +dir
    vec3 axis = cross(ortho, V);             // the plane's normal
    vec3 projected = N - axis * dot(N, axis);
    float projected_len = length(projected);
    if (!(projected_len > 1e-4)) continue;
    float cos_n = clamp(dot(projected, V) / projected_len, -1.0, 1.0);
    float n = sign(dot(projected, ortho)) * acos(cos_n);
    // The horizons' cosines to V on the +dir side (h1) and the -dir side (h0), from the bottom.
    float h[2];
    for (int side = 0; side < 2; ++side) {
      float lowest = side == 0 ? cos(n + kPi * 0.5) : cos(n - kPi * 0.5);  // the normal's hemisphere's edge
      float best = lowest;
      vec2 sdir = side == 0 ? dir : -dir;
      vec2 at = centre + sdir * mix(1.0, step_px, jitter), advance = sdir * step_px;
      for (int s = 0; s < STEPS; ++s, at += advance) {
        ivec2 q = ivec2(floor(at));
        if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, ao.extent.xy))) break;
        float zq = imageLoad(view_z, q).r;
        if (zq == 0.0) continue;  // background occludes nothing
        vec3 H = view_position(xy, vec2(q), zq) - P;
        float l2 = dot(H, H);
        if (l2 < 1e-20) continue;
        float c = mix(lowest, dot(H, V) * inversesqrt(l2), falloff(l2, radius2));
        best = c > best ? c : mix(best, max(c, lowest), kThickness);
      }
      h[side] = best;
    }
    // Angles from V: +dir positive. Clamped to the normal's hemisphere about n.
    float h1 = n + min(acos(clamp(h[0], -1.0, 1.0)) - n, kPi * 0.5);
    float h0 = n + max(-acos(clamp(h[1], -1.0, 1.0)) - n, -kPi * 0.5);
    float sin_n = sin(n);
    float a = 0.25 * (-cos(2.0 * h0 - n) + cos_n + 2.0 * h0 * sin_n) + 0.25 * (-cos(2.0 * h1 - n) + cos_n + 2.0 * h1 * sin_n);
    visibility += projected_len * a;
    // What the slice gives unoccluded (cos n + n sin n): the ratio is exactly 1 where nothing
    // occludes, whatever the few slices' angles (their mean over all slices is 1).
    slices += projected_len * (cos_n + n * sin_n);
  }
  float v = slices > 0.0 ? visibility / slices : 1.0;
  v = 1.0 - ao.params.y * (1.0 - v);  // strength
  imageStore(ao_raw, px, vec4(clamp(v, 0.0, 1.0)));
}
