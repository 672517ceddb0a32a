#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"
#include "brdf.glsl"
#include "environment.glsl"
#include "ibl.glsl"
// The ibl effect (renderer/effects/ibl.cpp): the environment's light at every G-buffer pixel, as
// diffuse (before albedo) and specular, before occlusion; the lighting adds them. MODE is the
// rung (SR_IBL_*):
//  hemisphere:  the sky and ground means and the analytic environment BRDF (brdf.glsl);
//  three-maps:  the Porsche showcase's three pre-convolved cubes blended by roughness;
//  prefiltered: the split sum: the GGX-prefiltered mip chain, SH irradiance, the DFG table and
//               energy compensation;
//  reference:   per-pixel Monte Carlo of the full BRDF against the source image (see below).
layout(local_size_x = 8, local_size_y = 8) in;
layout(constant_id = 0) const int MODE = SR_IBL_PREFILTERED;
layout(set = 1, binding = 0) uniform sampler2D g_depth;
layout(set = 1, binding = 1) uniform sampler2D g_albedo;
layout(set = 1, binding = 2) uniform sampler2D g_normal;
layout(set = 1, binding = 3) uniform sampler2D g_material;
layout(set = 1, binding = 4) uniform samplerCube env_specular;
layout(set = 1, binding = 5) uniform samplerCube env_map0;
layout(set = 1, binding = 6) uniform samplerCube env_map1;
layout(set = 1, binding = 7) uniform samplerCube env_map2;
layout(set = 1, binding = 8) uniform sampler2D env_source;
layout(set = 1, binding = 9) uniform sampler2D dfg;
layout(set = 1, binding = 10) uniform sampler2D g_coat;   // where SR_INPUT_COAT is set
layout(set = 1, binding = 11) uniform sampler2D g_sheen;  // where SR_INPUT_SHEEN is set
layout(set = 1, binding = 12, std430) readonly buffer EnvBlock { EnvironmentLight env_light; };
layout(set = 1, binding = 13, rgba16f) uniform writeonly image2D o_diffuse;
layout(set = 1, binding = 14, rgba16f) uniform writeonly image2D o_specular;
layout(push_constant) uniform Push { ivec4 extent; } push;  // xy frame size, z reference samples
// The probes effect's (renderer/effects/probes.cpp): PROBES is how many cubes it bound (0: none).
// A count, not a flag: lavapipe runs both sides of a branch on a SIMD vector whose lanes differ,
// so a cube that no frame's probe can pick would still be sampled (issue 40).
layout(constant_id = 1) const int PROBES = 0;
layout(set = 1, binding = 15, std430) readonly buffer ProbeBlock { ReflectionProbes probes; };
layout(set = 1, binding = 16) uniform samplerCube probe_cube0;
layout(set = 1, binding = 17) uniform samplerCube probe_cube1;
layout(set = 1, binding = 18) uniform samplerCube probe_cube2;
layout(set = 1, binding = 19) uniform samplerCube probe_cube3;
#define PROBE_DATA probes
#define PROBE_COUNT PROBES
#include "probes.glsl"
// The G-buffer's emission: w is the dielectric F90 (KHR_materials_specular's factor).
layout(set = 1, binding = 20) uniform sampler2D g_emission;

// The reference's light from world direction d: the environment's image, or inside a probe's
// box its cube's mip 0 box-projected (captured at the frame's intensity, which the reference
// applies afterwards: divided out here; probes run only with an intensity above 0).
int g_probe = -1;
vec3 g_position = vec3(0.0);
vec3 env_radiance_lod0(vec3 d) {
  if (PROBES != 0 && g_probe >= 0) return probe_radiance(g_probe, box_projected(g_probe, g_position, d), 0.0) / frame.env.x;
  return textureLod(env_source, equirect_uv(env_from_world(d, frame.env.yz)), 0.0).rgb;
}

// A hash of the pixel for the reference's per-pixel rotation of the sample sequence
// (Cranley-Patterson), so neighbours' errors are independent noise, not a shared pattern.
vec2 pixel_offset(ivec2 p) {
  uvec2 h = uvec2(p) * uvec2(1597334677u, 3812015801u);
  uint n = (h.x ^ h.y) * 1597334677u;
  return vec2(n & 0xFFFFu, n >> 16) / 65536.0;
}

// The reference: the BRDF is single-scattering GGX with height-correlated Smith and Schlick's
// Fresnel, its lost energy added back in its shape (the same compensation as the split sum, but
// with the albedo estimated here from the pixel's own samples), and Lambert diffuse scaled by
// what the specular lobe leaves (1 - its albedo), so albedo 1 in a uniform white environment
// gives exactly 1. Half the samples follow the GGX lobe, half the cosine; each sample is
// weighted by the balance heuristic of the two (Veach 1997): the mixture's pdf.
void reference(Surface s, vec3 v, ivec2 px, out vec3 diffuse, out vec3 specular) {
  vec3 n = s.normal;
  float n_v = clamp(abs(dot(n, v)), 1e-4, 1.0);
  float r = max(s.roughness, MIN_ROUGHNESS);
  float a2 = r * r * r * r;
  vec3 f0 = surface_f0(s);
  vec3 t, b;
  basis(n, t, b);
  uint total = uint(max(push.extent.z, 2));
  uint half_count = total / 2u;
  vec2 rot = pixel_offset(px);
  // The lobe's directional albedo from its GGX samples (no texture: the DFG integral).
  float albedo_one = 0.0;
  vec3 albedo_f = vec3(0.0);
  for (uint i = 0u; i < half_count; ++i) {
    vec3 hl = sample_ggx(fract(hammersley(i, half_count) + rot), a2);
    vec3 h = t * hl.x + b * hl.y + n * hl.z;
    vec3 l = reflect(-v, h);
    float n_l = dot(n, l), v_h = dot(v, h);
    if (n_l <= 0.0 || v_h <= 0.0) continue;
    float w = v_smith_ggx_correlated(n_v, n_l, a2) * 4.0 * v_h * n_l / max(hl.z, 1e-7);
    albedo_one += w;
    albedo_f += f_schlick(f0, surface_f90(s), v_h) * w;
  }
  albedo_one /= float(half_count);
  albedo_f /= float(half_count);
  vec3 compensation = 1.0 + f0 * (1.0 / max(albedo_one, 1e-4) - 1.0);
  vec3 diffuse_scale = max(1.0 - albedo_f * compensation, vec3(0.0));
  diffuse = vec3(0.0);
  specular = vec3(0.0);
  // The sheen's lobe from all the samples, and its albedo from the same ones (environment 1).
  bool sheen = s.sheen_albedo > 0.0;
  vec3 sheen_light = vec3(0.0);
  float sheen_albedo = 0.0;
  for (uint i = 0u; i < total; ++i) {
    vec2 u = fract(hammersley(i / 2u, half_count) + rot + (i % 2u == 1u ? vec2(0.5, 0.25) : vec2(0.0)));
    vec3 l;
    if (i % 2u == 0u) {
      vec3 hl = sample_ggx(u, a2);
      l = reflect(-v, t * hl.x + b * hl.y + n * hl.z);
    } else {
      vec3 c = sample_cosine(u);
      l = t * c.x + b * c.y + n * c.z;
    }
    float n_l = dot(n, l);
    if (n_l <= 0.0) continue;
    vec3 h = normalize(v + l);
    float n_h = clamp(dot(n, h), 0.0, 1.0), v_h = clamp(dot(v, h), 0.0, 1.0);
    float d = d_ggx(n_h, a2);
    float pdf_ggx = d * n_h / max(4.0 * v_h, 1e-7), pdf_cos = n_l / PI;
    float pdf = 0.5 * (pdf_ggx + pdf_cos);
    vec3 radiance = env_radiance_lod0(l);
    specular += f_schlick(f0, surface_f90(s), v_h) * (d * v_smith_ggx_correlated(n_v, n_l, a2) * n_l / pdf) * radiance;
    diffuse += radiance * (n_l / PI / pdf);
    if (sheen) {
      float w = sheen_dv(n_h, n_v, n_l, s.sheen_roughness) * n_l / pdf;
      sheen_albedo += w;
      sheen_light += w * radiance;
    }
  }
  specular *= compensation / float(total);
  diffuse *= diffuse_scale / float(total);
  if (sheen) {  // normalized as set_sheen does, by its own estimate of the albedo
    float e = sheen_albedo / float(total), norm = e > 1.0 ? 1.0 / e : 1.0;
    float scale = 1.0 - max3(s.sheen_color) * e * norm;
    diffuse *= scale;
    specular = specular * scale + s.sheen_color * sheen_light * (norm / float(total));
  }
  if (s.coat > 0.0) {
    // The coat by the same layering as the split sum: its lobe's radiance, and its directional
    // albedo (from the same samples, environment 1) taken from what reaches the base.
    vec3 cn = s.coat_normal, ct, cb;
    basis(cn, ct, cb);
    float c_v = clamp(abs(dot(cn, v)), 1e-4, 1.0);
    float rc = max(s.coat_roughness, MIN_ROUGHNESS);
    float ac2 = rc * rc * rc * rc;
    vec3 coat_light = vec3(0.0);
    float coat_albedo = 0.0;
    for (uint i = 0u; i < half_count; ++i) {
      vec3 hl = sample_ggx(fract(hammersley(i, half_count) + rot.yx), ac2);
      vec3 h = ct * hl.x + cb * hl.y + cn * hl.z;
      vec3 l = reflect(-v, h);
      float c_l = dot(cn, l), v_h = dot(v, h);
      if (c_l <= 0.0 || v_h <= 0.0) continue;
      float w = f_schlick(vec3(COAT_F0), v_h).x * v_smith_ggx_correlated(c_v, c_l, ac2) * 4.0 * v_h * c_l / max(hl.z, 1e-7);
      coat_albedo += w;
      coat_light += w * env_radiance_lod0(l);
    }
    float ec = s.coat * coat_albedo / float(half_count);
    diffuse *= 1.0 - ec;
    specular = specular * (1.0 - ec) + s.coat * coat_light / float(half_count);
  }
}

// The split-sum rungs' prefiltered radiance along `dir` (environment space) at roughness r.
vec3 prefiltered_radiance(vec3 dir, float r) {
  if (MODE == SR_IBL_PREFILTERED) return textureLod(env_specular, dir, r * (env_light.maps.x - 1.0)).rgb;
  // Two of the three maps around the roughness, blended linearly; each is one mip.
  vec3 m0 = textureLod(env_map0, dir, 0.0).rgb, m1 = textureLod(env_map1, dir, 0.0).rgb, m2 = textureLod(env_map2, dir, 0.0).rgb;
  float r1 = env_light.maps.z, r2 = env_light.maps.w;
  return r < r1 ? mix(m0, m1, r / r1) : mix(m1, m2, clamp((r - r1) / (r2 - r1), 0.0, 1.0));
}

// The prefiltered light reflected along the world direction d at roughness r: probe `probe`'s
// cube (the scene as captured, at the frame's intensity already), or the environment's.
vec3 reflected_radiance(int probe, vec3 p, vec3 d, float r) {
  if (PROBES != 0 && probe >= 0) return probe_radiance(probe, box_projected(probe, p, d), r);
  return prefiltered_radiance(env_from_world(d, frame.env.yz), r) * frame.env.x;
}
vec3 ibl_reflected(vec3 p, vec3 d, float r) { return reflected_radiance(g_probe, p, d, r); }

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= push.extent.x || px.y >= push.extent.y) return;
  float depth = texelFetch(g_depth, px, 0).r;
  if (depth <= 0.0) {
    imageStore(o_diffuse, px, vec4(0.0));
    imageStore(o_specular, px, vec4(0.0));
    return;
  }
  vec4 mat = texelFetch(g_material, px, 0);
  Surface s;
  s.position = world_position((vec2(px) + 0.5) * frame.viewport.zw, depth);
  s.normal = decode_normal(texelFetch(g_normal, px, 0).xy);
  s.albedo = texelFetch(g_albedo, px, 0).rgb;
  s.metallic = mat.x;
  s.reflectivity = mat.y;
  s.f90 = texelFetch(g_emission, px, 0).w;
  s.roughness = mat.z;
  s.occlusion = 1.0;
  coat_from_gbuffer(s, g_coat, px, mat.w);
  vec3 v = view_direction(s.position);
  sheen_from_gbuffer(s, g_sheen, dfg, px, mat.w, v);
  float intensity = frame.env.x;
  vec3 diffuse, specular;
  g_probe = PROBES != 0 ? probe_at(s.position) : -1;
  if (MODE == SR_IBL_HEMISPHERE) {
    hemisphere_ambient(s, v, env_light.sky.rgb * intensity, env_light.ground.rgb * intensity, diffuse, specular);
  } else if (MODE == SR_IBL_REFERENCE) {
    g_position = s.position;
    reference(s, v, px, diffuse, specular);
    diffuse *= intensity;
    specular *= intensity;
  } else {
    split_sum_ambient(s, v, dfg, sh9(env_light.sh, env_from_world(s.normal, frame.env.yz)) * intensity, diffuse, specular);
  }
  imageStore(o_diffuse, px, vec4(min(finite_or_zero(diffuse), vec3(SR_HDR_MAX)), 1.0));
  imageStore(o_specular, px, vec4(min(finite_or_zero(specular), vec3(SR_HDR_MAX)), 1.0));
}
