#pragma once
// The bounce effect's irradiance probes (shaders/include/shared_structs.h's IrradianceGrid): where
// they stand, and their bake by the path tracer. shaders/bounce_probes.comp reads them per pixel.
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "shared_structs.h"

namespace showroom::pathtrace {
class PathScene;
}

namespace showroom::effects {

struct ProbeGrid {
  gpu::IrradianceGrid header{};
  // What follows the header in the shader's buffer: per probe 4 vec4 (the r, g and b SH
  // coefficients, then x 1 where the probe is used, 0 where it stands inside something), then per
  // probe SR_GRID_OCT^2 vec4 of its distance moments.
  std::vector<glm::vec4> data;
  uint32_t probes = 0, inside = 0;  // inside: probes whose rays met back faces more than a quarter of the time
  size_t bytes() const { return sizeof(header) + data.size() * sizeof(glm::vec4); }
};

// A grid over the box [lo, hi] (the scene's bounds with a margin, down to the stage's floor), with
// `along` probes on its longest axis and the same spacing on the others (at least 2 on each), or
// fewer along it where that would make more than `most` probes.
gpu::IrradianceGrid grid_layout(glm::vec3 lo, glm::vec3 hi, uint32_t along, uint32_t most);

// Traces `rays` rays from each probe (a spherical Fibonacci set, rotated per probe), each followed
// by the path tracer for `bounces` more bounces where it meets a surface, on the CPU's threads
// (cancellable: core/cancel.h). A probe's SH are of the light from surfaces only, as E / pi (the
// lighting's diffuse light before albedo): e(n) = c.x + dot(c.yzw, n) per channel.
ProbeGrid bake_grid(const pathtrace::PathScene& scene, const gpu::IrradianceGrid& layout, uint32_t rays, uint32_t bounces);

// The direction of octahedral coordinate e in [-1, 1]^2, z up: shaders/include/packing.glsl's
// decode_normal, which the shader's lookup of the distance moments inverts.
glm::vec3 octahedral_direction(glm::vec2 e);

}  // namespace showroom::effects
