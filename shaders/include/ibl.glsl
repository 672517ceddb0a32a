// Image-based light from an environment (renderer/environment/gpu_environment.h), what the ibl
// effect's rungs compute per surface point; occlusion is the lighting's (brdf.glsl's shade_all).
// Needs brdf.glsl and environment.glsl.
#ifndef SR_IBL_GLSL
#define SR_IBL_GLSL

// The split-sum specular weight with multiple-scattering energy compensation: the DFG table
// gives E = F0 x + F90 y of the single-scattering lobe and its albedo x + y; the energy it misses is
// added back in the lobe's shape, scaled by F0 (Fdez-Aguera 2019; Filament's energyCompensation).
vec3 specular_weight(sampler2D dfg, vec3 f0, vec3 f90, float n_v, float roughness, out vec3 single) {
  vec2 ab = textureLod(dfg, vec2(n_v, roughness), 0.0).xy;
  single = f0 * ab.x + f90 * ab.y;
  return single * (1.0 + f0 * (1.0 / max(ab.x + ab.y, 1e-4) - 1.0));
}

// Where a rough lobe's reflection points on average: towards n as roughness grows (Lagarde and
// de Rousiers 2014, "Moving Frostbite to PBR", listing 22).
vec3 dominant_direction(vec3 n, vec3 r, float roughness) {
  float a = roughness * roughness;
  float s = 1.0 - a;
  return normalize(mix(n, r, s * (sqrt(s) + a)));
}

// The includer's: the prefiltered light that arrives at world point p along world direction d at
// roughness r, times the frame's intensity (the environment's cube, or a probe's).
vec3 ibl_reflected(vec3 p, vec3 d, float r);

// The split-sum rungs' light at surface s seen along v, before occlusion: diffuse (before albedo)
// from `irradiance` (over pi, at the frame's intensity) and what the lobe leaves, specular from
// ibl_reflected, the sheen's and the clear coat's layers over them (a coat takes its albedo, F0
// 4% single scattering, from what reaches the base: it never adds energy). ibl.comp, the
// lighting that looks the environment up itself and the forward passes share it.
void split_sum_ambient(Surface s, vec3 v, sampler2D dfg, vec3 irradiance, out vec3 diffuse, out vec3 specular) {
  // A normal facing away from the eye (interpolation, normal maps) reflects as if at grazing.
  vec3 n = s.normal;
  float n_v = clamp(abs(dot(n, v)), 1e-4, 1.0);
  float r = clamp(s.roughness, 0.0, 1.0);
  vec3 single;
  vec3 weight = specular_weight(dfg, surface_f0(s), surface_f90(s), n_v, r, single);
  specular = ibl_reflected(s.position, dominant_direction(n, reflect(-v, n), max(r, MIN_ROUGHNESS)), r) * weight;
  diffuse = irradiance * max(1.0 - weight, vec3(0.0));
  sheen_ambient(s, irradiance, diffuse, specular);
  if (s.coat > 0.0) {
    vec3 cn = s.coat_normal;
    float c_v = clamp(abs(dot(cn, v)), 1e-4, 1.0);
    float rc = clamp(s.coat_roughness, 0.0, 1.0);
    vec2 ab = textureLod(dfg, vec2(c_v, rc), 0.0).xy;
    float ec = (COAT_F0 * ab.x + ab.y) * s.coat;
    diffuse *= 1.0 - ec;
    specular = specular * (1.0 - ec) + ibl_reflected(s.position, dominant_direction(cn, reflect(-v, cn), max(rc, MIN_ROUGHNESS)), rc) * ec;
  }
}
#endif
