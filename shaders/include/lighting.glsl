// Deferred light accumulation: the pixel's diffuse (before albedo) and specular, kept apart
// (lighting.frag) or combined into the HDR image at once (lighting_combined.frag). Needs
// frame.glsl, packing.glsl, reconstruct.glsl, brdf.glsl and ao_upsample.glsl.
layout(set = 1, binding = 0) uniform sampler2D g_depth;
layout(set = 1, binding = 1) uniform sampler2D g_albedo;
layout(set = 1, binding = 2) uniform sampler2D g_normal;
layout(set = 1, binding = 3) uniform sampler2D g_material;
// Ambient visibility from the ao effect: at frame size (r), at half size packed with view z
// (r, g: upsampled here, depth-aware, so no full-size pass runs for it), or a 1x1 white texel.
layout(set = 1, binding = 4) uniform sampler2D g_ao;
// The shadowed light's visibility (frame.counts.z) from the shadows effect, or a 1x1 white texel.
layout(set = 1, binding = 5) uniform sampler2D g_shadow;
// The environment's light before occlusion from the ibl effect (diffuse before albedo, and
// specular) when frame.ambient_sky.w is 1; else 1x1 white texels, and the hemisphere of
// frame.ambient_sky and ambient_ground.
layout(set = 1, binding = 6) uniform sampler2D ibl_diffuse;
layout(set = 1, binding = 7) uniform sampler2D ibl_specular;
// The clear coat (gbuffer_coat.frag) when frame.ambient_ground.w is 1; else a 1x1 white texel.
layout(set = 1, binding = 8) uniform sampler2D g_coat;
// The sheen (gbuffer_sheen.frag) when frame.shading.y is 1; else a 1x1 white texel. The DFG table
// gives its albedo.
layout(set = 1, binding = 9) uniform sampler2D g_sheen;
layout(set = 1, binding = 10) uniform sampler2D dfg;
// The shadowed light's path through each pixel's object (world units, negative: none seen) from
// the shadows effect when frame.shading.w is 1; else a 1x1 white texel.
layout(set = 1, binding = 11) uniform sampler2D g_thickness;
// The G-buffer's emission: rgb what the combined form adds, w the dielectric F90.
layout(set = 1, binding = 12) uniform sampler2D g_emission;

float ambient_visibility(ivec2 px, float depth) {
  ivec2 size = textureSize(g_ao, 0);
  if (!feature(SR_FEATURE_AO_HALF, !all(equal(size, ivec2(frame.viewport.xy))) && !all(equal(size, ivec2(1))))) return texelFetch(g_ao, min(px, size - 1), 0).r;
  float zc = view_z_from_depth(depth);
  return zc == 0.0 || isnan(zc) || isinf(zc) ? 1.0 : ao_upsample(g_ao, px, zc);  // as ao_upsample.comp
}

// The light at a surface pixel (depth > 0; alb and mat: its G-buffer albedo and material). Over a
// shadow catcher, diffuse.r is only its darkening: its light over what it would get unshadowed
// and unoccluded (combine.glsl darkens the backdrop by it), and specular is 0.
void light_pixel(ivec2 px, float depth, vec4 alb, vec4 mat, out vec3 diffuse, out vec3 specular) {
  Surface s;
  s.position = world_position(gl_FragCoord.xy * frame.viewport.zw, depth);
  vec4 packed_normal = texelFetch(g_normal, px, 0);  // xy the normal, z translucency, w the profile id
  s.normal = decode_normal(packed_normal.xy);
  s.albedo = alb.rgb;
  // The baked occlusion texture and screen-space AO estimate the same visibility: the smaller
  // wins, so geometry that both see is not darkened twice.
  s.occlusion = min(alb.a, ambient_visibility(px, depth));
  s.metallic = mat.x;
  s.reflectivity = mat.y;
  s.f90 = texelFetch(g_emission, px, 0).w;
  s.roughness = mat.z;
  coat_from_gbuffer(s, g_coat, px, mat.w);
  vec3 v = view_direction(s.position);
  sheen_from_gbuffer(s, g_sheen, dfg, px, mat.w, v);
  vec3 ambient_diffuse, ambient_specular;
  if (feature(SR_FEATURE_AMBIENT_MAPS, frame.ambient_sky.w > 0.5)) {
    ambient_diffuse = texelFetch(ibl_diffuse, px, 0).rgb;
    ambient_specular = texelFetch(ibl_specular, px, 0).rgb;
  } else {
    hemisphere_ambient(s, v, frame.ambient_sky.rgb, frame.ambient_ground.rgb, ambient_diffuse, ambient_specular);
  }
  ivec2 shadow_size = textureSize(g_shadow, 0);
  float shadow = texelFetch(g_shadow, min(px, shadow_size - 1), 0).r;
  shade_all(s, v, shadow, ambient_diffuse, ambient_specular, diffuse, specular);
  // Back light through translucent materials, as the seed's "Deferred Subsurface Scattering using
  // Compute Shaders" has it: Diffuse(L, -N) x the profile's transmittance x the translucency,
  // unshadowed: an occluder before the object lengthens the shadowed light's path instead.
  float translucency = packed_normal.z;
  int profile = int(packed_normal.w + 0.5);
  if (translucency > 0.0 && profile > 0 && profile < SR_MAX_SSS_PROFILES) {
    float path = frame.shading.w == 1 ? texelFetch(g_thickness, min(px, textureSize(g_thickness, 0) - 1), 0).r : -1.0;
    diffuse = min(diffuse + finite_or_zero(back_light(s, profile, path) * min(translucency, 1.0)), vec3(SR_HDR_MAX));
  }
  if (feature(SR_FEATURE_CATCHER, true) && mat.w < 0.75 && (frame.counts.w & 3) == SR_STAGE_CATCHER) {
    // The shadow catcher keeps only the darkening: its light over what it would get unshadowed
    // and unoccluded (combine.glsl darkens the backdrop by it).
    vec3 open_diffuse, open_specular;
    s.occlusion = 1.0;
    shade_all(s, v, 1.0, ambient_diffuse, ambient_specular, open_diffuse, open_specular);
    const vec3 kLuma = vec3(0.2126, 0.7152, 0.0722);
    float open_light = dot(open_diffuse, kLuma);
    float ratio = open_light > 0.0 ? clamp(dot(diffuse, kLuma) / open_light, 0.0, 1.0) : 1.0;
    diffuse = vec3(ratio);
    specular = vec3(0.0);
  }
}
