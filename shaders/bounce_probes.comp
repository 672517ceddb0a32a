#version 460
#extension GL_GOOGLE_include_directive : require
// The bounce effect's probe grid (renderer/effects/bounce.cpp, irradiance_grid.h) at every
// G-buffer pixel: the light from surfaces that the eight probes around the point received, each
// weighed as DDGI does (Majercik et al. 2019, "Dynamic Diffuse Global Illumination with
// Ray-Traced Irradiance Fields"): trilinearly, by the side of the surface it stands on, and by
// Chebyshev's bound on whether it sees the point (its rays' mean and mean square distance towards
// it), so that light does not leak through a wall. Written as `ambient.added` (E / pi, before
// albedo), which the lighting occludes by the AO (SR_BOUNCE_OCCLUDED_ADDED); at STRIDE 2 for the
// top-left pixel of each 2x2 block, with its view z in alpha (the lighting's upsampling).
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(constant_id = 0) const int STRIDE = 1;
layout(set = 1, binding = 0) uniform sampler2D g_depth;
layout(set = 1, binding = 1) uniform sampler2D g_normal;
layout(set = 1, binding = 2, std430) readonly buffer GridBlock {
  IrradianceGrid grid;
  vec4 data[];  // per probe 4 vec4 (r, g, b SH; x: used), then per probe SR_GRID_OCT^2 distance moments
};
layout(set = 1, binding = 3, rgba16f) uniform writeonly image2D o_added;

int probe_count() { return grid.counts.x * grid.counts.y * grid.counts.z; }

// The mean and mean square distance probe i's rays travelled along unit direction d, bilinear
// between the map's texel centres (clamped at the map's edge).
vec2 moments(int i, vec3 d) {
  vec2 t = (encode_normal(d) * 0.5 + 0.5) * float(SR_GRID_OCT) - 0.5;
  ivec2 t0 = ivec2(floor(t));
  vec2 f = t - vec2(t0);
  int base = probe_count() * 4 + i * SR_GRID_OCT * SR_GRID_OCT;
  vec2 m = vec2(0.0);
  for (int k = 0; k < 4; ++k) {
    ivec2 o = ivec2(k & 1, k >> 1);
    ivec2 q = clamp(t0 + o, ivec2(0), ivec2(SR_GRID_OCT - 1));
    float w = (o.x == 1 ? f.x : 1.0 - f.x) * (o.y == 1 ? f.y : 1.0 - f.y);
    m += w * data[base + q.y * SR_GRID_OCT + q.x].xy;
  }
  return m;
}

void main() {
  ivec2 out_px = ivec2(gl_GlobalInvocationID.xy), size = ivec2(frame.viewport.xy);
  if (any(greaterThanEqual(out_px, (size + STRIDE - 1) / STRIDE))) return;
  ivec2 px = min(out_px * STRIDE, size - 1);
  float depth = texelFetch(g_depth, px, 0).r;
  float zc = depth > 0.0 ? view_z_from_depth(depth) : 0.0;
  if (zc == 0.0 || isnan(zc) || isinf(zc)) {
    imageStore(o_added, out_px, vec4(0.0));
    return;
  }
  vec2 uv = (vec2(px) + 0.5) * frame.viewport.zw;
  vec3 ray_o, ray_d;
  corner_ray(uv, ray_o, ray_d);
  vec3 p = ray_o + zc * ray_d;
  vec3 n = decode_normal(texelFetch(g_normal, px, 0).xy);
  vec3 v = normalize(ray_d);  // towards the eye
  // DDGI's surface bias: off the surface along its normal and towards the eye, so that a probe's
  // distance to the point is not the distance to the surface it stands on.
  vec3 biased = p + (0.2 * n + 0.8 * v) * grid.origin.w;
  vec3 g = (biased - grid.origin.xyz) / grid.spacing.xyz;
  ivec3 base = clamp(ivec3(floor(g)), ivec3(0), grid.counts.xyz - 2);
  vec3 a = clamp(g - vec3(base), 0.0, 1.0);
  vec3 sum = vec3(0.0);
  float total = 0.0;
  for (int k = 0; k < 8; ++k) {
    ivec3 o = ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1);
    ivec3 c = base + o;
    int i = c.x + grid.counts.x * (c.y + grid.counts.y * c.z);
    if (data[i * 4 + 3].x == 0.0) continue;  // inside something
    vec3 q = grid.origin.xyz + vec3(c) * grid.spacing.xyz;
    vec3 tri = mix(1.0 - a, a, vec3(o));
    vec3 to_probe = normalize(q - p);
    float w = 0.5 * dot(to_probe, n) + 0.5;
    w = w * w + 0.2;
    if (grid.counts.w != 0) {
      vec3 from_probe = biased - q;
      float r = length(from_probe);
      vec2 m = moments(i, from_probe / max(r, 1e-20));
      if (r > m.x) {
        float variance = abs(m.y - m.x * m.x);
        float cheb = variance / (variance + (r - m.x) * (r - m.x));
        w *= max(cheb * cheb * cheb, 0.0);
      }
    }
    w = max(w, 1e-6);
    if (w < 0.2) w *= w * w / 0.04;  // DDGI crushes weights this small: a faint probe is a leak
    w *= tri.x * tri.y * tri.z;
    vec3 e = vec3(data[i * 4].x + dot(data[i * 4].yzw, n), data[i * 4 + 1].x + dot(data[i * 4 + 1].yzw, n),
                  data[i * 4 + 2].x + dot(data[i * 4 + 2].yzw, n));
    sum += w * max(e, vec3(0.0));
    total += w;
  }
  vec3 added = total > 0.0 ? sum / total : vec3(0.0);
  imageStore(o_added, out_px, vec4(min(finite_or_zero(added), vec3(SR_HDR_MAX)), STRIDE == 1 ? 1.0 : zc));
}
