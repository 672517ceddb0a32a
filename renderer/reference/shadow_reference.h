#pragma once
// Shadows by ray tracing (the `shadows:reference` rung and the ladder's truth): from each pixel's
// G-buffer position, offset along its normal, `rays` directions spread uniformly over the solid
// angle of a directional light's disk (a cone of half-angle `cone`), or to points spread
// uniformly over a spot light's disk (radius `radius` about `position`, facing the receiver);
// visibility is the fraction that reach the light unblocked.
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "reference/ao_reference.h"
#include "reference/ray_scene.h"

namespace showroom::reference {

struct ShadowReferenceOptions {
  glm::vec3 to_light{0, 1, 0};  // unit, towards the light's centre
  float cone = 0.0f;            // half-angle of the light's disk, radians (0: a point-like sun)
  bool positional = false;      // a spot light at `position`, of radius `radius` (0: a point)
  glm::vec3 position{0.0f};
  float radius = 0.0f;
  // Outside the spot's cone (around `axis`, the direction it shines) visibility is 1, as the
  // shadow map rungs have it: the light does not reach there.
  glm::vec3 axis{0.0f, -1.0f, 0.0f};
  float cos_outer = -1.0f;
  uint32_t rays = 128;
  uint32_t seed = 1;
  // The scene's bounds (the back light's paths start beyond them towards a directional light).
  glm::vec3 bounds_min{0.0f}, bounds_max{0.0f};
  unsigned threads = 0;  // 0: the hardware's
};

// One visibility per sample, in [0, 1]; a sample with a normal that is not finite and unit length
// is lit (1), as the GPU rungs treat background.
// `paths` (when not null) gets, per sample facing away from the light, the light's path to it
// through what lies before it: from the first surface a ray from the light's centre meets on its
// way to the sample, as the shadow map holds it (shaders/shadows_lookup.comp), traced exactly; -1
// where that surface is the sample's own (a sheet) or for a sample facing the light.
std::vector<float> trace_shadow(const RayScene& scene, const std::vector<AoSample>& samples, const ShadowReferenceOptions& options,
                                std::vector<float>* paths = nullptr);

}  // namespace showroom::reference
