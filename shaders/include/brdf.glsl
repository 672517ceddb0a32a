// Cook-Torrance with the GGX/Trowbridge-Reitz distribution, the height-correlated Smith
// visibility term (Heitz 2014, "Understanding the Masking-Shadowing Function") and Schlick's
// Fresnel; Lambert diffuse. Light units follow KHR_lights_punctual.
const float PI = 3.14159265358979;
// Roughness is clamped so alpha^2 stays representable: zero roughness must not give 0/0.
const float MIN_ROUGHNESS = 0.045;

struct Surface {
  vec3 position;
  vec3 normal;
  vec3 albedo;
  float metallic;
  float roughness;
  float reflectivity;  // dielectric F0 = 0.16 * reflectivity^2 (Filament's mapping: 0.5 -> 4%)
  float occlusion;
  // KHR_materials_clearcoat: a dielectric GGX layer (F0 4%) of this factor over the base, with
  // its own roughness and normal; the base below gets what its Fresnel lets through.
  float coat;
  float coat_roughness;
  vec3 coat_normal;
};

const float COAT_F0 = 0.04;  // the extension's IOR 1.5

// A deferred pixel's coat: none, unless the frame has a coat target (frame.ambient_ground.w) and
// the pixel is the scene's (material.w; the stage has no coat). `coat` is gbuffer_coat.frag's.
void coat_from_gbuffer(inout Surface s, sampler2D coat, ivec2 px, float material_w) {
  s.coat = 0.0;
  s.coat_roughness = 0.0;
  s.coat_normal = s.normal;
  if (frame.ambient_ground.w > 0.5 && material_w > 0.75) {
    vec4 c = texelFetch(coat, px, 0);
    s.coat = c.x;
    s.coat_roughness = c.y;
    s.coat_normal = decode_normal(c.zw);
  }
}

vec3 surface_f0(Surface s) { return mix(vec3(0.16 * s.reflectivity * s.reflectivity), s.albedo, s.metallic); }

float d_ggx(float n_h, float a2) {
  float d = n_h * n_h * (a2 - 1.0) + 1.0;
  return a2 / (PI * d * d);
}
float v_smith_ggx_correlated(float n_v, float n_l, float a2) {
  float gv = n_l * sqrt(n_v * n_v * (1.0 - a2) + a2);
  float gl = n_v * sqrt(n_l * n_l * (1.0 - a2) + a2);
  return 0.5 / max(gv + gl, 1e-7);
}
vec3 f_schlick(vec3 f0, float v_h) {
  float f = pow(1.0 - v_h, 5.0);
  return f0 + (1.0 - f0) * f;
}

// Radiance arriving from light i at p: colour * intensity * attenuation, and the direction to it.
vec3 light_incident(LightData l, vec3 p, out vec3 to_light) {
  int type = int(l.direction_type.w);
  vec3 radiance = l.color_intensity.rgb * l.color_intensity.w;
  if (type == SR_LIGHT_DIRECTIONAL) {
    to_light = -normalize(l.direction_type.xyz);
    return radiance;
  }
  vec3 d = l.position_range.xyz - p;
  float dist2 = max(dot(d, d), 1e-8);
  to_light = d * inversesqrt(dist2);
  float atten = 1.0 / dist2;
  float range = l.position_range.w;
  if (range > 0.0) {  // the windowing function KHR_lights_punctual recommends
    float r = dist2 / (range * range);
    atten *= clamp(1.0 - r * r, 0.0, 1.0);
  }
  if (type == SR_LIGHT_SPOT) {
    float cd = dot(normalize(l.direction_type.xyz), -to_light);
    float t = clamp((cd - l.spot.x) * l.spot.y, 0.0, 1.0);
    atten *= t * t;
  }
  return radiance * atten;
}

// Accumulates one light's diffuse irradiance (before albedo) and specular radiance.
void shade_light(Surface s, vec3 v, LightData l, inout vec3 diffuse, inout vec3 specular) {
  vec3 to_l;
  vec3 e = light_incident(l, s.position, to_l);
  float n_l = dot(s.normal, to_l);
  if (n_l <= 0.0) return;
  float n_v = clamp(abs(dot(s.normal, v)), 1e-4, 1.0);
  vec3 h = normalize(to_l + v);
  float n_h = clamp(dot(s.normal, h), 0.0, 1.0);
  float v_h = clamp(dot(v, h), 0.0, 1.0);
  float r = max(s.roughness, MIN_ROUGHNESS);
  float a2 = r * r * r * r;
  vec3 f = f_schlick(surface_f0(s), v_h);
  vec3 base_specular = f * (d_ggx(n_h, a2) * v_smith_ggx_correlated(n_v, n_l, a2)) * e * n_l;
  vec3 base_diffuse = (1.0 - f) * e * (n_l / PI);
  if (s.coat > 0.0) {
    // The coat reflects Fc of the light at its own lobe; the base gets 1 - Fc of it.
    float fc = f_schlick(vec3(COAT_F0), v_h).x * s.coat;
    float c_l = dot(s.coat_normal, to_l);
    if (c_l > 0.0) {
      float c_v = clamp(abs(dot(s.coat_normal, v)), 1e-4, 1.0);
      float c_h = clamp(dot(s.coat_normal, h), 0.0, 1.0);
      float rc = max(s.coat_roughness, MIN_ROUGHNESS);
      float ac2 = rc * rc * rc * rc;
      specular += fc * d_ggx(c_h, ac2) * v_smith_ggx_correlated(c_v, c_l, ac2) * e * c_l;
    }
    base_specular *= 1.0 - fc;
    base_diffuse *= 1.0 - fc;
  }
  specular += base_specular;
  diffuse += base_diffuse;
}

// The Lazarov fit of the split-sum environment BRDF (see hemisphere_ambient): F0 x + y.
vec2 env_brdf_approx(float n_v, float roughness) {
  float r = max(roughness, MIN_ROUGHNESS);
  vec4 c0 = vec4(-1.0, -0.0275, -0.572, 0.022);
  vec4 c1 = vec4(1.0, 0.0425, 1.04, -0.04);
  vec4 rr = r * c0 + c1;
  float a004 = min(rr.x * rr.x, exp2(-9.28 * n_v)) * rr.x + rr.y;
  return vec2(-1.04, 1.04) * a004 + rr.zw;
}

// Today's studio ambient, the ibl effect's `hemisphere` rung and its fallback: a sky/ground
// hemisphere for diffuse, and for specular the same hemisphere along the reflection vector,
// weighted by Lazarov's analytic fit of the split-sum environment BRDF ("Getting More Physical
// in Call of Duty: Black Ops II", 2013). Before occlusion.
void hemisphere_ambient(Surface s, vec3 v, vec3 sky, vec3 ground, out vec3 diffuse, out vec3 specular) {
  float n_v = clamp(abs(dot(s.normal, v)), 1e-4, 1.0);
  float r = max(s.roughness, MIN_ROUGHNESS);
  vec2 ab = env_brdf_approx(n_v, r);
  vec3 env_brdf = surface_f0(s) * ab.x + ab.y;
  vec3 refl = reflect(-v, s.normal);
  // Rough surfaces see the hemisphere's average rather than one direction.
  vec3 spec_dir = normalize(mix(refl, s.normal, r * r));
  diffuse = mix(ground, sky, clamp(s.normal.y * 0.5 + 0.5, 0.0, 1.0)) * (1.0 - env_brdf);
  specular = mix(ground, sky, clamp(spec_dir.y * 0.5 + 0.5, 0.0, 1.0)) * env_brdf;
  if (s.coat > 0.0) {
    float c_v = clamp(abs(dot(s.coat_normal, v)), 1e-4, 1.0);
    vec2 cab = env_brdf_approx(c_v, s.coat_roughness);
    float ec = (COAT_F0 * cab.x + cab.y) * s.coat;
    float rc = max(s.coat_roughness, MIN_ROUGHNESS);
    vec3 coat_dir = normalize(mix(reflect(-v, s.coat_normal), s.coat_normal, rc * rc));
    diffuse *= 1.0 - ec;
    specular = specular * (1.0 - ec) + mix(ground, sky, clamp(coat_dir.y * 0.5 + 0.5, 0.0, 1.0)) * ec;
  }
}

// How much of the ambient specular ambient occlusion leaves (Lagarde and de Rousiers 2014,
// "Moving Frostbite to PBR", listing 26): less than the diffuse's where the lobe is narrow.
float specular_occlusion(float n_v, float ao, float roughness) {
  float a = roughness * roughness;
  return clamp(pow(n_v + ao, exp2(-16.0 * a - 1.0)) - 1.0 + ao, 0.0, 1.0);
}

// `shadow`: the visibility of the shadowed light (frame.counts.z) here; direct light only.
// `ambient_diffuse`, `ambient_specular`: the environment's light here before occlusion (the ibl
// effect's, or hemisphere_ambient's), occluded by s.occlusion.
void shade_all(Surface s, vec3 v, float shadow, vec3 ambient_diffuse, vec3 ambient_specular, out vec3 diffuse,
               out vec3 specular) {
  diffuse = vec3(0.0);
  specular = vec3(0.0);
  for (int i = 0; i < frame.counts.x; ++i) {
    vec3 d = vec3(0.0), sp = vec3(0.0);
    shade_light(s, v, lights[i], d, sp);
    float k = i == frame.counts.z ? shadow : 1.0;
    diffuse += d * k;
    specular += sp * k;
  }
  float n_v = clamp(abs(dot(s.normal, v)), 1e-4, 1.0);
  diffuse += ambient_diffuse * s.occlusion;
  specular += ambient_specular * specular_occlusion(n_v, s.occlusion, s.roughness);
  diffuse = min(finite_or_zero(diffuse), vec3(SR_HDR_MAX));
  specular = min(finite_or_zero(specular), vec3(SR_HDR_MAX));
}
