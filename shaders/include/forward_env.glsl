// Set 2 of the forward passes (renderer/passes/forward_blend.cpp): the environment's split-sum
// inputs, read where SR_INPUT_AMBIENT_MAPS or _CUBE says the ibl effect runs (else the hemisphere).
#include "environment.glsl"
#include "ibl.glsl"
layout(set = 2, binding = 0) uniform samplerCube env_specular;
layout(set = 2, binding = 1) uniform sampler2D env_dfg;
layout(set = 2, binding = 2, std430) readonly buffer ForwardEnvBlock { EnvironmentLight env_light; };

vec3 ibl_reflected(vec3 p, vec3 d, float r) {
  return textureLod(env_specular, env_from_world(d, frame.env.yz), r * (env_light.maps.x - 1.0)).rgb * frame.env.x;
}

// The ambient light of a forward-shaded surface, before occlusion (as ibl.comp's prefiltered).
void forward_ambient(Surface s, vec3 v, out vec3 diffuse, out vec3 specular) {
  if ((frame.inputs.x & (SR_INPUT_AMBIENT_MAPS | SR_INPUT_AMBIENT_CUBE)) == 0) {
    hemisphere_ambient(s, v, frame.ambient_sky.rgb, frame.ambient_ground.rgb, diffuse, specular);
    return;
  }
  split_sum_ambient(s, v, env_dfg, sh9(env_light.sh, env_from_world(s.normal, frame.env.yz)) * frame.env.x, diffuse, specular);
}
