// Shared by the shadow lookups (renderer/effects/shadows.cpp): the push constants and the
// shadow map test.
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"

layout(push_constant) uniform ShadowPush {
  mat4 light;      // world to the light's clip space: xy in [-1, 1], z reversed (1 nearest the light)
  vec4 params;     // x: normal offset (texels), y: depth bias (texels), z: filter radius (texels), w: texel size (world units)
  vec4 to_light;   // xyz: unit vector towards the light, w: the light-space depth range (world units)
  ivec4 extent;    // xy: the frame's size, zw: the shadow map's
  vec4 soft;       // x: penumbra diameter (texels) per unit of d between occluder and receiver, y: the
                   // search area and largest penumbra (diameter, texels), z: MIN_VARIANCE (d^2 units)
} sh;

// 1 where the stored occluder is not nearer the light than `z` (reversed depth: nearer is larger).
float shadow_test(sampler2D map, ivec2 texel, float z) {
  return texelFetch(map, clamp(texel, ivec2(0), sh.extent.zw - 1), 0).r > z ? 0.0 : 1.0;
}
