// The probes effect's box-projected cubes (renderer/effects/probes.cpp), as ibl.comp and the
// lighting that looks the environment up itself read them. The includer defines PROBE_DATA (its
// ReflectionProbes), PROBE_COUNT (a constant: how many cubes are bound; lavapipe runs both sides
// of a branch on a SIMD vector whose lanes differ, so a cube no probe can pick would still be
// sampled) and the samplerCubes probe_cube0..3.
#ifndef SR_PROBES_GLSL
#define SR_PROBES_GLSL

// The probe whose box holds p (the smallest of several), or -1: the environment.
int probe_at(vec3 p) {
  int best = -1;
  float best_volume = 0.0;
  for (int i = 0; i < PROBE_COUNT; ++i) {
    vec3 lo = PROBE_DATA.box_min[i].xyz, hi = PROBE_DATA.box_max[i].xyz, e = hi - lo;
    vec3 slack = e * 1e-4;  // a surface on the box's face is inside it
    if (any(lessThan(p, lo - slack)) || any(greaterThan(p, hi + slack))) continue;
    float volume = e.x * e.y * e.z;
    if (best < 0 || volume < best_volume) best = i, best_volume = volume;
  }
  return best;
}

// The parallax correction (Lagarde and Zanuttini 2012): the direction from the probe's capture
// point to where the ray from p along d leaves the box. A p a little outside (the slack above)
// clamps its ray's start to 0; an axis d does not move along never bounds the ray.
vec3 box_projected(int i, vec3 p, vec3 d) {
  vec3 lo = PROBE_DATA.box_min[i].xyz, hi = PROBE_DATA.box_max[i].xyz;
  vec3 safe = mix(d, vec3(1e-12), lessThan(abs(d), vec3(1e-12)));
  vec3 t_far = max((hi - p) / safe, (lo - p) / safe);
  float t = max(min(min(t_far.x, t_far.y), t_far.z), 0.0);
  vec3 dir = p + d * t - PROBE_DATA.centre[i].xyz;
  float scale = max(max(hi.x - lo.x, hi.y - lo.y), hi.z - lo.z);
  return dot(dir, dir) > scale * scale * 1e-12 ? dir : d;
}

// Probe i's prefiltered light along dir at roughness r (captured at the frame's intensity).
vec3 probe_radiance(int i, vec3 dir, float r) {
  float lod = r * (PROBE_DATA.centre[i].w - 1.0);
  if (PROBE_COUNT == 1 || i == 0) return textureLod(probe_cube0, dir, lod).rgb;
  if (PROBE_COUNT == 2 || i == 1) return textureLod(probe_cube1, dir, lod).rgb;
  if (PROBE_COUNT == 3 || i == 2) return textureLod(probe_cube2, dir, lod).rgb;
  return textureLod(probe_cube3, dir, lod).rgb;
}
#endif
