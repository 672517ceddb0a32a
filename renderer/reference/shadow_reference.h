#pragma once
// Shadows by ray tracing (the `shadows:reference` rung and the ladder's truth): from each pixel's
// G-buffer position, offset along its normal, `rays` directions spread uniformly over the solid
// angle of a directional light's disk (a cone of half-angle `cone`); visibility is the fraction
// that reach the sky unblocked.
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "reference/ao_reference.h"
#include "reference/ray_scene.h"

namespace showroom::reference {

struct ShadowReferenceOptions {
  glm::vec3 to_light{0, 1, 0};  // unit, towards the light's centre
  float cone = 0.0f;            // half-angle of the light's disk, radians (0: a point-like sun)
  uint32_t rays = 128;
  uint32_t seed = 1;
  unsigned threads = 0;  // 0: the hardware's
};

// One visibility per sample, in [0, 1]; a sample with a normal that is not finite and unit length
// is lit (1), as the GPU rungs treat background.
std::vector<float> trace_shadow(const RayScene& scene, const std::vector<AoSample>& samples, const ShadowReferenceOptions& options);

}  // namespace showroom::reference
