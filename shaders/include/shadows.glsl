// Shared by the shadow lookups (renderer/effects/shadows.cpp): the push constants and the
// shadow map test.
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"

// Every map holds reversed linear depth z = 1 - d, d the distance from the light's near plane
// along its axis over the depth range (shadows_depth.frag).
layout(push_constant) uniform ShadowPush {
  mat4 light;      // world to the light's clip space: xy in [-1, 1] (w: the distance along a spot light's axis)
  vec4 params;     // x: normal offset (texels), y: depth bias (texels), z: filter radius (texels),
                   // w: texel size (world units; a spot light's: per unit of distance)
  vec4 to_light;   // xyz: unit vector towards a directional light, a spot light's position; w: the depth range (world units)
  vec4 soft;       // x: penumbra diameter (texels) per unit of d between occluder and receiver (a spot
                   // light's: 2 radius / texel size), y: the search area and largest penumbra (diameter,
                   // texels), z: MIN_VARIANCE (d^2 units), w: a spot light's near plane distance
} sh;

// The stored reversed depth at a texel, clamped to the map's edge.
float map_depth(sampler2D map, ivec2 texel) { return texelFetch(map, clamp(texel, ivec2(0), textureSize(map, 0) - 1), 0).r; }

// 1 where the stored occluder is not nearer the light than `z` (reversed depth: nearer is larger).
float shadow_test(sampler2D map, ivec2 texel, float z) { return map_depth(map, texel) > z ? 0.0 : 1.0; }
