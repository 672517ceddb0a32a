#pragma once
// The scene's triangles for ray tracing on the CPU with Embree 3: the reference that the
// screen-space effects are measured against. Built from the same flattened world-space vertex
// and index arrays the G-buffer draws (scene::Scene), so both see the same geometry.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>

#include <glm/glm.hpp>

#include "scene/scene.h"

namespace showroom::reference {

// The first surface a ray meets: where, which draw, and its normal there.
struct RayHit {
  float t = 0.0f;
  uint32_t draw = UINT32_MAX;  // index into scene::Scene::draws (UINT32_MAX: a scene without draws)
  glm::vec3 normal{0.0f};      // the vertex normals interpolated at the hit, unit, facing the ray's origin
  // Where on which triangle (the path tracer interpolates the vertices' other attributes): the
  // triangle's vertex indices, Embree's barycentrics (P = (1-u-v) v0 + u v1 + v v2), its face
  // normal facing the ray's origin, and whether the ray met the side the vertex normals face.
  uint32_t prim = 0;  // the BVH's triangle (RayScene::triangle())
  std::array<uint32_t, 3> vertices{0, 0, 0};
  glm::vec2 barycentric{0.0f};
  glm::vec3 face_normal{0.0f};
  bool front = true;
};

class RayScene {
 public:
  // Builds the BVH over the triangles of the draws the G-buffer holds: OPAQUE and MASK materials
  // (MASK cut-outs are not cut), not BLEND ones, so that a reference traced from the G-buffer sees
  // what the screen-space estimates see and only the estimate differs. A scene made of vertices
  // and indices alone (no draws) is taken whole.
  // `variant`: the KHR_materials_variants index whose materials decide which draws are BLEND
  // (-1: the default materials). `with_blend`: BLEND draws too (the path tracer, which lets light
  // through them by their alpha and transmission).
  explicit RayScene(const scene::Scene& scene, int variant = -1, bool with_blend = false);
  ~RayScene();
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;

  // The distance to the first hit along `dir` (unit) from `origin` within (tnear, tfar), or a
  // negative number for none. Thread-safe.
  float hit_distance(const glm::vec3& origin, const glm::vec3& dir, float tnear, float tfar) const;
  // The first hit along `dir` (unit) within (tnear, tfar), with its draw and normal. Thread-safe.
  std::optional<RayHit> intersect(const glm::vec3& origin, const glm::vec3& dir, float tnear, float tfar) const;
  // Whether anything lies along `dir` within (tnear, tfar): the cheaper query. Thread-safe.
  bool occluded(const glm::vec3& origin, const glm::vec3& dir, float tnear, float tfar) const;

  // The BVH's triangle `prim` (0 .. triangles() - 1): its vertex indices and its draw.
  std::array<uint32_t, 3> triangle(uint32_t prim) const;
  uint32_t triangle_draw(uint32_t prim) const;

  double build_ms() const { return build_ms_; }
  uint64_t triangles() const { return triangles_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  double build_ms_ = 0.0;
  uint64_t triangles_ = 0;
};

}  // namespace showroom::reference
