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

bool has_own_floor(const scene::Scene& scene) {
  if (scene.bounds.empty()) return false;
  glm::vec3 size = scene.bounds.max - scene.bounds.min;
  float flat = 0.02f * scene.bounds.radius();
  for (const scene::Draw& d : scene.draws) {
    glm::vec3 ds = d.bounds_max - d.bounds_min;
    if (ds.y <= flat && d.bounds_min.y - scene.bounds.min.y <= flat && ds.x >= 0.5f * size.x && ds.z >= 0.5f * size.z)
      return true;
  }
  return false;
}

StageGeometry frame_stage(const scene::Scene& scene, const FrameSettings& settings) {
  StageGeometry s;
  if (scene.bounds.empty() || settings.stage == StageKind::none) return s;
  s.kind = settings.stage == StageKind::automatic ? (has_own_floor(scene) ? StageKind::none : StageKind::floor) : settings.stage;
  glm::vec3 c = scene.bounds.center();
  s.centre = glm::vec3(c.x, scene.bounds.min.y, c.z);
  s.radius = 4.0f * scene.bounds.radius();
  if (!(s.radius > 0.0f) || !std::isfinite(s.radius)) s.kind = StageKind::none;
  return s;
}

void studio_constants(gpu::FrameUniforms& u, const scene::Scene& scene, const FrameSettings& settings,
                      const std::vector<scene::Light>& lights, const StageGeometry& stage) {
  // Studio ambient: full strength with the default rig, dimmer when the scene brings its own lights.
  float ambient = scene.lights.empty() ? 1.0f : 0.25f;
  u.ambient_sky = glm::vec4(glm::vec3(0.42f, 0.45f, 0.5f) * ambient, 0.0f);
  u.ambient_ground = glm::vec4(glm::vec3(0.16f, 0.15f, 0.14f) * ambient, 0.0f);
  u.background_top = glm::vec4(0.32f, 0.34f, 0.37f, 1.0f);
  u.background_bottom = glm::vec4(0.07f, 0.07f, 0.08f, 1.0f);
  u.tonemap = glm::vec4(settings.exposure, 0, 0, 0);
  int op = settings.tonemap == Tonemap::aces ? SR_TONEMAP_ACES
           : settings.tonemap == Tonemap::pbr_neutral ? SR_TONEMAP_PBR_NEUTRAL : SR_TONEMAP_LINEAR;
  // counts.w: the stage (SR_STAGE_*), plus SR_STAGE_ALPHA when the image keeps an alpha channel
  // (the shadow catcher is then transparent around its darkening).
  int kind = stage.kind == StageKind::floor ? SR_STAGE_FLOOR : stage.kind == StageKind::shadow_catcher ? SR_STAGE_CATCHER : SR_STAGE_NONE;
  bool alpha = settings.format == ImageFormat::png || settings.format == ImageFormat::exr;
  u.counts = glm::ivec4(int(lights.size()), op, shadowed_light(lights), kind | (alpha ? SR_STAGE_ALPHA : 0));
  u.stage = glm::vec4(stage.centre, stage.drawn() ? stage.radius : 0.0f);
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
