// Deferred light accumulation: the pixel's diffuse (before albedo) and specular, kept apart
// (lighting.frag) or combined into the HDR image at once (lighting_combined.frag). Needs
// frame.glsl, packing.glsl, reconstruct.glsl, brdf.glsl, ao_upsample.glsl, environment.glsl and ibl.glsl.
// Each input is bound by its name: renderer/passes/lighting.cpp reflects these samplers from the
// SPIR-V and fills each from the blackboard key of its table row (a 1x1 white texel where no
// effect left one; frame.inputs.x says which were). Binding 0 is the depth the pass tests.
layout(set = 1, binding = 0) uniform sampler2D gbuffer_depth;
layout(set = 1, binding = 1) uniform sampler2D gbuffer_albedo;
layout(set = 1, binding = 2) uniform sampler2D gbuffer_normal;
layout(set = 1, binding = 3) uniform sampler2D gbuffer_material;
// The G-buffer's emission: rgb what the combined form adds, w the dielectric F90.
layout(set = 1, binding = 4) uniform sampler2D gbuffer_emission;
// The clear coat (gbuffer_coat.frag) where SR_INPUT_COAT is set.
layout(set = 1, binding = 5) uniform sampler2D gbuffer_coat;
// The sheen (gbuffer_sheen.frag) where SR_INPUT_SHEEN is set. The DFG table gives its albedo.
layout(set = 1, binding = 6) uniform sampler2D gbuffer_sheen;
layout(set = 1, binding = 7) uniform sampler2D environment_dfg;
// Ambient visibility from the ao effect: at frame size (r), at half size packed with view z
// (r, g: upsampled here, depth-aware, so no full-size pass runs for it), or a 1x1 white texel.
layout(set = 1, binding = 8) uniform sampler2D ao;
// The shadowed lights' visibility from the shadows effect, or 1x1 white texels: `shadow` the
// key's (frame.counts.z), shadow_1..3 the lights of LightData::shadow_disk.x 1..3.
layout(set = 1, binding = 9) uniform sampler2D shadow;
layout(set = 1, binding = 14) uniform sampler2D shadow_1;
layout(set = 1, binding = 15) uniform sampler2D shadow_2;
layout(set = 1, binding = 16) uniform sampler2D shadow_3;
// The shadowed light's path through each pixel's object (world units, negative: none seen) from
// the shadows effect, where SR_INPUT_THICKNESS is set.
layout(set = 1, binding = 10) uniform sampler2D shadow_thickness;
// The environment's light before occlusion from the ibl effect (diffuse before albedo, and
// specular) where SR_INPUT_AMBIENT_MAPS is set; else the hemisphere of frame.ambient_sky and
// ambient_ground.
layout(set = 1, binding = 11) uniform sampler2D ambient_diffuse;
layout(set = 1, binding = 12) uniform sampler2D ambient_specular;
// Ambient light an effect adds to the environment's (rgb: diffuse light before albedo), at frame
// size, half size with view z in alpha (upsampled here), or 1x1, where SR_INPUT_AMBIENT_ADDED is
// set: light off the scene's own surfaces (the bounce effect's), which comes from the directions
// occlusion takes away, so it is not occluded again, unless the effect says so
// (SR_BOUNCE_OCCLUDED_ADDED: the probe grid's comes from probes up to a grid cell away, whose
// light the surfaces next to the point block).
layout(set = 1, binding = 13) uniform sampler2D ambient_added;
// The ibl effect's prefiltered cube where it looks the environment up here instead of in a pass of
// its own (SR_INPUT_AMBIENT_CUBE: no effect reads its light apart), with frame.env_sh; and the
// probes effect's cubes, box-projected inside frame.probes' boxes (as ibl.comp).
layout(set = 1, binding = 17) uniform samplerCube ambient_cube;
layout(set = 1, binding = 18) uniform samplerCube probe_cube0;
layout(set = 1, binding = 19) uniform samplerCube probe_cube1;
layout(set = 1, binding = 20) uniform samplerCube probe_cube2;
layout(set = 1, binding = 21) uniform samplerCube probe_cube3;
const int kProbes = sr_features < 0 ? 0 : (sr_features >> SR_FEATURE_PROBES_SHIFT) & 7;
#define PROBE_DATA frame.probes
#define PROBE_COUNT kProbes
#include "probes.glsl"
int g_probe = -1;  // the pixel's probe (probe_at), or -1
vec3 ibl_reflected(vec3 p, vec3 d, float r) {
  if (kProbes != 0 && g_probe >= 0) return probe_radiance(g_probe, box_projected(g_probe, p, d), r);
  return textureLod(ambient_cube, env_from_world(d, frame.env.yz), r * float(textureQueryLevels(ambient_cube) - 1)).rgb * frame.env.x;
}

bool has_input(int bit) { return (frame.inputs.x & bit) != 0; }
// A texel of an input at frame size or 1x1.
vec4 input_texel(sampler2D t, ivec2 px) { return texelFetch(t, min(px, textureSize(t, 0) - 1), 0); }

float ambient_visibility(ivec2 px, float depth) {
  ivec2 size = textureSize(ao, 0);
  if (!feature(SR_FEATURE_AO_HALF, !all(equal(size, ivec2(frame.viewport.xy))) && !all(equal(size, ivec2(1))))) return texelFetch(ao, min(px, size - 1), 0).r;
  float zc = view_z_from_depth(depth);
  return zc == 0.0 || isnan(zc) || isinf(zc) ? 1.0 : ao_upsample(ao, px, zc);  // as ao_upsample.comp
}

// The light an effect adds (the bounce's), at frame size or half size with view z in alpha.
vec3 added_light(ivec2 px, float depth) {
  ivec2 size = textureSize(ambient_added, 0);
  if (!feature(SR_FEATURE_ADDED_HALF, !all(equal(size, ivec2(frame.viewport.xy))) && !all(equal(size, ivec2(1)))))
    return input_texel(ambient_added, px).rgb;
  float zc = view_z_from_depth(depth);
  return zc == 0.0 || isnan(zc) || isinf(zc) ? vec3(0.0) : depth_aware_upsample(ambient_added, px, zc, 3, vec4(0.0)).rgb;
}

// The light at a surface pixel (depth > 0; alb and mat: its G-buffer albedo and material). Over a
// shadow catcher, diffuse.r is only its darkening: its light over what it would get unshadowed
// and unoccluded (combine.glsl darkens the backdrop by it), and specular is 0.
void light_pixel(ivec2 px, float depth, vec4 alb, vec4 mat, out vec3 diffuse, out vec3 specular) {
  Surface s;
  s.position = world_position(gl_FragCoord.xy * frame.viewport.zw, depth);
  vec4 packed_normal = texelFetch(gbuffer_normal, px, 0);  // xy the normal, z translucency, w the profile id
  s.normal = decode_normal(packed_normal.xy);
  s.albedo = alb.rgb;
  // The baked occlusion texture and screen-space AO estimate the same visibility: the smaller
  // wins, so geometry that both see is not darkened twice.
  s.occlusion = min(alb.a, ambient_visibility(px, depth));
  s.metallic = mat.x;
  s.reflectivity = mat.y;
  s.f90 = texelFetch(gbuffer_emission, px, 0).w;
  s.roughness = mat.z;
  coat_from_gbuffer(s, gbuffer_coat, px, mat.w);
  vec3 v = view_direction(s.position);
  sheen_from_gbuffer(s, gbuffer_sheen, environment_dfg, px, mat.w, v);
  vec3 env_diffuse, env_specular;
  if (feature(SR_FEATURE_AMBIENT_MAPS, has_input(SR_INPUT_AMBIENT_MAPS))) {
    env_diffuse = texelFetch(ambient_diffuse, px, 0).rgb;
    env_specular = texelFetch(ambient_specular, px, 0).rgb;
  } else if (feature(SR_FEATURE_AMBIENT_CUBE, has_input(SR_INPUT_AMBIENT_CUBE))) {
    g_probe = kProbes != 0 ? probe_at(s.position) : -1;
    split_sum_ambient(s, v, environment_dfg, sh9(frame.env_sh, env_from_world(s.normal, frame.env.yz)) * frame.env.x, env_diffuse, env_specular);
    // As ibl.comp stores them.
    env_diffuse = min(finite_or_zero(env_diffuse), vec3(SR_HDR_MAX));
    env_specular = min(finite_or_zero(env_specular), vec3(SR_HDR_MAX));
  } else {
    hemisphere_ambient(s, v, frame.ambient_sky.rgb, frame.ambient_ground.rgb, env_diffuse, env_specular);
  }
  vec4 visibility = vec4(input_texel(shadow, px).r, input_texel(shadow_1, px).r, input_texel(shadow_2, px).r,
                         input_texel(shadow_3, px).r);
  shade_all(s, v, visibility, env_diffuse, env_specular, diffuse, specular);
  if (feature(SR_FEATURE_AMBIENT_ADDED, has_input(SR_INPUT_AMBIENT_ADDED)))
    diffuse = min(diffuse + max(finite_or_zero(added_light(px, depth)) * ((frame.shading.y & SR_BOUNCE_OCCLUDED_ADDED) != 0 ? s.occlusion : 1.0), vec3(0.0)), vec3(SR_HDR_MAX));
  // Back light through translucent materials, as the seed's "Deferred Subsurface Scattering using
  // Compute Shaders" has it: Diffuse(L, -N) x the profile's transmittance x the translucency,
  // unshadowed: an occluder before the object lengthens the shadowed light's path instead.
  float translucency = packed_normal.z;
  int profile = int(packed_normal.w + 0.5);
  if (translucency > 0.0 && profile > 0 && profile < SR_MAX_SSS_PROFILES) {
    float path = has_input(SR_INPUT_THICKNESS) ? input_texel(shadow_thickness, px).r : -1.0;
    diffuse = min(diffuse + finite_or_zero(back_light(s, profile, path) * min(translucency, 1.0)), vec3(SR_HDR_MAX));
  }
  if (feature(SR_FEATURE_CATCHER, true) && mat.w < 0.75 && (frame.counts.w & 3) == SR_STAGE_CATCHER) {
    // The shadow catcher keeps only the darkening: its light over what it would get unshadowed
    // and unoccluded (combine.glsl darkens the backdrop by it).
    vec3 open_diffuse, open_specular;
    s.occlusion = 1.0;
    shade_all(s, v, vec4(1.0), env_diffuse, env_specular, open_diffuse, open_specular);
    const vec3 kLuma = vec3(0.2126, 0.7152, 0.0722);
    float open_light = dot(open_diffuse, kLuma);
    float ratio = open_light > 0.0 ? clamp(dot(diffuse, kLuma) / open_light, 0.0, 1.0) : 1.0;
    diffuse = vec3(ratio);
    specular = vec3(0.0);
  }
}
