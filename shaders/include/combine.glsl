// The arithmetic of combine.frag, shared with lighting_combined.frag, which has the pixel's light
// in registers and so writes the HDR image itself (renderer/passes/lighting.cpp says when).
// Needs frame.glsl, packing.glsl, reconstruct.glsl and environment.glsl.

// The studio backdrop where nothing was drawn: the environment's equirectangular image
// (`env_source`) for background=env, else the gradient.
vec3 backdrop(sampler2D env_source) {
  vec3 o, d;
  corner_ray(gl_FragCoord.xy * frame.viewport.zw, o, d);
  // D' is z-normalized towards the eye; the view direction is its opposite.
  vec3 dir = -normalize(d);
  if (feature(SR_FEATURE_ENV_BACKDROP, int(frame.env.w) == SR_BACKGROUND_ENV) && frame.backdrop.x > 0.0) {
    vec3 e = textureLod(env_source, equirect_uv(env_from_world(dir, frame.env.yz)), 0.0).rgb * frame.backdrop.x;
    return min(finite_or_zero(e), vec3(SR_HDR_MAX));
  }
  float t = clamp(dir.y * 0.5 + 0.5, 0.0, 1.0);
  return mix(frame.background_bottom.rgb, frame.background_top.rgb, t);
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
