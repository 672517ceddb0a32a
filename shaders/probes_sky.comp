#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "environment.glsl"
// What a reflection probe's capture (renderer/effects/probes.cpp) shows where no geometry is:
// the environment along each texel's world direction, at the frame's rotation and intensity,
// into mip 0 of the capture cube before the scene is drawn over it. Infinitely far, so the
// same for every probe. Black without an environment (frame.env.x is 0 then).
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0) uniform sampler2D env_source;
layout(set = 1, binding = 1, rgba32f) uniform writeonly image2DArray cube;
layout(push_constant) uniform Push { ivec4 size; } push;  // x face size, y 1: an environment is bound

void main() {
  ivec3 p = ivec3(gl_GlobalInvocationID);
  int n = push.size.x;
  if (p.x >= n || p.y >= n) return;
  vec3 radiance = vec3(0.0);
  if (push.size.y != 0) {
    vec3 d = cube_direction(p.xy, p.z, n);
    radiance = textureLod(env_source, equirect_uv(env_from_world(d, frame.env.yz)), 0.0).rgb * frame.env.x;
  }
  imageStore(cube, p, vec4(min(finite_or_zero(radiance), vec3(SR_HDR_MAX)), 1.0));
}
