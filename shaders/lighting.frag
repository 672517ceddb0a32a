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
// Deferred light accumulation into separate diffuse (before albedo) and specular HDR targets,
// for the frames that read them apart (an AOV, an effect on the light); combine.frag adds them.
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_diffuse;
layout(location = 1) out vec4 o_specular;

void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  float depth = texelFetch(gbuffer_depth, px, 0).r;
  if (sr_pixels != SR_PIXELS_GEOMETRY && depth <= 0.0) {  // reversed-Z: 0 is the far plane, nothing was drawn here
    o_diffuse = vec4(0.0);
    o_specular = vec4(0.0);
    return;
  }
  vec3 diffuse, specular;
  light_pixel(px, depth, texelFetch(gbuffer_albedo, px, 0), texelFetch(gbuffer_material, px, 0), diffuse, specular);
  o_diffuse = vec4(diffuse, 1.0);
  o_specular = vec4(specular, 1.0);
}
