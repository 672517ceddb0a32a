#pragma once
// Where a shadow map looks (renderer/effects/shadows.cpp): the light's view and projection fitted
// to what the frame needs. A directional light's orthographic map covers, across the light,
// only the receivers the camera can see (the scene's bounds and the stage, clipped by the view
// frustum) and, along it, every caster between them and the light; a spot light's perspective
// map covers its cone.
#include <vector>

#include <glm/glm.hpp>

#include "camera.h"
#include "scene/scene.h"
#include "studio.h"

namespace showroom::effects {

struct LightFit {
  glm::mat4 view{1.0f}, proj{1.0f};
  glm::vec3 eye{0.0f};
  float texel = 0, depth_range = 1;  // texel: world units (a spot light's: per unit of distance)
  float near = 0;                    // a spot light's near plane
  bool perspective = false;
};

// The vertices of the convex region where a box meets the view's frustum (its far plane, for an
// infinite projection, just past the box's farthest corner); empty when they do not meet.
std::vector<glm::vec3> visible_part(const glm::vec3& lo, const glm::vec3& hi, const View& view);

// What a directional light's map must hold: the receivers (visible parts of the bounds and of
// the stage's square) and the casters (the bounds' corners).
struct FitRegion {
  std::vector<glm::vec3> receivers, casters;
};
FitRegion directional_region(const scene::Bounds& bounds, const StageGeometry& stage, const View& view);
// The same for every view (issue 40): the bounds' corners, and of the stage what their shadow
// can fall on: for a light shining down along `dir` the corners projected along it onto the
// stage's plane, kept inside its square; else (a spot light: `dir` zero) the whole square. A map
// fitted to it may be drawn once and kept while the camera moves.
FitRegion scene_region(const scene::Bounds& bounds, const StageGeometry& stage, glm::vec3 dir = glm::vec3(0.0f));

// Orthographic, looking along `dir`: across it the receivers (no wider than the casters: a
// receiver beside every caster is lit anyway) and `margin` texels more where casters lie beyond
// them (the soft rungs' filters reach that far), along it receivers and casters.
LightFit fit_directional(const FitRegion& region, glm::vec3 dir, uint32_t size, float margin = 1.0f);
// Perspective, from the light along its axis over its cone; near and far around `points`.
LightFit fit_spot(const std::vector<glm::vec3>& points, const scene::Light& light, uint32_t size);

}  // namespace showroom::effects
