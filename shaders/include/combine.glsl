// The arithmetic of combine.frag, shared with lighting_combined.frag, which has the pixel's light
// in registers and so writes the HDR image itself (renderer/passes/lighting.cpp says when).
// Needs frame.glsl, packing.glsl, reconstruct.glsl, environment.glsl and brdf.glsl.

// The studio sweep (SR_BACKGROUND_STUDIO, studio.cpp) along the view ray from o: below the
// horizon, the stage's plane where the ray meets it, unshadowed (brdf.glsl's unshadowed_stage)
// under the environment's irradiance on an upward face (background_bottom)
// (at a floor pixel, the floor's own point: the floor fades into exactly this, so that it ends with
// no edge); above it, the plane's colour at the horizon rising to backdrop_color's albedo, by
// SR_SWEEP_RISE. Without a stage (or from below it), the horizon's colour below the horizon too.
vec3 sweep(vec3 o, vec3 dir) {
  vec3 albedo = clamp(frame.stage_surface.yzw, 0.0, 1.0);
  float y0 = frame.stage.y;
  if (frame.stage.w > 0.0 && dir.y < 0.0 && o.y > y0) {
    vec3 p = o + dir * ((y0 - o.y) / dir.y);
    p.y = y0;
    return unshadowed_stage(p, -dir, frame.background_bottom.rgb, frame.background_bottom.rgb);
  }
  // The horizon: the plane infinitely far along dir's heading, seen at grazing incidence.
  vec2 h = length(dir.xz) > 1e-6 ? normalize(dir.xz) : vec2(0.0, 1.0);
  vec3 far_dir = vec3(h.x, 0.0, h.y);
  vec3 horizon = unshadowed_stage(o + far_dir * 1e6 * max(frame.stage.w, 1.0), normalize(vec3(-far_dir.x, 1e-3, -far_dir.z)),
                                  frame.background_bottom.rgb, frame.background_bottom.rgb);
  if (dir.y <= 0.0) return horizon;
  vec3 top = horizon * clamp(frame.background_top.rgb, 0.0, 1.0) / max(albedo, vec3(1e-4));
  return mix(horizon, top, smoothstep(0.0, SR_SWEEP_RISE, dir.y));
}

// The studio backdrop where nothing was drawn: the environment's equirectangular image
// (`env_source`) for background=env, else the gradient (the studio sweep, studio.cpp).
vec3 backdrop(sampler2D env_source) {
  vec3 o, d;
  corner_ray(gl_FragCoord.xy * frame.viewport.zw, o, d);
  // D' is z-normalized towards the eye; the view direction is its opposite.
  vec3 dir = -normalize(d);
  if (int(frame.env.w) == SR_BACKGROUND_STUDIO) return min(finite_or_zero(sweep(o, dir)), vec3(SR_HDR_MAX));
  if (feature(SR_FEATURE_ENV_BACKDROP, int(frame.env.w) == SR_BACKGROUND_ENV) && frame.backdrop.x > 0.0) {
    vec3 e = textureLod(env_source, equirect_uv(env_from_world(dir, frame.env.yz)), 0.0).rgb * frame.backdrop.x;
    return min(finite_or_zero(e), vec3(SR_HDR_MAX));
  }
  return mix(frame.background_bottom.rgb, frame.background_top.rgb, smoothstep(0.0, SR_SWEEP_RISE, dir.y));
}

// background=transparent, and around a shadow catcher, an image with alpha is transparent where
// nothing was drawn, for compositing: the HDR image is premultiplied (as EXR keeps it), so
// nothing at all.
bool backdrop_is_clear() {
  bool alpha = feature(SR_FEATURE_ALPHA, (frame.counts.w & SR_STAGE_ALPHA) != 0);
  return alpha && ((frame.counts.w & 3) == SR_STAGE_CATCHER || int(frame.env.w) == SR_BACKGROUND_TRANSPARENT);
}

vec4 background_pixel(sampler2D env_source) { return backdrop_is_clear() ? vec4(0.0) : vec4(backdrop(env_source), 1.0); }

// A surface pixel: diffuse * albedo * (1 - metallic) + specular + emission; the stage
// (material.w below 0.75, stage.frag) faded into the backdrop, or as a shadow catcher, whose
// diffuse.r is the darkening ratio lighting.frag leaves for it.
vec4 surface_pixel(float depth, vec3 albedo, vec4 mat, vec3 diffuse, vec3 specular, vec3 emission, sampler2D env_source) {
  vec3 c = finite_or_zero(diffuse * albedo * (1.0 - mat.x) + specular + emission);
  int stage = frame.counts.w & 3;
  if (feature(SR_FEATURE_STAGE, true) && mat.w < 0.75 && stage != SR_STAGE_NONE) {
    bool clear = backdrop_is_clear();
    // The stage fades into the backdrop over the outer half of its radius.
    vec3 p = world_position(gl_FragCoord.xy * frame.viewport.zw, depth);
    float fade = 1.0 - smoothstep(0.5, 1.0, length(p.xz - frame.stage.xz) / max(frame.stage.w, 1e-30));
    if (feature(SR_FEATURE_CATCHER, true) && stage == SR_STAGE_CATCHER) {
      float darkening = (1.0 - clamp(diffuse.r, 0.0, 1.0)) * fade;
      // With alpha: black at the darkening's opacity over whatever the page shows; without: the
      // backdrop darkened.
      return clear ? vec4(0.0, 0.0, 0.0, darkening) : vec4(backdrop(env_source) * (1.0 - darkening), 1.0);
    }
    return clear ? vec4(c * fade, fade) : vec4(mix(backdrop(env_source), c, fade), 1.0);
  }
  return vec4(min(c, vec3(SR_HDR_MAX)), 1.0);
}
