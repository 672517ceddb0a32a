#pragma once
// What the path tracer traces: the scene's triangles (Embree, BLEND draws included), its materials
// with the request's overrides and textures, the stage's disc, the lights and the environment.
// Immutable once made; traced from any thread.
#include <memory>
#include <optional>
#include <unordered_map>
#include <vector>

#include <glm/glm.hpp>

#include "pathtrace/bsdf.h"
#include "pathtrace/lights.h"
#include "pathtrace/sampler.h"
#include "reference/ray_scene.h"
#include "scene/scene.h"

namespace showroom::pathtrace {

// The stage (studio.h's StageGeometry): a matte disc facing up on y = centre.y.
struct StageDisc {
  bool present = false;
  glm::vec3 centre{0.0f};
  float radius = 0.0f;
  SurfaceMaterial material;
};

// What a camera ray that meets nothing shows (shaders/include/combine.glsl's backdrop): the
// environment's image at `env_intensity`, or the gradient from `bottom` to `top`; alpha 0 when
// the image is transparent there.
struct Backdrop {
  EnvironmentLight environment;  // not sampled: seen, never a light
  glm::vec3 top{0.0f}, bottom{0.0f};
  bool clear = false;
};

struct SurfaceHit {
  float t = 0.0f;
  glm::vec3 position{0.0f};
  glm::vec3 normal{0.0f};       // shading (normal-mapped), facing the ray's origin
  glm::vec3 coat_normal{0.0f};
  glm::vec3 face_normal{0.0f};  // facing the ray's origin
  bool front = true;            // the side the geometry's normals face
  bool stage = false;
  uint32_t prim = UINT32_MAX;   // the BVH's triangle (none for the stage)
  SurfaceMaterial material;
  // KHR_materials_volume inside this surface: Beer-Lambert sigma per world unit (0: none).
  glm::vec3 sigma{0.0f};
};

class PathScene {
 public:
  PathScene(const scene::Scene& scene, std::shared_ptr<const reference::RayScene> rays, std::vector<scene::Material> materials,
            int variant, std::vector<scene::Light> lights, EnvironmentLight environment, StageDisc stage, Backdrop backdrop);
  // The first surface along dir (unit) within (0, tmax): MASK texels under their cutoff and BLEND
  // ones by (1 - alpha), drawn from `rng`, let the ray through.
  std::optional<SurfaceHit> intersect(glm::vec3 origin, glm::vec3 dir, float tmax, Sampler& rng) const;
  // Whether anything opaque lies along dir within (0, tmax) (cut-outs and alpha as intersect()'s;
  // glass blocks: light through it arrives by BSDF sampling).
  bool occluded(glm::vec3 origin, glm::vec3 dir, float tmax, Sampler& rng) const;

  // Emissive triangles as lights for next-event estimation, picked by emitted power (area times
  // the emissive factor's largest channel), a point uniform on the triangle; both sides emit.
  bool has_emitters() const { return !emitters_.empty(); }
  std::optional<LightSample> sample_emitter(glm::vec3 p, glm::vec2 u, float u_pick) const;
  // The solid-angle density at `from` with which sample_emitter() picks the point `hit` (0 when
  // its triangle is no emitter).
  float emitter_pdf(const SurfaceHit& hit, glm::vec3 from) const;

  const std::vector<SceneLight>& lights() const { return lights_; }
  const EnvironmentLight& environment() const { return environment_; }
  const StageDisc& stage() const { return stage_; }
  const Backdrop& backdrop() const { return backdrop_; }
  glm::vec3 backdrop_radiance(glm::vec3 dir) const;
  uint64_t triangles() const { return rays_->triangles(); }

 private:
  float stage_hit(glm::vec3 o, glm::vec3 d, float tmax) const;
  // The material at a triangle hit, and its alpha (1 for OPAQUE).
  SurfaceHit shade(const reference::RayHit& h, glm::vec3 origin, glm::vec3 dir, float* alpha) const;
  glm::vec4 texture(const scene::TextureRef& ref, glm::vec2 uv0, glm::vec2 uv1, bool srgb) const;
  glm::vec3 emission(const scene::Material& m, glm::vec2 uv0, glm::vec2 uv1) const;
  struct Emitter {
    uint32_t prim;
    float area;
  };

  const scene::Scene& scene_;
  std::shared_ptr<const reference::RayScene> rays_;
  std::vector<scene::Material> materials_;
  std::vector<uint32_t> draw_material_;
  bool any_alpha_ = false;  // a MASK or BLEND draw: occluded() cannot take Embree's any-hit answer
  std::vector<SceneLight> lights_;
  EnvironmentLight environment_;
  StageDisc stage_;
  Backdrop backdrop_;
  std::vector<Emitter> emitters_;
  std::vector<double> emitter_cdf_;  // emitters_.size() + 1, normalized
  std::vector<float> emitter_prob_;  // per emitter: its share of the power
  std::unordered_map<uint32_t, uint32_t> emitter_of_prim_;
};

}  // namespace showroom::pathtrace
