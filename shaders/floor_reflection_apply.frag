#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"
// The floor reflection onto the stage (renderer/effects/floor_reflection.cpp): where the G-buffer
// holds the stage, the blurred mirrored render at the pixel (mirrored in x: the render's
// projection was flipped to keep its triangles' winding), weighted by the floor's Fresnel with
// roughness (Fdez-Aguera's), and faded with the stage towards its rim as combine fades it.
layout(set = 1, binding = 0) uniform sampler2D hdr;
layout(set = 1, binding = 1) uniform sampler2D depth;       // the G-buffer's
layout(set = 1, binding = 2) uniform sampler2D gmaterial;   // material.w below 0.75: the stage
layout(set = 1, binding = 3) uniform sampler2D reflection;  // premultiplied colour and coverage; RAW: the render itself
layout(constant_id = 0) const int RAW = 0;                  // 1: the mirror rung, alpha a sigma (below 0: nothing)
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec4 base = finite_premultiplied(texelFetch(hdr, p, 0));
  o_color = base;
  float d = texelFetch(depth, p, 0).r;
  if (!(d > 0.0) || !(texelFetch(gmaterial, p, 0).w < 0.75)) return;
  vec2 uv = gl_FragCoord.xy * frame.viewport.zw;
  vec3 pos = world_position(uv, d);
  float nv = clamp(view_direction(pos).y, 0.0, 1.0);  // the stage faces +Y
  float r = clamp(frame.tonemap.z, 0.0, 1.0), f0 = 0.04;
  float fresnel = f0 + (max(1.0 - r, f0) - f0) * pow(1.0 - nv, 5.0);
  float fade = 1.0 - smoothstep(0.5, 1.0, length(pos.xz - frame.stage.xz) / max(frame.stage.w, 1e-30));
  vec2 m = vec2(1.0 - uv.x, uv.y);
  vec3 light;
  if (RAW != 0) {
    vec4 s = texelFetch(reflection, clamp(ivec2(m * vec2(textureSize(reflection, 0))), ivec2(0), textureSize(reflection, 0) - 1), 0);
    light = s.a >= 0.0 ? s.rgb : vec3(0.0);
  } else {
    light = textureLod(reflection, m, 0.0).rgb;
  }
  o_color = vec4(min(base.rgb + finite_or_zero(light) * (fresnel * fade), vec3(SR_HDR_MAX)), base.a);
}
