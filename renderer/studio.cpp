#include "studio.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/type_ptr.hpp>

namespace showroom {

std::vector<scene::Light> frame_lights(const scene::Scene& scene, const FrameSettings& settings) {
  LightRig rig = settings.lights;
  if (rig == LightRig::automatic)
    rig = !scene.lights.empty() ? LightRig::scene : settings.environment.id == "studio" ? LightRig::studio : LightRig::none;
  if (rig == LightRig::none) return {};
  if (rig == LightRig::scene) return scene.lights;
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
  // The key is a soft light of 3 degrees; all three cast, as they do in the path-traced truth.
  key.angular_diameter = 0.0524f;
  return {key, fill, rim};
}

std::vector<int> shadow_slots(const std::vector<scene::Light>& lights) {
  std::vector<int> slot(lights.size(), -1);
  int key = shadowed_light(lights), next = 1;
  if (key < 0) return slot;
  slot[size_t(key)] = 0;
  for (size_t i = 0; i < lights.size() && next < SR_MAX_SHADOWED_LIGHTS; ++i)
    if (int(i) != key && lights[i].cast_shadows &&
        (lights[i].type == scene::LightType::directional || lights[i].type == scene::LightType::spot))
      slot[i] = next++;
  return slot;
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

float environment_light_intensity(const scene::Scene& scene, const EnvironmentSettings& settings) {
  return settings.intensity * (settings.id == "studio" && !scene.lights.empty() ? 0.25f : 1.0f);
}

namespace {
// A light's irradiance on an upward face at p, unshadowed (brdf.glsl's light_incident times n.l).
glm::vec3 incident(const scene::Light& l, glm::vec3 p) {
  glm::vec3 to_light;
  float atten = 1.0f;
  if (l.type == scene::LightType::directional) {
    to_light = -glm::normalize(l.direction);
  } else {
    const glm::vec3 d = l.position - p;
    const float dist2 = std::max(glm::dot(d, d), 1e-8f);
    to_light = d / std::sqrt(dist2);
    atten = 1.0f / dist2;
    if (l.range > 0.0f) {
      const float r = dist2 / (l.range * l.range);
      atten *= std::clamp(1.0f - r * r, 0.0f, 1.0f);
    }
    if (l.type == scene::LightType::spot) {
      const float co = std::cos(l.outer_cone), ci = std::cos(l.inner_cone);
      const float t = std::clamp((glm::dot(glm::normalize(l.direction), -to_light) - co) / std::max(ci - co, 1e-4f), 0.0f, 1.0f);
      atten *= t * t;
    }
  }
  return l.color * l.intensity * atten * std::max(to_light.y, 0.0f);
}

// The lights' irradiance / pi on the stage's plane, unshadowed, averaged over 8 points of the rim
// of the stage a scene gets (studio.h's frame_stage): the path tracer's studio sweep (its
// backdrop_radiance, which is a colour by direction) below the horizon. The raster's sweep
// shades the plane at each point instead (combine.glsl's sweep).
glm::vec3 rim_light(const scene::Scene& scene, const std::vector<scene::Light>& lights) {
  const glm::vec3 c = scene.bounds.center();
  const float y = scene.bounds.empty() ? 0.0f : scene.bounds.min.y, radius = 4.0f * scene.bounds.radius();
  glm::vec3 direct(0.0f);
  for (int k = 0; k < 8; ++k) {
    const float a = float(k) * 0.785398f;
    const glm::vec3 p(c.x + radius * std::cos(a), y, c.z + radius * std::sin(a));
    for (const scene::Light& l : lights) direct += incident(l, p) / 3.14159265f;
  }
  direct /= 8.0f;
  return std::isfinite(direct.x + direct.y + direct.z) ? glm::max(direct, glm::vec3(0.0f)) : glm::vec3(0.0f);
}

// exposure=auto: one over the luminance of the light an upward face receives where the scene
// stands (under its bounds' centre, at their lowest y), as E / pi: the environment's (its SH) and
// every light's, unshadowed. PBR Neutral then shows a base colour facing up as picked (its white
// furnace); without light, 1.
float auto_exposure(const scene::Scene& scene, const std::vector<scene::Light>& lights, const environment::Lighting* env, float intensity) {
  glm::vec3 e = env ? environment::sh_irradiance(env->sh, glm::vec3(0.0f, 1.0f, 0.0f)) * intensity : glm::vec3(0.0f);
  const glm::vec3 c = scene.bounds.center();
  const glm::vec3 p(c.x, scene.bounds.empty() ? 0.0f : scene.bounds.min.y, c.z);
  for (const scene::Light& l : lights) e += incident(l, p) / 3.14159265f;
  const float y = 0.2126f * e.x + 0.7152f * e.y + 0.0722f * e.z;
  return std::isfinite(y) && y > 1e-6f ? std::clamp(1.0f / y, 1e-9f, 1e9f) : 1.0f;
}
}  // namespace

void studio_constants(gpu::FrameUniforms& u, const scene::Scene& scene, const FrameSettings& settings,
                      const std::vector<scene::Light>& lights, const StageGeometry& stage, const environment::Lighting* env) {
  const EnvironmentSettings& es = settings.environment;
  float intensity = env ? environment_light_intensity(scene, es) : 0.0f;
  // The hemisphere the lighting falls back to without the ibl effect.
  // Its irradiance / pi on an upward and a downward face (the SH), not the hemispheres' mean
  // radiance: what a face there receives, cosine-weighted, so that the floor under a draft frame
  // is as bright as under the ibl effect's (a studio's overhead softbox weighs more than its mean).
  auto irradiance = [&](glm::vec3 n) {
    const glm::vec3 e = environment::sh_irradiance(env->sh, n) * intensity;
    return std::isfinite(e.x + e.y + e.z) ? glm::max(e, glm::vec3(0.0f)) : glm::vec3(0.0f);
  };
  u.ambient_sky = glm::vec4(env ? irradiance(glm::vec3(0.0f, 1.0f, 0.0f)) : glm::vec3(0.0f), 0.0f);
  u.ambient_ground = glm::vec4(env ? irradiance(glm::vec3(0.0f, -1.0f, 0.0f)) : glm::vec3(0.0f), 0.0f);
  float angle = glm::radians(es.rotation_degrees);
  int background = es.background == Background::transparent ? SR_BACKGROUND_TRANSPARENT
                   : es.background == Background::studio      ? SR_BACKGROUND_STUDIO
                   : es.background == Background::env && env  ? SR_BACKGROUND_ENV
                                                              : SR_BACKGROUND_GRADIENT;
  u.env = glm::vec4(intensity, std::cos(angle), std::sin(angle), float(background));
  // The studio sweep (SR_BACKGROUND_STUDIO): the environment's irradiance / pi on an upward face
  // and backdrop_color's albedo; or the gradient (background=env without an environment to show,
  // background=color without a colour: the studio's dark one), or one colour.
  const glm::vec3 floor_albedo = glm::make_vec3(settings.floor_color.data());
  glm::vec3 top(0.32f, 0.34f, 0.37f), bottom(0.07f, 0.07f, 0.08f);
  if (background == SR_BACKGROUND_STUDIO) {
    bottom = glm::vec3(u.ambient_sky);  // the upward face's, as the hemisphere above has it
    top = glm::make_vec3(settings.backdrop_color.data());
  }
  if (es.background == Background::color && es.background_color) top = bottom = glm::make_vec3(es.background_color->data());
  u.background_top = glm::vec4(top, 0.0f);
  u.background_bottom = glm::vec4(bottom, 0.0f);
  // The environment image's intensity behind the scene (env_intensity: the studio's quarter is for light).
  u.backdrop = glm::vec4(env ? es.intensity : 0.0f, background == SR_BACKGROUND_STUDIO ? rim_light(scene, lights) : glm::vec3(0.0f));
  // The stage's roughness and albedo (stage.frag): a reflective floor is a darker, polished one
  // (a showroom's), of the request's roughness, so that what it mirrors shows.
  const bool reflective = stage.kind == StageKind::reflective_floor;
  u.tonemap = glm::vec4(settings.exposure ? *settings.exposure : auto_exposure(scene, lights, env, intensity), 0, 0, 0);
  u.stage_surface = glm::vec4(reflective ? settings.floor_roughness : 0.85f, reflective ? floor_albedo * 0.375f : floor_albedo);
  int op = settings.tonemap == Tonemap::aces ? SR_TONEMAP_ACES
           : settings.tonemap == Tonemap::pbr_neutral ? SR_TONEMAP_PBR_NEUTRAL : SR_TONEMAP_LINEAR;
  // counts.w: the stage (SR_STAGE_*), plus SR_STAGE_ALPHA when the image keeps an alpha channel
  // (the shadow catcher is then transparent around its darkening).
  int kind = stage.kind == StageKind::floor || stage.kind == StageKind::reflective_floor ? SR_STAGE_FLOOR : stage.kind == StageKind::shadow_catcher ? SR_STAGE_CATCHER : SR_STAGE_NONE;
  bool alpha = settings.format != ImageFormat::jpeg;  // JPEG alone has no alpha
  u.counts = glm::ivec4(int(lights.size()), op, shadowed_light(lights), kind | (alpha ? SR_STAGE_ALPHA : 0));
  u.stage = glm::vec4(stage.centre, stage.drawn() ? stage.radius : 0.0f);
}

void pack_lights(const std::vector<scene::Light>& lights, gpu::LightData* ld) {
  const std::vector<int> slots = shadow_slots(lights);
  for (size_t i = 0; i < lights.size(); ++i) {
    const scene::Light& l = lights[i];
    int type = l.type == scene::LightType::directional ? SR_LIGHT_DIRECTIONAL
               : l.type == scene::LightType::point     ? SR_LIGHT_POINT : SR_LIGHT_SPOT;
    float cos_outer = std::cos(l.outer_cone), cos_inner = std::cos(l.inner_cone);
    ld[i].position_range = glm::vec4(l.position, l.range);
    ld[i].direction_type = glm::vec4(l.direction, float(type));
    ld[i].color_intensity = glm::vec4(l.color, l.intensity);
    ld[i].spot = glm::vec4(cos_outer, 1.0f / std::max(cos_inner - cos_outer, 1e-4f), 0, 0);
    float radius = type == SR_LIGHT_DIRECTIONAL ? 0.5f * std::clamp(l.angular_diameter, 0.0f, 3.1f) : 0.0f;
    if (!std::isfinite(radius)) radius = 0.0f;
    ld[i].shadow_disk = glm::vec4(float(slots[i]), std::sin(radius), std::cos(radius), 0.0f);
  }
}

}  // namespace showroom
