#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"
#include "brdf.glsl"
// The floor reflection onto the stage (renderer/effects/floor_reflection.cpp): where the G-buffer
// holds the stage, the blurred mirrored render at the pixel (mirrored in x: the render's
// projection was flipped to keep its triangles' winding), weighted by the floor's Fresnel with
// roughness (Fdez-Aguera's), and faded with the stage towards its rim as combine fades it. What
// the reflection covers hides the environment behind it: the floor's environment specular is
// taken out there, by the reflection's coverage (the lighting added it unoccluded by the scene).
layout(set = 1, binding = 0) uniform sampler2D hdr;
layout(set = 1, binding = 1) uniform sampler2D depth;       // the G-buffer's
layout(set = 1, binding = 2) uniform sampler2D gmaterial;   // material.w below 0.75: the stage; SR_GBUFFER_REFLECTOR: a reflector
layout(set = 1, binding = 3) uniform sampler2D reflection;  // premultiplied colour and coverage; RAW: the render itself
layout(set = 1, binding = 4) uniform sampler2D ambient_specular;  // the ibl effect's, when frame.ambient_sky.w is 1
layout(constant_id = 0) const int RAW = 0;                  // 1: the mirror rung, alpha a sigma (below 0: nothing)
layout(constant_id = 1) const int TARGET = 0;               // whose pixels reflect: 0 the stage's, 1 the planar reflectors'
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec4 base = finite_premultiplied(texelFetch(hdr, p, 0));
  o_color = base;
  float d = texelFetch(depth, p, 0).r;
  vec4 mat = texelFetch(gmaterial, p, 0);
  bool reflector = TARGET == 1;
  if (!(d > 0.0) || !(reflector ? abs(mat.w - SR_GBUFFER_REFLECTOR) < 0.05 : mat.w < 0.75)) return;
  vec2 uv = gl_FragCoord.xy * frame.viewport.zw;
  vec3 pos = world_position(uv, d);
  float nv = clamp(view_direction(pos).y, 0.0, 1.0);  // the floor faces +Y
  float r = clamp(mat.z, 0.0, 1.0), f0 = 0.04;  // the stage's floor_roughness or the reflector's own
  float fresnel = f0 + (max(1.0 - r, f0) - f0) * pow(1.0 - nv, 5.0);
  float fade = reflector ? 1.0 : 1.0 - smoothstep(0.5, 1.0, length(pos.xz - frame.stage.xz) / max(frame.stage.w, 1e-30));
  vec2 m = vec2(1.0 - uv.x, uv.y);
  vec3 light;
  float coverage;
  if (RAW != 0) {
    vec4 s = texelFetch(reflection, clamp(ivec2(m * vec2(textureSize(reflection, 0))), ivec2(0), textureSize(reflection, 0) - 1), 0);
    light = s.a >= 0.0 ? s.rgb : vec3(0.0);
    coverage = s.a >= 0.0 ? 1.0 : 0.0;
  } else {
    vec4 s = textureLod(reflection, m, 0.0);
    light = s.rgb;
    coverage = clamp(s.a, 0.0, 1.0);
  }
  // The environment's specular on the floor, as the lighting added it (before occlusion).
  vec3 env_specular;
  if (frame.ambient_sky.w > 0.5) {
    env_specular = texelFetch(ambient_specular, p, 0).rgb;
  } else {
    Surface s;
    s.position = pos;
    s.normal = vec3(0.0, 1.0, 0.0);
    s.albedo = vec3(frame.tonemap.w);  // the stage's albedo (a metal reflector's own F0 is not read here)
    s.metallic = mat.x;
    s.reflectivity = mat.y;
    s.roughness = mat.z;
    s.occlusion = 1.0;
    s.coat = 0.0;
    s.coat_roughness = 0.0;
    s.coat_normal = s.normal;
    s.sheen_color = vec3(0.0);
    s.sheen_roughness = 0.0;
    s.sheen_albedo = 0.0;
    s.sheen_norm = 1.0;
    vec3 unused;
    hemisphere_ambient(s, view_direction(pos), frame.ambient_sky.rgb, frame.ambient_ground.rgb, unused, env_specular);
  }
  vec3 c = max(base.rgb - finite_or_zero(env_specular) * (coverage * fade), vec3(0.0)) + finite_or_zero(light) * (fresnel * fade);
  o_color = vec4(min(c, vec3(SR_HDR_MAX)), base.a);
}
