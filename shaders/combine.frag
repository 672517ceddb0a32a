#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"
#include "environment.glsl"
// hdr = diffuse * albedo * (1 - metallic) + specular + emission; the studio backdrop where
// nothing was drawn; the stage (stage.frag) faded into the backdrop, or as a shadow catcher.
layout(set = 1, binding = 0) uniform sampler2D g_depth;
layout(set = 1, binding = 1) uniform sampler2D g_albedo;
layout(set = 1, binding = 2) uniform sampler2D g_material;
layout(set = 1, binding = 3) uniform sampler2D g_emission;
layout(set = 1, binding = 4) uniform sampler2D l_diffuse;
layout(set = 1, binding = 5) uniform sampler2D l_specular;
// The environment's equirectangular image (a 1x1 white texel without one), for background=env.
layout(set = 1, binding = 6) uniform sampler2D env_source;

layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_hdr;

vec3 backdrop() {
  vec3 o, d;
  corner_ray(gl_FragCoord.xy * frame.viewport.zw, o, d);
  // D' is z-normalized towards the eye; the view direction is its opposite.
  vec3 dir = -normalize(d);
  if (feature(SR_FEATURE_ENV_BACKDROP, int(frame.env.w) == SR_BACKGROUND_ENV) && frame.background_bottom.w > 0.0) {
    vec3 e = textureLod(env_source, equirect_uv(env_from_world(dir, frame.env.yz)), 0.0).rgb * frame.background_bottom.w;
    return min(finite_or_zero(e), vec3(SR_HDR_MAX));
  }
  float t = clamp(dir.y * 0.5 + 0.5, 0.0, 1.0);
  return mix(frame.background_bottom.rgb, frame.background_top.rgb, t);
}

void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  float depth = sr_pixels == SR_PIXELS_BACKGROUND ? 0.0 : texelFetch(g_depth, px, 0).r;
  int stage = frame.counts.w & 3;
  bool alpha = feature(SR_FEATURE_ALPHA, (frame.counts.w & SR_STAGE_ALPHA) != 0);
  // background=transparent, and around a shadow catcher, an image with alpha is transparent
  // where nothing was drawn, for compositing: the HDR image is premultiplied (as EXR keeps
  // it), so nothing at all.
  bool clear = alpha && (stage == SR_STAGE_CATCHER || int(frame.env.w) == SR_BACKGROUND_TRANSPARENT);
  if (sr_pixels == SR_PIXELS_BACKGROUND || (sr_pixels == SR_PIXELS_ALL && depth <= 0.0)) {
    o_hdr = clear ? vec4(0.0) : vec4(backdrop(), 1.0);
    return;
  }
  vec4 mat = texelFetch(g_material, px, 0);
  vec3 albedo = texelFetch(g_albedo, px, 0).rgb;
  vec3 c = texelFetch(l_diffuse, px, 0).rgb * albedo * (1.0 - mat.x) + texelFetch(l_specular, px, 0).rgb +
           texelFetch(g_emission, px, 0).rgb;
  c = finite_or_zero(c);
  if (feature(SR_FEATURE_STAGE, true) && mat.w < 0.75 && stage != SR_STAGE_NONE) {
    // The stage fades into the backdrop over the outer half of its radius.
    vec3 p = world_position(gl_FragCoord.xy * frame.viewport.zw, depth);
    float fade = 1.0 - smoothstep(0.5, 1.0, length(p.xz - frame.stage.xz) / max(frame.stage.w, 1e-30));
    if (feature(SR_FEATURE_CATCHER, true) && stage == SR_STAGE_CATCHER) {
      float darkening = (1.0 - clamp(texelFetch(l_diffuse, px, 0).r, 0.0, 1.0)) * fade;
      // With alpha: black at the darkening's opacity over whatever the page shows; without: the
      // backdrop darkened.
      o_hdr = clear ? vec4(0.0, 0.0, 0.0, darkening) : vec4(backdrop() * (1.0 - darkening), 1.0);
    } else {
      o_hdr = clear ? vec4(c * fade, fade) : vec4(mix(backdrop(), c, fade), 1.0);
    }
    return;
  }
  o_hdr = vec4(min(c, vec3(SR_HDR_MAX)), 1.0);
}
