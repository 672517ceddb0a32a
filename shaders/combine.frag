#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"
// hdr = diffuse * albedo * (1 - metallic) + specular + emission; the studio backdrop where
// nothing was drawn.
layout(set = 1, binding = 0) uniform sampler2D g_depth;
layout(set = 1, binding = 1) uniform sampler2D g_albedo;
layout(set = 1, binding = 2) uniform sampler2D g_material;
layout(set = 1, binding = 3) uniform sampler2D g_emission;
layout(set = 1, binding = 4) uniform sampler2D l_diffuse;
layout(set = 1, binding = 5) uniform sampler2D l_specular;

layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_hdr;

void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  float depth = texelFetch(g_depth, px, 0).r;
  if (depth <= 0.0) {
    vec3 o, d;
    corner_ray(gl_FragCoord.xy * frame.viewport.zw, o, d);
    // D' is z-normalized towards the eye; the view direction is its opposite.
    float t = clamp(-normalize(d).y * 0.5 + 0.5, 0.0, 1.0);
    o_hdr = vec4(mix(frame.background_bottom.rgb, frame.background_top.rgb, t), 1.0);
    return;
  }
  vec3 albedo = texelFetch(g_albedo, px, 0).rgb;
  float metallic = texelFetch(g_material, px, 0).x;
  vec3 c = texelFetch(l_diffuse, px, 0).rgb * albedo * (1.0 - metallic) + texelFetch(l_specular, px, 0).rgb +
           texelFetch(g_emission, px, 0).rgb;
  o_hdr = vec4(finite_or_zero(c), 1.0);
}
