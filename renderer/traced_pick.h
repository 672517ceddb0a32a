#pragma once
// Picking by ray: the camera ray through a pixel's centre, traced on the CPU against the scene's
// Embree BVH (GpuScene::ray_scene, built once per variant and kept with the resident scene),
// instead of a render. Renderer::pick, the GPU path (ids pass and depth, unprojected), stays as
// the check the tests compare it with.
#include <cstdint>

#include <glm/glm.hpp>

#include "core/settings.h"
#include "gpu_scene.h"

namespace showroom {

struct TracedPick {
  bool hit = false;
  uint32_t node = 0, material = 0;  // the draw's node, and its material under the frame's variant
  glm::vec3 position{0.0f};         // world space
  glm::vec3 normal{0.0f};           // the interpolated vertex normal, unit, facing the camera
};

// What the frame `settings` shows at pixel (x, y), the same surfaces the G-buffer draws (OPAQUE
// and MASK; MASK cut-outs are not cut). Throws RenderError for a pixel outside the frame, a
// camera or variant the scene lacks.
TracedPick trace_pick(const GpuScene& gpu, const FrameSettings& settings, uint32_t x, uint32_t y);
// The same against `rays`, the BVH of `scene` for settings' variant (GpuScene::shared_ray_scene):
// CPU data only, so any thread may answer it while the scene and its BVH are kept alive.
TracedPick trace_pick(const scene::Scene& scene, const reference::RayScene& rays, const FrameSettings& settings, uint32_t x,
                      uint32_t y);
// The variant index settings name in `scene` (-1: none); throws invalid_input for one it lacks.
int pick_variant(const scene::Scene& scene, const FrameSettings& settings);

}  // namespace showroom
