#pragma once
// The path tracer's lights, each sampled by solid angle for next-event estimation and evaluated
// for a ray that meets it by chance (BSDF sampling), so the two are weighted by multiple importance
// sampling (Veach 1997, the power heuristic):
//  - the environment, importance-sampled from its texels' max(rgb) sin(theta) (piecewise constant,
//    as PBRT's infinite area light);
//  - a directional light as a disk of its angular diameter (the sun) of radiance E / (pi sin^2 a),
//    so its irradiance at normal incidence is the glTF's lux; a delta direction below 1e-4 rad;
//  - point and spot lights as spheres of their radius, of radiance I / (pi r^2) (the glTF's
//    candela seen from any side), a delta point at radius 0; the spot's cone and the range's
//    window as brdf.glsl's light_incident.
#include <memory>
#include <optional>
#include <vector>

#include <glm/glm.hpp>

#include "environment/environment.h"
#include "scene/scene.h"

namespace showroom::pathtrace {

struct LightSample {
  glm::vec3 wi{0.0f};        // towards the light
  float distance = 0.0f;     // to the emitting surface along wi (infinity: far away)
  glm::vec3 radiance{0.0f};  // arriving along wi (for a delta light, irradiance at normal incidence)
  float pdf = 0.0f;          // solid angle; 0 for a delta light
  bool delta = false;
};

class EnvironmentLight {
 public:
  EnvironmentLight() = default;  // none: black
  // `rotation`: (cos, sin) of the environment's rotation (shaders/include/environment.glsl's
  // env_from_world); `intensity` scales its radiance.
  // `sampled`: builds the distribution that sample() and pdf() need (not for a backdrop).
  EnvironmentLight(std::shared_ptr<const environment::EnvironmentImage> image, float intensity, glm::vec2 rotation,
                   bool sampled = true);
  bool present() const { return image_ != nullptr && total_ > 0.0; }  // a light to sample
  bool has_image() const { return image_ != nullptr; }
  glm::vec3 radiance(glm::vec3 world_dir) const;
  std::optional<LightSample> sample(glm::vec2 u) const;
  float pdf(glm::vec3 world_dir) const;

 private:
  glm::vec3 to_env(glm::vec3 d) const { return {rot_.x * d.x - rot_.y * d.z, d.y, rot_.y * d.x + rot_.x * d.z}; }
  glm::vec3 to_world(glm::vec3 e) const { return {rot_.x * e.x + rot_.y * e.z, e.y, -rot_.y * e.x + rot_.x * e.z}; }
  std::shared_ptr<const environment::EnvironmentImage> image_;
  float intensity_ = 0.0f;
  glm::vec2 rot_{1.0f, 0.0f};
  std::vector<float> row_cdf_;  // height + 1
  std::vector<float> col_cdf_;  // height x (width + 1)
  std::vector<float> weight_;   // per texel
  double total_ = 0.0;          // sum of weight_
};

// A punctual light of the scene (or the studio rig) as the path tracer sees it.
class SceneLight {
 public:
  explicit SceneLight(const scene::Light& light);
  std::optional<LightSample> sample(glm::vec3 p, glm::vec2 u) const;
  // What a ray from p along dir meets of it before `tmax`: its radiance and the density sample()
  // would have picked dir with; none when it misses or is a delta light.
  std::optional<LightSample> hit(glm::vec3 p, glm::vec3 dir, float tmax) const;
  bool delta() const { return delta_; }

 private:
  glm::vec3 emitted(glm::vec3 p) const;  // radiance (or intensity), spot cone and range at p
  scene::Light l_;
  bool delta_ = true;
  float cos_max_ = 1.0f, one_minus_cos_ = 0.0f;  // a directional light's disk
  glm::vec3 radiance_{0.0f};
};

float power_heuristic(float a, float b);

}  // namespace showroom::pathtrace
