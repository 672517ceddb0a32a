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
// The lookup is perturbed by the floor's own normals, as the Porsche showcase's floor is (seed:
// "Blurred reflections"): the ray reflected about the G-buffer normal, mirrored, and followed as
// far beyond the floor as the floor is from the camera (the one distance the pass knows), lands
// at another texel of the mirrored render. A flat normal lands on the pixel's own mirror texel.
// The Fresnel uses the reflector's own F0 (a metal's is its colour).
layout(set = 1, binding = 0) uniform sampler2D hdr;
layout(set = 1, binding = 1) uniform sampler2D depth;       // the G-buffer's
layout(set = 1, binding = 2) uniform sampler2D gmaterial;   // material.w below 0.75: the stage; SR_GBUFFER_REFLECTOR: a reflector
layout(set = 1, binding = 3) uniform sampler2D reflection;  // premultiplied colour and coverage; RAW: the render itself
layout(set = 1, binding = 4) uniform sampler2D ambient_specular;  // the ibl effect's, where SR_INPUT_AMBIENT_MAPS is set
layout(set = 1, binding = 5) uniform sampler2D gnormal;
layout(set = 1, binding = 6) uniform sampler2D galbedo;
layout(constant_id = 0) const int RAW = 0;                  // 1: the mirror rung, alpha a sigma (below 0: nothing)
layout(constant_id = 1) const int TARGET = 0;               // whose pixels reflect: 0 the stage's, 1 the planar reflectors'
layout(constant_id = 2) const int PERTURB = 1;              // 0: the reference's texels, one floor pixel's lobe each: unperturbed
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;

// Where the screen shows a world point (uv in [0, 1], y down, as gl_FragCoord); w <= 0: behind.
vec3 screen_of(vec3 x) {
  vec4 c = frame.view_proj * vec4(x, 1.0);
  return vec3(c.xy / c.w * 0.5 + 0.5, c.w);
}

// The mirror texel the ray reflected about n reaches (see the header), or the flat one.
vec2 perturbed_uv(vec2 uv, vec3 pos, vec3 v, vec3 n) {
  vec3 np = frame.mirror_plane.xyz;
  vec3 r = reflect(-v, n);
  vec3 d = reflect(r, np);            // mirrored in the plane: it goes on behind the floor
  if (!(dot(d, np) < 0.0)) return uv;  // the perturbed ray dips into the floor: keep the flat lookup
  float l = distance(frame.camera_pos.xyz, pos);
  if (frame.camera_pos.w > 0.5) l = abs((frame.view * vec4(pos, 1.0)).z);
  vec3 a = screen_of(pos + d * l), b = screen_of(pos - v * l);
  // Behind the eye, or heading for its plane (a tiny w: a huge jump), keeps the flat lookup.
  if (!(a.z > 0.1 * b.z && b.z > 0.0)) return uv;
  vec2 delta = a.xy - b.xy;
  if (!all(lessThan(abs(delta), vec2(1e30)))) return uv;  // NaN or Inf, before the clamp hides it
  return uv + clamp(delta, vec2(-0.25), vec2(0.25));        // "a bit": a quarter screen at most
}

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
  vec3 v = view_direction(pos);
  vec3 n = decode_normal(texelFetch(gnormal, p, 0).xy);
  if (!(dot(n, frame.mirror_plane.xyz) > 0.0)) n = frame.mirror_plane.xyz;  // facing away from the eye's side: noise
  Surface s;
  s.position = pos;
  s.normal = n;
  s.albedo = clamp(texelFetch(galbedo, p, 0).rgb, 0.0, 1.0);
  s.metallic = clamp(mat.x, 0.0, 1.0);
  s.reflectivity = clamp(mat.y, 0.0, 1.0);
  s.f90 = 1.0;  // the stage's floor, or a reflector (whose own specular factor this pass leaves out)
  s.roughness = clamp(mat.z, 0.0, 1.0);  // the stage's floor_roughness or the reflector's own
  float nv = clamp(dot(n, v), 0.0, 1.0);
  vec3 f0 = surface_f0(s);
  vec3 fresnel = f0 + (max(vec3(1.0 - s.roughness), f0) - f0) * pow(1.0 - nv, 5.0);
  float fade = reflector ? 1.0 : 1.0 - smoothstep(0.5, 1.0, length(pos.xz - frame.stage.xz) / max(frame.stage.w, 1e-30));
  vec2 q = PERTURB != 0 ? perturbed_uv(uv, pos, v, n) : uv;
  vec2 m = vec2(1.0 - q.x, q.y);
  vec3 light;
  float coverage;
  if (RAW != 0) {
    vec4 t = texelFetch(reflection, clamp(ivec2(m * vec2(textureSize(reflection, 0))), ivec2(0), textureSize(reflection, 0) - 1), 0);
    light = t.a >= 0.0 ? t.rgb : vec3(0.0);
    coverage = t.a >= 0.0 ? 1.0 : 0.0;
  } else {
    vec4 t = textureLod(reflection, m, 0.0);
    light = t.rgb;
    coverage = clamp(t.a, 0.0, 1.0);
  }
  // The environment's specular on the floor, as the lighting added it (before occlusion).
  vec3 env_specular;
  if ((frame.inputs.x & SR_INPUT_AMBIENT_MAPS) != 0) {
    env_specular = texelFetch(ambient_specular, p, 0).rgb;
  } else {
    s.occlusion = 1.0;
    s.coat = 0.0;
    s.coat_roughness = 0.0;
    s.coat_normal = s.normal;
    s.sheen_color = vec3(0.0);
    s.sheen_roughness = 0.0;
    s.sheen_albedo = 0.0;
    s.sheen_norm = 1.0;
    vec3 unused;
    hemisphere_ambient(s, v, frame.ambient_sky.rgb, frame.ambient_ground.rgb, unused, env_specular);
  }
  vec3 c = max(base.rgb - finite_or_zero(env_specular) * (coverage * fade), vec3(0.0)) + finite_or_zero(light) * (fresnel * fade);
  o_color = vec4(min(c, vec3(SR_HDR_MAX)), base.a);
}
