#version 460
#extension GL_GOOGLE_include_directive : require
// The shadowed lights' visibility per frame pixel, each from its own shadow map, all in one pass:
// the pixel's position and normal are read once (renderer/effects/shadows.cpp; issue 40).
// MODE 0, depth comparisons: `hard` one, `pcf` a rotated Poisson disk of TAPS within a fixed radius
// (the first four taps alone where they agree).
// MODE 1, `pcss`: NVIDIA's percentage-closer soft shadows (Fernando 2005): a blocker search over
// the search area, the penumbra from the blockers' mean distance, PCF over it.
// MODE 2, `vsm`: Chebyshev's upper bound on the moments filtered by a fixed kernel: the mean of
// TAPS bilinear samples over pcf's Poisson disk.
// MODE 3, `vsm-soft`: the seed article "Post-filtered Soft Variance Shadow Mapping" as written:
// the mean occluder distance from one coarse-mip sample over the search area, the penumbra from
// it, and a rotated Poisson disk of moments at the mip of each sample's share of the penumbra.
// A receiver that faces away from the light is in its own shadow (the map cannot say so at a
// terminator, where the surface's own depth meets it). d is the distance from the light's near
// plane over the depth range (0..1); receivers move along their normal by a texel-sized offset
// and get a slope-scaled bias, so a lit plane does not shadow itself (acne); a receiver outside
// the map is lit.
// THICKNESS: where a receiver faces away from the light, the light's path through its object for
// the back light (lighting.glsl): the receiver's distance behind the map's first surface, as
// Jimenez et al. 2010 ("Real-Time Realistic Skin Translucency") take it from the shadow map.
#include "shadows.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(constant_id = 0) const int TAPS = 1;
layout(constant_id = 1) const int MODE = 0;
layout(constant_id = 2) const int SPOTS = 0;          // bit i: light i's map is a spot light's perspective map
layout(constant_id = 3) const bool THICKNESS = false;  // light 0's path: thickness_out
layout(constant_id = 4) const int LIGHTS = 1;          // the slots looked up, 1..SR_MAX_SHADOWED_LIGHTS
layout(set = 1, binding = 0) uniform sampler2D g_depth;
layout(set = 1, binding = 1) uniform sampler2D g_normal;
// MODE 0, 1: depth; 2, 3: moments with mips. Per slot; those past LIGHTS are never read.
layout(set = 1, binding = 2) uniform sampler2D shadow_map0;
layout(set = 1, binding = 3) uniform sampler2D shadow_map1;
layout(set = 1, binding = 4) uniform sampler2D shadow_map2;
layout(set = 1, binding = 5) uniform sampler2D shadow_map3;
layout(set = 1, binding = 6, r32f) uniform writeonly image2D shadow_out0;
layout(set = 1, binding = 7, r32f) uniform writeonly image2D shadow_out1;
layout(set = 1, binding = 8, r32f) uniform writeonly image2D shadow_out2;
layout(set = 1, binding = 9, r32f) uniform writeonly image2D shadow_out3;
layout(set = 1, binding = 10, r32f) uniform writeonly image2D thickness_out;  // THICKNESS: world units, -1 none
layout(set = 1, binding = 11, std430) readonly buffer ShadowLightBlock { ShadowLights shadow_lights; };
// Whether the light being looked up is a spot light (set with sh).
bool PERSPECTIVE = false;

// 16 points of a Poisson disk in the unit circle.
const vec2 kPoisson[16] = vec2[16](
    vec2(-0.9420, -0.3991), vec2(0.9456, -0.7689), vec2(-0.0942, -0.9294), vec2(0.3450, 0.2939),
    vec2(-0.9159, 0.4577), vec2(-0.8154, -0.8791), vec2(-0.3828, 0.2768), vec2(0.9748, 0.7565),
    vec2(0.4432, -0.9751), vec2(0.5374, -0.4737), vec2(-0.2650, -0.4189), vec2(0.7920, 0.1909),
    vec2(-0.2419, 0.9971), vec2(-0.8141, 0.9144), vec2(0.1998, 0.7864), vec2(0.1438, -0.1410));
const float kPoissonRadius = 0.2294;  // half the smallest distance between two of the points

// The article's UpperBoundShadow: Chebyshev's bound on the lit fraction, 1 where d is in front of
// the mean; the variance is clamped to MIN_VARIANCE so a flat receiver (zero variance) is stable.
float upper_bound(vec2 moments, float d) {
  float variance = max(moments.y - moments.x * moments.x, sh.soft.z);
  float diff = d - moments.x;
  return d <= moments.x ? 1.0 : variance / (variance + diff * diff);
}

// The penumbra's diameter in map texels at a receiver at d behind an occluder at d_occ: for a
// directional light in proportion to their distance; for a spot light of radius R, PCSS's
// similar triangles, 2 R (D_r - D_o) / D_o world units at the receiver, over its texel size.
float penumbra_texels(float d, float d_occ) {
  float gap = max(d - d_occ, 0.0);
  if (!PERSPECTIVE) return gap * sh.soft.x;
  float range = sh.to_light.w, D_r = sh.soft.w + d * range, D_o = max(sh.soft.w + d_occ * range, 1e-30);
  return sh.soft.x * gap * range / (D_o * D_r);
}

// The taps in the order pcf takes them: first four near the rim, one in each quadrant.
const int kOrder[16] = int[16](0, 1, 12, 7, 2, 3, 4, 5, 6, 8, 9, 10, 11, 13, 14, 15);
// Where those four agree (all lit or all shadowed), so would the others but at a penumbra's very
// rim: pcf stops there (issue 40). A loop, because a loop is what ends early once all of a SIMD
// vector's lanes are done on lavapipe, which runs both sides of every branch (a GPU's warp alike).
const int kEarlyTaps = 4;

float pcf(sampler2D shadow_map, vec2 at, mat2 rot, float radius, float z) {
  float sum = 0.0;
  int taken = 0;
  for (int i = 0; i < TAPS; ++i) {
    if (i == kEarlyTaps && (sum == 0.0 || sum == float(kEarlyTaps))) break;
    sum += shadow_test(shadow_map, ivec2(floor(at + rot * kPoisson[kOrder[i & 15]] * radius)), z);
    taken = i + 1;
  }
  return sum / float(max(taken, 1));
}


// A map texel's size at P (world units): a perspective map's texels grow with the distance
// along the light's axis (clip w).
float texel_at(vec3 P) { return sh.params.w * (PERSPECTIVE ? max((sh.light * vec4(P, 1.0)).w, 0.0) : 1.0); }
// tan of the angle between the normal and the light, capped so a grazing receiver is not pushed
// through walls.
float slope_of(float n_l) { return min(sqrt(max(1.0 - n_l * n_l, 0.0)) / max(abs(n_l), 1e-3), 8.0); }

// The light's path to P through what lies before it (towards L), in world units, from the map's
// first surface there; -1 outside the map, or where that surface is P's own (within the bias: a
// thin sheet, or a sheet whose back the map does not hold), so the material's thickness serves.
// Looked up from P moved a texel inside, as Jimenez et al. shrink it, so that near a silhouette
// the map's texel is still the object's.
float path_through(sampler2D shadow_map, vec3 P, vec3 N, vec3 L, float n_l) {
  float texel = texel_at(P);
  vec4 cq = sh.light * vec4(P - N * (sh.params.x * texel), 1.0), cp = sh.light * vec4(P, 1.0);
  vec2 lq = cq.xy / cq.w;
  float range = max(sh.to_light.w, 1e-30);
  float d = PERSPECTIVE ? (cp.w - sh.soft.w) / range : 1.0 - cp.z / cp.w;
  if (!(all(lessThan(abs(lq), vec2(1.0))) && cq.w > 0.0 && cp.w > 0.0 && d >= 0.0 && d <= 1.0)) return -1.0;
  ivec2 size = textureSize(shadow_map, 0);
  ivec2 at = clamp(ivec2(floor((lq * 0.5 + 0.5) * vec2(size))), ivec2(0), size - 1);
  float d_map = MODE >= 2 ? texelFetch(shadow_map, at, 0).r : 1.0 - map_depth(shadow_map, at);  // moments: the mean
  // A perspective map's d runs along its axis (clip w); the path runs along L.
  float along = PERSPECTIVE ? abs(dot(vec3(sh.light[0][3], sh.light[1][3], sh.light[2][3]), L)) : 1.0;
  float path = (d - d_map) * range / max(along, 1e-6);
  float slope = slope_of(n_l);
  return path > 2.0 * texel * (1.0 + slope) && path < 3.4e38 ? path : -1.0;
}

// The visibility of the light in `sh` at P from its map; `path`: where `thick`, the light's
// path through P's object.
float light_visibility(sampler2D shadow_map, ivec2 px, vec3 P, vec3 N, bool thick, out float path) {
  path = -1.0;
  vec3 L = PERSPECTIVE ? normalize(sh.to_light.xyz - P) : sh.to_light.xyz;
  float n_l = clamp(dot(N, L), -1.0, 1.0);
  if (!(n_l > 0.0)) {  // facing away from the light (or exactly parallel): in its own shadow
    if (thick) path = path_through(shadow_map, P, N, L, n_l);
    return 0.0;
  }
  // Normal offset grows as the light grazes the surface; the depth bias follows the slope.
  float texel = texel_at(P);
  float slope = slope_of(n_l);
  vec3 Q = P + N * (sh.params.x * texel * (1.0 + (1.0 - abs(n_l))));
  vec4 clip = sh.light * vec4(Q, 1.0);
  vec3 lp = clip.xyz / clip.w;
  float range = max(sh.to_light.w, 1e-30);
  // d: the receiver's distance from the light's near plane over the depth range.
  float d = PERSPECTIVE ? (clip.w - sh.soft.w) / range : 1.0 - lp.z;
  if (!(all(lessThan(abs(lp.xy), vec2(1.0))) && d >= 0.0 && d <= 1.0 && clip.w > 0.0)) return 1.0;  // outside the map (or NaN): lit
  d -= sh.params.y * texel * (1.0 + slope) / range;
  float z = 1.0 - d;
  vec2 map_size = vec2(textureSize(shadow_map, 0));
  vec2 at = (lp.xy * 0.5 + 0.5) * map_size;
  // Rotated per pixel (interleaved gradient noise) so the taps' pattern becomes fine noise.
  // Each jittered sample (frame.shading.z) moves it by Jimenez's 5.588238 px a frame, so that
  // accumulated samples see other rotations.
  vec2 q = vec2(px) + 5.588238 * float(frame.shading.z);
  float a = 6.2831853 * fract(52.9829189 * fract(dot(q, vec2(0.06711056, 0.00583715))));
  mat2 rot = mat2(cos(a), sin(a), -sin(a), cos(a));
  float search = sh.soft.y;
  float visibility = 1.0;
  if (MODE == 0) {
    visibility = TAPS <= 1 ? shadow_test(shadow_map, ivec2(floor(at)), z) : pcf(shadow_map, at, rot, sh.params.z, z);
  } else if (MODE == 1) {
    float blockers = 0.0, blocker_d = 0.0;
    for (int i = 0; i < 16; ++i) {
      float ds = 1.0 - map_depth(shadow_map, ivec2(floor(at + rot * kPoisson[i] * (0.5 * search))));
      if (ds < d) blockers += 1.0, blocker_d += ds;
    }
    if (blockers > 0.0) {
      float penumbra = min(penumbra_texels(d, blocker_d / blockers), search);
      visibility = pcf(shadow_map, at, rot, max(0.5 * penumbra, 0.5), z);
    }
  } else if (MODE == 2) {
    vec2 sum = vec2(0.0);
    for (int i = 0; i < TAPS; ++i) sum += textureLod(shadow_map, (at + rot * kPoisson[i & 15] * sh.params.z) / map_size, 0.0).rg;
    visibility = upper_bound(sum / float(TAPS), d);
  } else {
    // The article's GetAverageOccluderDepth: one sample of the search area's mip.
    vec2 moments = textureLod(shadow_map, at / map_size, log2(max(search, 1.0))).rg;
    float p = upper_bound(moments, d);
    // The article returns occluder distance 0 (the widest penumbra) for p > 0.99 to avoid
    // dividing by 1 - p; here the whole search area is lit by the same bound, so it stops lit.
    if (p <= 0.99) {
      float occluder = (moments.x - p * d) / (1.0 - p);
      float penumbra = min(penumbra_texels(d, occluder), search);  // EstimatePenumbraSize, diameter
      // Each sample averages its own share of the disk: the mip of the points' spacing.
      float lod = log2(max(penumbra * kPoissonRadius, 1.0));
      vec2 sum = vec2(0.0);
      for (int i = 0; i < TAPS; ++i) sum += textureLod(shadow_map, (at + rot * kPoisson[i & 15] * (0.5 * penumbra)) / map_size, lod).rg;
      visibility = upper_bound(sum / float(TAPS), d);
    }
  }
  return visibility;
}

// Slot i's light: its visibility into shadow_out<i> (and light 0's path). Called with a constant
// i, so that every branch on it is compiled out.
void look(int i, sampler2D shadow_map, ivec2 px, vec3 P, vec3 N) {
  sh = shadow_lights.light[i];
  PERSPECTIVE = ((SPOTS >> i) & 1) != 0;
  float path;
  vec4 v = vec4(light_visibility(shadow_map, px, P, N, THICKNESS && i == 0, path));
  if (i == 0) imageStore(shadow_out0, px, v);
  else if (i == 1) imageStore(shadow_out1, px, v);
  else if (i == 2) imageStore(shadow_out2, px, v);
  else imageStore(shadow_out3, px, v);
  if (THICKNESS && i == 0) imageStore(thickness_out, px, vec4(path));
}

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= int(frame.viewport.x) || px.y >= int(frame.viewport.y)) return;
  float depth = texelFetch(g_depth, px, 0).r;
  if (!(depth > 0.0)) {  // background: nothing to shadow
    imageStore(shadow_out0, px, vec4(1.0));
    if (LIGHTS > 1) imageStore(shadow_out1, px, vec4(1.0));
    if (LIGHTS > 2) imageStore(shadow_out2, px, vec4(1.0));
    if (LIGHTS > 3) imageStore(shadow_out3, px, vec4(1.0));
    if (THICKNESS) imageStore(thickness_out, px, vec4(-1.0));
    return;
  }
  // The pixel's position and normal once, for every light.
  vec3 P = world_position((vec2(px) + 0.5) * frame.viewport.zw, depth);
  vec3 N = decode_normal(texelFetch(g_normal, px, 0).xy);
  look(0, shadow_map0, px, P, N);
  if (LIGHTS > 1) look(1, shadow_map1, px, P, N);
  if (LIGHTS > 2) look(2, shadow_map2, px, P, N);
  if (LIGHTS > 3) look(3, shadow_map3, px, P, N);
}
