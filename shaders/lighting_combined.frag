#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"
#include "brdf.glsl"
#include "ao_upsample.glsl"
#include "environment.glsl"
#include "ibl.glsl"
#include "lighting.glsl"
#include "combine.glsl"
#include "tonemap.glsl"
// The deferred light and combine.frag's sum in one pass, straight into the HDR image, for the
// frames that never read the diffuse and specular light apart: two HDR targets fewer written and
// read, and the G-buffer read once (renderer/passes/lighting.cpp).
// The environment's equirectangular image (a 1x1 white texel without one), for background=env.
layout(set = 1, binding = 22) uniform sampler2D backdrop_source;

layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_hdr;

void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  float depth = texelFetch(gbuffer_depth, px, 0).r;
  if (sr_pixels != SR_PIXELS_GEOMETRY && depth <= 0.0) {  // reversed-Z: nothing was drawn here
    o_hdr = hdr_or_display(background_pixel(backdrop_source));
    return;
  }
  vec4 alb = texelFetch(gbuffer_albedo, px, 0), mat = texelFetch(gbuffer_material, px, 0);
  vec3 diffuse, specular;
  light_pixel(px, depth, alb, mat, diffuse, specular);
  o_hdr = hdr_or_display(surface_pixel(depth, alb.rgb, mat, diffuse, specular, texelFetch(gbuffer_emission, px, 0).rgb, backdrop_source));
}
