// Shared by the shadow lookups (renderer/effects/shadows.cpp): the light being looked up and the
// shadow map test.
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"

// The light being looked up (shared_structs.h's ShadowLight): shadows_lookup.comp sets it before
// each light's helpers read it.
ShadowLight sh;

// The stored reversed depth at a texel, clamped to the map's edge.
float map_depth(sampler2D map, ivec2 texel) { return texelFetch(map, clamp(texel, ivec2(0), textureSize(map, 0) - 1), 0).r; }

// 1 where the stored occluder is not nearer the light than `z` (reversed depth: nearer is larger).
float shadow_test(sampler2D map, ivec2 texel, float z) { return map_depth(map, texel) > z ? 0.0 : 1.0; }
