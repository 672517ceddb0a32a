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
  // The dielectric Fresnel at grazing: KHR_materials_specular's factor, which scales the whole
  // dielectric Fresnel, F0 (folded into reflectivity) and this (1 without the extension).
  float f90;
  float occlusion;
  // KHR_materials_clearcoat: a dielectric GGX layer (F0 4%) of this factor over the base, with
  // its own roughness and normal; the base below gets what its Fresnel lets through.
  float coat;
  float coat_roughness;
  vec3 coat_normal;
  // KHR_materials_sheen: a sheen lobe of this colour over the base (under the coat), which scales
  // the base by 1 - max(colour) sheen_albedo. Black: none.
  vec3 sheen_color;
  float sheen_roughness;
  float sheen_albedo;  // the lobe's directional albedo at n.v (the DFG table's z), at most 1
  float sheen_norm;    // what the lobe is scaled by so that it reflects at most what it receives
};

const float COAT_F0 = 0.04;  // the extension's IOR 1.5
const float MIN_SHEEN_ROUGHNESS = 0.07;  // renderer/environment/dfg.h's kMinSheenRoughness

float max3(vec3 c) { return max(c.r, max(c.g, c.b)); }

// The sheen of a surface; `dfg` is the split-sum table (renderer/environment/dfg.h), whose z is
// the sheen's albedo by n.v and sheen roughness.
void set_sheen(inout Surface s, vec3 color, float roughness, sampler2D dfg, vec3 v) {
  s.sheen_color = color;
  s.sheen_roughness = roughness;
  s.sheen_albedo = 0.0;
  s.sheen_norm = 1.0;
  if (feature(SR_FEATURE_SHEEN, true) && max3(color) > 0.0) {
    // Neubelt's visibility is not energy conserving at grazing views of smooth sheens (the
    // albedo reaches 1.8 at n.v 0.05): there the lobe is scaled to an albedo of 1.
    float n_v = clamp(abs(dot(s.normal, v)), 1e-4, 1.0);
    float e = textureLod(dfg, vec2(n_v, clamp(roughness, 0.0, 1.0)), 0.0).z;
    s.sheen_norm = e > 1.0 ? 1.0 / e : 1.0;
    s.sheen_albedo = min(e, 1.0);
  }
}

// A deferred pixel's sheen: none, unless the frame has a sheen target (SR_INPUT_SHEEN) and the
// pixel is the scene's (material.w). `sheen` is gbuffer_sheen.frag's.
void sheen_from_gbuffer(inout Surface s, sampler2D sheen, sampler2D dfg, ivec2 px, float material_w, vec3 v) {
  vec4 c = feature(SR_FEATURE_SHEEN, (frame.inputs.x & SR_INPUT_SHEEN) != 0) && material_w > 0.75 ? texelFetch(sheen, px, 0) : vec4(0.0);
  set_sheen(s, c.rgb, c.a, dfg, v);
}

// The sheen lobe's D V (renderer/environment/dfg.h's sheen_dv, which the table integrates).
float sheen_dv(float n_h, float n_v, float n_l, float roughness) {
  float r = max(roughness, MIN_SHEEN_ROUGHNESS);
  float inv_a = 1.0 / (r * r);
  float sin2 = max(1.0 - n_h * n_h, 0.0);
  float d = (2.0 + inv_a) * pow(sin2, 0.5 * inv_a) / (2.0 * PI);
  return d / (4.0 * (n_l + n_v - n_l * n_v));
}

// The sheen's ambient: the base's light scaled down, and the lobe's albedo times `radiance`, the
// mean radiance about the normal (the lobe is wide: the irradiance stands in for a
// Charlie-prefiltered map).
void sheen_ambient(Surface s, vec3 radiance, inout vec3 diffuse, inout vec3 specular) {
  if (!feature(SR_FEATURE_SHEEN, true) || s.sheen_albedo <= 0.0) return;
  float scale = 1.0 - max3(s.sheen_color) * s.sheen_albedo;
  diffuse *= scale;
  specular = specular * scale + s.sheen_color * s.sheen_albedo * radiance;
}

// A deferred pixel's coat: none, unless the frame has a coat target (SR_INPUT_COAT) and
// the pixel is the scene's (material.w; the stage has no coat). `coat` is gbuffer_coat.frag's.
void coat_from_gbuffer(inout Surface s, sampler2D coat, ivec2 px, float material_w) {
  s.coat = 0.0;
  s.coat_roughness = 0.0;
  s.coat_normal = s.normal;
  if (feature(SR_FEATURE_COAT, (frame.inputs.x & SR_INPUT_COAT) != 0) && material_w > 0.75) {
    vec4 c = texelFetch(coat, px, 0);
    s.coat = c.x;
    s.coat_roughness = c.y;
    s.coat_normal = decode_normal(c.zw);
  }
}

vec3 surface_f0(Surface s) { return mix(vec3(0.16 * s.reflectivity * s.reflectivity), s.albedo, s.metallic); }
vec3 surface_f90(Surface s) { return vec3(mix(clamp(s.f90, 0.0, 1.0), 1.0, s.metallic)); }

float d_ggx(float n_h, float a2) {
  float d = n_h * n_h * (a2 - 1.0) + 1.0;
  return a2 / (PI * d * d);
}
float v_smith_ggx_correlated(float n_v, float n_l, float a2) {
  float gv = n_l * sqrt(n_v * n_v * (1.0 - a2) + a2);
  float gl = n_v * sqrt(n_l * n_l * (1.0 - a2) + a2);
  return 0.5 / max(gv + gl, 1e-7);
}
// The Porsche showcase's "normalized Blinn-Phong" as Hoffman writes it ("Crafting Physically
// Motivated Shading Models for Game Development", SIGGRAPH 2010): D V = (p + 8) / (8 pi) (n.h)^p,
// its visibility folded into the normalization, with the power from GGX's alpha by Walter et
// al.'s equivalence p = 2 / alpha^2 - 2 (the two agree at normal incidence).
float dv_blinn_phong(float n_h, float a2) {
  float p = max(2.0 / a2 - 2.0, 1e-4);
  return (p + 8.0) / (8.0 * PI) * pow(n_h, p);
}

// Direct specular's D V: the specular effect picks the lobe (frame.shading.x), GGX by default.
float specular_dv(float n_h, float n_v, float n_l, float a2) {
  if (feature(SR_FEATURE_BLINN_PHONG, frame.shading.x == SR_SPECULAR_BLINN_PHONG)) return dv_blinn_phong(n_h, a2);
  return d_ggx(n_h, a2) * v_smith_ggx_correlated(n_v, n_l, a2);
}

vec3 f_schlick(vec3 f0, float v_h) {
  float f = pow(1.0 - v_h, 5.0);
  return f0 + (1.0 - f0) * f;
}
vec3 f_schlick(vec3 f0, vec3 f90, float v_h) {
  float f = pow(1.0 - v_h, 5.0);
  return f0 + (f90 - f0) * f;
}

// Radiance arriving from light i at p: colour * intensity * attenuation, and the direction to it.
vec3 light_incident(LightData l, vec3 p, out vec3 to_light) {
  int type = int(l.direction_type.w);
  vec3 radiance = l.color_intensity.rgb * l.color_intensity.w;
  if (!feature(SR_FEATURE_LOCAL_LIGHTS, true) || type == SR_LIGHT_DIRECTIONAL) {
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

// A directional light's disk (angular radius: sin, cos in shadow_disk.yz) in a specular lobe about
// normal n of roughness r: Karis's representative point ("Real Shading in Unreal Engine 4", 2013),
// the direction of the disk nearest the mirror direction. The lobe it gives is GGX's D at the
// distance from the disk, flat over it; its energy over GGX's own, in the small-angle limit (the
// disk's radius in half-vector space rho = sin / 2, x = rho / alpha), is 1 + (pi / 2) x + x^2, by
// which it is divided. Karis's (alpha / (alpha + rho))^2 takes 2x for pi/2 x: 2-10% too dark on
// roughness 0.25-0.5 against the path tracer (Lighting.SunDiskHighlightCarriesThePathTracersEnergy).
// A delta light (radius 0) is its own point, normalization 1.
vec3 disk_point(LightData l, vec3 to_l, vec3 n, vec3 v, float r, out float norm) {
  norm = 1.0;
  float sin_r = l.shadow_disk.y, cos_r = l.shadow_disk.z;
  if (!feature(SR_FEATURE_LOCAL_LIGHTS, true) || int(l.direction_type.w) == SR_LIGHT_DIRECTIONAL) {
    if (!(sin_r > 0.0)) return to_l;
    float x = 0.5 * sin_r / (r * r);
    norm = 1.0 / (1.0 + x * (1.5707963 + x));
    vec3 m = reflect(-v, n);
    float l_m = dot(to_l, m);
    if (l_m >= cos_r) return m;  // the mirror direction meets the disk
    vec3 t = m - l_m * to_l;
    float tl = length(t);
    return tl > 1e-6 ? normalize(to_l * cos_r + t * (sin_r / tl)) : to_l;
  }
  return to_l;
}

// Accumulates one light's diffuse irradiance (before albedo) and specular radiance.
void shade_light(Surface s, vec3 v, LightData l, inout vec3 diffuse, inout vec3 specular) {
  vec3 to_l;
  vec3 e = light_incident(l, s.position, to_l);
  float n_l = dot(s.normal, to_l);
  if (n_l <= 0.0) return;
  float n_v = clamp(abs(dot(s.normal, v)), 1e-4, 1.0);
  float r = max(s.roughness, MIN_ROUGHNESS);
  float a2 = r * r * r * r;
  float norm;
  vec3 to_p = disk_point(l, to_l, s.normal, v, r, norm);
  vec3 h = normalize(to_p + v);
  float n_h = clamp(dot(s.normal, h), 0.0, 1.0);
  float v_h = clamp(dot(v, h), 0.0, 1.0);
  float n_p = clamp(dot(s.normal, to_p), 1e-4, 1.0);
  vec3 f = f_schlick(surface_f0(s), surface_f90(s), v_h);
  vec3 base_specular = f * specular_dv(n_h, n_v, n_p, a2) * norm * e * n_l;
  vec3 base_diffuse = (1.0 - f) * e * (n_l / PI);
  if (feature(SR_FEATURE_SHEEN, true) && s.sheen_albedo > 0.0) {
    float scale = 1.0 - max3(s.sheen_color) * s.sheen_albedo;
    base_specular = base_specular * scale + s.sheen_color * (sheen_dv(n_h, n_v, n_l, s.sheen_roughness) * s.sheen_norm * n_l) * e;
    base_diffuse *= scale;
  }
  if (feature(SR_FEATURE_COAT, true) && s.coat > 0.0) {
    // The coat reflects Fc of the light at its own lobe; the base gets 1 - Fc of it.
    float fc = f_schlick(vec3(COAT_F0), v_h).x * s.coat;
    float c_l = dot(s.coat_normal, to_l);
    if (c_l > 0.0) {
      float c_v = clamp(abs(dot(s.coat_normal, v)), 1e-4, 1.0);
      float rc = max(s.coat_roughness, MIN_ROUGHNESS);
      float ac2 = rc * rc * rc * rc;
      float coat_norm;
      vec3 coat_p = disk_point(l, to_l, s.coat_normal, v, rc, coat_norm);
      float c_h = clamp(dot(s.coat_normal, normalize(coat_p + v)), 0.0, 1.0);
      float c_p = clamp(dot(s.coat_normal, coat_p), 1e-4, 1.0);
      specular += fc * specular_dv(c_h, c_v, c_p, ac2) * coat_norm * e * c_l;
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
// hemisphere (the environment's irradiance / pi up and down, studio.cpp) for diffuse, and for specular the same hemisphere along the reflection vector,
// weighted by Lazarov's analytic fit of the split-sum environment BRDF ("Getting More Physical
// in Call of Duty: Black Ops II", 2013). Before occlusion.
void hemisphere_ambient(Surface s, vec3 v, vec3 sky, vec3 ground, out vec3 diffuse, out vec3 specular) {
  float n_v = clamp(abs(dot(s.normal, v)), 1e-4, 1.0);
  float r = max(s.roughness, MIN_ROUGHNESS);
  vec2 ab = env_brdf_approx(n_v, r);
  vec3 env_brdf = surface_f0(s) * ab.x + surface_f90(s) * ab.y;
  vec3 refl = reflect(-v, s.normal);
  // Rough surfaces see the hemisphere's average rather than one direction.
  vec3 spec_dir = normalize(mix(refl, s.normal, r * r));
  vec3 around_normal = mix(ground, sky, clamp(s.normal.y * 0.5 + 0.5, 0.0, 1.0));
  diffuse = around_normal * (1.0 - env_brdf);
  specular = mix(ground, sky, clamp(spec_dir.y * 0.5 + 0.5, 0.0, 1.0)) * env_brdf;
  sheen_ambient(s, around_normal, diffuse, specular);
  if (feature(SR_FEATURE_COAT, true) && s.coat > 0.0) {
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

// The diffuse light every light would give the surface turned around (-n), through a profile's
// Beer-Lambert transmittance (FrameUniforms::transmittance, attenuation): what reaches its front
// from the back. `shadowed_path`: the shadowed light's path through the object (the shadow map's
// depth difference), or negative where the map saw none: the material's thickness serves.
vec3 back_light(Surface s, int profile, float shadowed_path) {
  vec3 sum = vec3(0.0);
  vec4 t = frame.transmittance[profile];
  vec3 sigma = frame.attenuation[profile].rgb;
  for (int i = 0; i < frame.counts.x; ++i) {
    vec3 to_l;
    vec3 e = light_incident(lights[i], s.position, to_l);
    float path = i == frame.counts.z && shadowed_path >= 0.0 ? shadowed_path : t.w;
    sum += e * (max(-dot(s.normal, to_l), 0.0) / PI) * (t.rgb * exp(-sigma * path));
  }
  return sum;
}

// Ambient visibility with the light its occluders bounce back: Jimenez et al. 2016 ("Practical
// Realtime Strategies for Accurate Indirect Occlusion", the cubic fit of their multi-bounce
// reference for neighbourhoods of the surface's own albedo), per channel, never below v.
vec3 multi_bounce(float v, vec3 albedo) {
  vec3 a = 2.0404 * albedo - 0.3324, b = -4.7951 * albedo + 0.6417, c = 2.7552 * albedo + 0.6903;
  return max(vec3(v), ((v * a + b) * v + c) * v);
}

// The visibility of light l here from the lighting's shadow inputs (`shadow`: one per slot,
// LightData::shadow_disk.x; 1 where a slot has no input).
float light_shadow(LightData l, vec4 shadow) {
  int slot = int(l.shadow_disk.x);
  return slot == 0 ? shadow.x : slot == 1 ? shadow.y : slot == 2 ? shadow.z : slot == 3 ? shadow.w : 1.0;
}

// `shadow`: the visibility of the shadowed lights here, per slot (light_shadow); direct light only.
// `ambient_diffuse`, `ambient_specular`: the environment's light here before occlusion (the ibl
// effect's, or hemisphere_ambient's), occluded by s.occlusion.
void shade_all(Surface s, vec3 v, vec4 shadow, vec3 ambient_diffuse, vec3 ambient_specular, out vec3 diffuse,
               out vec3 specular) {
  diffuse = vec3(0.0);
  specular = vec3(0.0);
  for (int i = 0; i < frame.counts.x; ++i) {
    vec3 d = vec3(0.0), sp = vec3(0.0);
    shade_light(s, v, lights[i], d, sp);
    float k = light_shadow(lights[i], shadow);
    diffuse += d * k;
    specular += sp * k;
  }
  float n_v = clamp(abs(dot(s.normal, v)), 1e-4, 1.0);
  vec3 occlusion = vec3(s.occlusion);
  if (feature(SR_FEATURE_BOUNCE, (frame.shading.y & SR_BOUNCE_MULTI_FIT) != 0)) occlusion = multi_bounce(s.occlusion, s.albedo);
  diffuse += ambient_diffuse * occlusion;
  specular += ambient_specular * specular_occlusion(n_v, s.occlusion, s.roughness);
  diffuse = min(finite_or_zero(diffuse), vec3(SR_HDR_MAX));
  specular = min(finite_or_zero(specular), vec3(SR_HDR_MAX));
}

// The stage's floor at p seen along v (stage.frag's surface: frame.stage_surface's roughness and
// albedo, a dielectric facing up), lit as the lighting lights it but with no shadow, occlusion or
// bounce light, under a hemisphere of `sky` and `ground` (irradiance / pi). The studio sweep
// (combine.glsl) and the reflection probes' capture of the stage (probes_sky.comp) both show it.
vec3 unshadowed_stage(vec3 p, vec3 v, vec3 sky, vec3 ground) {
  Surface s;
  s.position = p;
  s.normal = vec3(0.0, 1.0, 0.0);
  s.albedo = clamp(frame.stage_surface.yzw, 0.0, 1.0);
  s.metallic = 0.0;
  s.roughness = clamp(frame.stage_surface.x, 0.0, 1.0);
  s.reflectivity = 0.5;
  s.f90 = 1.0;
  s.occlusion = 1.0;
  s.coat = 0.0;
  s.coat_roughness = 0.0;
  s.coat_normal = s.normal;
  s.sheen_color = vec3(0.0);
  s.sheen_roughness = 0.0;
  s.sheen_albedo = 0.0;
  s.sheen_norm = 0.0;
  vec3 ad, as, diffuse, specular;
  hemisphere_ambient(s, v, sky, ground, ad, as);
  shade_all(s, v, vec4(1.0), ad, as, diffuse, specular);
  return diffuse * s.albedo + specular;
}
