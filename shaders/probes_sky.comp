#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "environment.glsl"
#include "brdf.glsl"
// What a reflection probe's capture (renderer/effects/probes.cpp) shows where no geometry is:
// the environment along each texel's world direction, at the frame's rotation and intensity,
// into mip 0 of the capture cube before the scene is drawn over it. Black without an
// environment (frame.env.x is 0 then). Where the probe holds the stage (the scene's own probe),
// the stage's disc below the capture point, shaded as the lighting shades it (stage.frag's
// surface) but unshadowed and under the environment's hemisphere (brdf.glsl's
// hemisphere_ambient): the capture's draws have no shadows either.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0) uniform sampler2D env_source;
layout(set = 1, binding = 1, rgba32f) uniform writeonly image2DArray cube;
// size: x face size, y 1 where an environment is bound, z 1 where the stage is in the capture; eye: its point
layout(push_constant) uniform Push { ivec4 size; vec4 eye; } push;

vec3 stage_radiance(vec3 eye, vec3 p) {
  Surface s;
  s.position = p;
  s.normal = vec3(0.0, 1.0, 0.0);
  s.albedo = clamp(frame.stage_surface.yzw, 0.0, 1.0);
  s.metallic = 0.0;
  s.roughness = clamp(frame.stage_surface.x, 0.0, 1.0);
  s.reflectivity = 0.5;
  s.f90 = 1.0;
  s.occlusion = 1.0;
  s.coat = 0.0;
  s.coat_roughness = 0.0;
  s.coat_normal = s.normal;
  s.sheen_color = vec3(0.0);
  s.sheen_roughness = 0.0;
  s.sheen_albedo = 0.0;
  s.sheen_norm = 0.0;
  vec3 v = normalize(eye - p), ad, as, diffuse, specular;
  hemisphere_ambient(s, v, frame.ambient_sky.rgb, frame.ambient_ground.rgb, ad, as);
  shade_all(s, v, vec4(1.0), ad, as, diffuse, specular);
  return diffuse * s.albedo + specular;
}

void main() {
  ivec3 p = ivec3(gl_GlobalInvocationID);
  int n = push.size.x;
  if (p.x >= n || p.y >= n) return;
  vec3 radiance = vec3(0.0);
  vec3 d = cube_direction(p.xy, p.z, n);
  if (push.size.y != 0) radiance = textureLod(env_source, equirect_uv(env_from_world(d, frame.env.yz)), 0.0).rgb * frame.env.x;
  vec3 eye = push.eye.xyz;
  float below = eye.y - frame.stage.y;
  if (push.size.z != 0 && below > 0.0 && d.y < 0.0) {
    vec3 hit = eye + d * (below / -d.y);
    hit.y = frame.stage.y;
    if (length(hit.xz - frame.stage.xz) < frame.stage.w) radiance = stage_radiance(eye, hit);
  }
  imageStore(cube, p, vec4(min(finite_or_zero(radiance), vec3(SR_HDR_MAX)), 1.0));
}
