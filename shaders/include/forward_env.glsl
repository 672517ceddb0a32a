// Set 2 of the forward passes (renderer/passes/forward_blend.cpp): the environment's split-sum
// inputs, read where SR_INPUT_AMBIENT_MAPS says the ibl effect runs (else the hemisphere).
#include "environment.glsl"
#include "ibl.glsl"
layout(set = 2, binding = 0) uniform samplerCube env_specular;
layout(set = 2, binding = 1) uniform sampler2D env_dfg;
layout(set = 2, binding = 2, std430) readonly buffer ForwardEnvBlock { EnvironmentLight env_light; };

// The ambient light of a forward-shaded surface, before occlusion (as ibl.comp's prefiltered).
void forward_ambient(Surface s, vec3 v, out vec3 diffuse, out vec3 specular) {
  if ((frame.inputs.x & SR_INPUT_AMBIENT_MAPS) == 0) {
    hemisphere_ambient(s, v, frame.ambient_sky.rgb, frame.ambient_ground.rgb, diffuse, specular);
    return;
  }
  float intensity = frame.env.x;
  vec3 n = s.normal;
  float n_v = clamp(abs(dot(n, v)), 1e-4, 1.0);
  float r = clamp(s.roughness, 0.0, 1.0);
  float levels = env_light.maps.x - 1.0;
  vec3 single;
  vec3 weight = specular_weight(env_dfg, surface_f0(s), surface_f90(s), n_v, r, single);
  vec3 refl = env_from_world(dominant_direction(n, reflect(-v, n), max(r, MIN_ROUGHNESS)), frame.env.yz);
  specular = textureLod(env_specular, refl, r * levels).rgb * weight * intensity;
  vec3 irradiance = sh9(env_light.sh, env_from_world(n, frame.env.yz)) * intensity;  // over pi
  diffuse = irradiance * max(1.0 - weight, vec3(0.0));
  sheen_ambient(s, irradiance, diffuse, specular);
  if (s.coat > 0.0) {
    float c_v = clamp(abs(dot(s.coat_normal, v)), 1e-4, 1.0);
    float rc = clamp(s.coat_roughness, 0.0, 1.0);
    vec2 ab = textureLod(env_dfg, vec2(c_v, rc), 0.0).xy;
    float ec = (COAT_F0 * ab.x + ab.y) * s.coat;
    vec3 crefl = env_from_world(dominant_direction(s.coat_normal, reflect(-v, s.coat_normal), max(rc, MIN_ROUGHNESS)), frame.env.yz);
    diffuse *= 1.0 - ec;
    specular = specular * (1.0 - ec) + textureLod(env_specular, crefl, rc * levels).rgb * ec * intensity;
  }
}
