// Octahedral normal encoding (Cigolle et al., "A Survey of Efficient Representations for
// Independent Unit Vectors", JCGT 2014): two channels, no singularity at the poles.
vec2 oct_wrap(vec2 v) { return (1.0 - abs(v.yx)) * vec2(v.x >= 0.0 ? 1.0 : -1.0, v.y >= 0.0 ? 1.0 : -1.0); }
vec2 encode_normal(vec3 n) {
  n /= (abs(n.x) + abs(n.y) + abs(n.z));
  return n.z >= 0.0 ? n.xy : oct_wrap(n.xy);
}
vec3 decode_normal(vec2 e) {
  vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
  if (n.z < 0.0) n.xy = oct_wrap(n.xy);
  return normalize(n);
}
// Replaces NaN/Inf with zero so no bad value leaves a pass.
vec3 finite_or_zero(vec3 v) {
  bvec3 bad = bvec3(isnan(v.x) || isinf(v.x), isnan(v.y) || isinf(v.y), isnan(v.z) || isinf(v.z));
  return mix(v, vec3(0.0), bad);
}
// A premultiplied HDR texel made safe to filter: NaN or Inf colour to 0, alpha into [0, 1] (NaN or
// Inf: opaque).
vec4 finite_premultiplied(vec4 c) {
  return vec4(finite_or_zero(c.rgb), isnan(c.a) || isinf(c.a) ? 1.0 : clamp(c.a, 0.0, 1.0));
}
