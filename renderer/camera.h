#pragma once
#include <glm/glm.hpp>

#include "core/settings.h"
#include "scene/scene.h"
#include "shared_structs.h"

namespace showroom {

// The view a frame is rendered from. Projections are reversed-Z (near at depth 1, far or
// infinity at 0) with Vulkan's clip conventions, so float depth keeps its precision at large
// near/far ratios.
struct View {
  glm::mat4 view{1.0f}, proj{1.0f};
  glm::vec3 eye{0.0f};
  bool orthographic = false;
  float znear = 0.1f, zfar = 0.0f;  // zfar 0: infinite
};

glm::mat4 reversed_perspective(float yfov, float aspect, float znear, float zfar);
glm::mat4 reversed_orthographic(float xmag, float ymag, float znear, float zfar);

// Picks the glTF camera, the eye/target of the request, or a camera that frames the scene's
// bounds. Throws RenderError for a camera index the scene lacks.
View make_view(const scene::Scene& scene, const FrameSettings& settings);

// The per-frame constants, with the corner rays of the position-reconstruction articles.
gpu::FrameUniforms frame_uniforms(const View& v, uint32_t width, uint32_t height);

}  // namespace showroom
