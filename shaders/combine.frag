#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"
#include "environment.glsl"
#include "brdf.glsl"
#include "combine.glsl"
#include "tonemap.glsl"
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

void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  float depth = sr_pixels == SR_PIXELS_BACKGROUND ? 0.0 : texelFetch(g_depth, px, 0).r;
  if (sr_pixels == SR_PIXELS_BACKGROUND || (sr_pixels == SR_PIXELS_ALL && depth <= 0.0)) {
    o_hdr = hdr_or_display(background_pixel(env_source));
    return;
  }
  o_hdr = hdr_or_display(surface_pixel(depth, texelFetch(g_albedo, px, 0).rgb, texelFetch(g_material, px, 0),
                                       texelFetch(l_diffuse, px, 0).rgb, texelFetch(l_specular, px, 0).rgb,
                                       texelFetch(g_emission, px, 0).rgb, env_source));
}
