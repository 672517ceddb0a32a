// Image-based light from an environment (renderer/environment/gpu_environment.h), what the ibl
// effect's rungs compute per surface point; occlusion is the lighting's (brdf.glsl's shade_all).
// Needs brdf.glsl and environment.glsl.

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
