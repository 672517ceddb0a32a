#include "studio.h"

#include <algorithm>
#include <cmath>

namespace showroom {

std::vector<scene::Light> frame_lights(const scene::Scene& scene) {
  if (!scene.lights.empty()) return scene.lights;
  // A neutral three-point studio rig (key, fill, rim) for scenes that bring no lights.
  auto dir = [](glm::vec3 d) { return glm::normalize(d); };
  scene::Light key, fill, rim;
  key.direction = dir({-0.5f, -0.8f, -0.45f});
  key.color = {1.0f, 0.97f, 0.92f};
  key.intensity = 2.6f;
  fill.direction = dir({0.8f, -0.35f, -0.3f});
  fill.color = {0.85f, 0.9f, 1.0f};
  fill.intensity = 0.7f;
  rim.direction = dir({0.1f, -0.4f, 0.9f});
  rim.color = {1.0f, 1.0f, 1.0f};
  rim.intensity = 1.4f;
  // The key casts, a soft light of 3 degrees; fill and rim light the shadows' sides.
  key.angular_diameter = 0.0524f;
  fill.cast_shadows = rim.cast_shadows = false;
  return {key, fill, rim};
}

int shadowed_light(const std::vector<scene::Light>& lights) {
  for (size_t i = 0; i < lights.size(); ++i)
    if (lights[i].cast_shadows && lights[i].type == scene::LightType::directional) return int(i);
  for (size_t i = 0; i < lights.size(); ++i)
    if (lights[i].cast_shadows && lights[i].type == scene::LightType::spot) return int(i);
  return -1;
}

void studio_constants(gpu::FrameUniforms& u, const scene::Scene& scene, const FrameSettings& settings,
                      const std::vector<scene::Light>& lights) {
  // Studio ambient: full strength with the default rig, dimmer when the scene brings its own lights.
  float ambient = scene.lights.empty() ? 1.0f : 0.25f;
  u.ambient_sky = glm::vec4(glm::vec3(0.42f, 0.45f, 0.5f) * ambient, 0.0f);
  u.ambient_ground = glm::vec4(glm::vec3(0.16f, 0.15f, 0.14f) * ambient, 0.0f);
  u.background_top = glm::vec4(0.32f, 0.34f, 0.37f, 1.0f);
  u.background_bottom = glm::vec4(0.07f, 0.07f, 0.08f, 1.0f);
  u.tonemap = glm::vec4(settings.exposure, 0, 0, 0);
  int op = settings.tonemap == Tonemap::aces ? SR_TONEMAP_ACES
           : settings.tonemap == Tonemap::pbr_neutral ? SR_TONEMAP_PBR_NEUTRAL : SR_TONEMAP_LINEAR;
  u.counts = glm::ivec4(int(lights.size()), op, shadowed_light(lights), 0);
}

void pack_lights(const std::vector<scene::Light>& lights, gpu::LightData* ld) {
  for (size_t i = 0; i < lights.size(); ++i) {
    const scene::Light& l = lights[i];
    int type = l.type == scene::LightType::directional ? SR_LIGHT_DIRECTIONAL
               : l.type == scene::LightType::point     ? SR_LIGHT_POINT : SR_LIGHT_SPOT;
    float cos_outer = std::cos(l.outer_cone), cos_inner = std::cos(l.inner_cone);
    ld[i].position_range = glm::vec4(l.position, l.range);
    ld[i].direction_type = glm::vec4(l.direction, float(type));
    ld[i].color_intensity = glm::vec4(l.color, l.intensity);
    ld[i].spot = glm::vec4(cos_outer, 1.0f / std::max(cos_inner - cos_outer, 1e-4f), 0, 0);
  }
}

}  // namespace showroom
