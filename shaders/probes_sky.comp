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
// the stage's disc below the capture point, unshadowed (brdf.glsl's unshadowed_stage): the
// capture's draws have no shadows either.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0) uniform sampler2D env_source;
layout(set = 1, binding = 1, rgba32f) uniform writeonly image2DArray cube;
// size: x face size, y 1 where an environment is bound, z 1 where the stage is in the capture; eye: its point
layout(push_constant) uniform Push { ivec4 size; vec4 eye; } push;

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
    if (length(hit.xz - frame.stage.xz) < frame.stage.w) radiance = unshadowed_stage(hit, normalize(eye - hit), frame.ambient_sky.rgb, frame.ambient_ground.rgb);
  }
  imageStore(cube, p, vec4(min(finite_or_zero(radiance), vec3(SR_HDR_MAX)), 1.0));
}
