#include "reference/shadow_reference.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "reference/sampling.h"

namespace showroom::reference {

namespace {
// The light's path to p (unit normal n, facing away from the light) from the first surface a ray
// from the light's centre meets: for a directional light from beyond the scene's bounds. -1
// where that surface is p's own (within offset_origin's distance) or nothing is met.
float light_path(const RayScene& scene, glm::vec3 p, glm::vec3 n, const ShadowReferenceOptions& o) {
  glm::vec3 to_light;
  float from;
  if (o.positional) {
    glm::vec3 d = o.position - p;
    from = glm::length(d);
    if (!(from > 0.0f) || !std::isfinite(from)) return -1.0f;
    to_light = d / from;
  } else {
    to_light = glm::normalize(o.to_light);
    glm::vec3 centre = 0.5f * (o.bounds_min + o.bounds_max);
    from = glm::length(o.bounds_max - o.bounds_min) + glm::length(p - centre) + 1.0f;
    if (!std::isfinite(from)) return -1.0f;
  }
  if (!(glm::dot(n, to_light) <= 0.0f)) return -1.0f;  // lit from the front: no back light
  float t = scene.hit_distance(p + to_light * from, -to_light, 0.0f, from);
  if (t < 0.0f) return -1.0f;
  float path = from - t, own = glm::length(offset_origin(p, n) - p);
  return path > 2.0f * own ? path : -1.0f;
}
}  // namespace

std::vector<float> trace_shadow(const RayScene& scene, const std::vector<AoSample>& samples, const ShadowReferenceOptions& o,
                                std::vector<float>* paths) {
  std::vector<float> out(samples.size(), 1.0f);
  if (paths) paths->assign(samples.size(), -1.0f);
  const uint32_t rays = std::max(1u, o.rays);
  glm::vec3 w = glm::normalize(o.to_light), tx, ty;
  tangents(w, tx, ty);
  const float cos_cone = std::cos(std::clamp(o.cone, 0.0f, 1.5f));
  const float far = std::numeric_limits<float>::infinity();
  for_each_parallel(samples.size(), o.threads, [&](size_t k) {
    glm::vec3 p = samples[k].position, n = samples[k].normal;
    float nl = glm::length(n);
    if (!std::isfinite(nl) || std::abs(nl - 1.0f) > 1e-2f || !std::isfinite(p.x + p.y + p.z)) return;
    if (paths) (*paths)[k] = light_path(scene, p, n / nl, o);
    glm::vec3 origin = offset_origin(p, n / nl);
    uint32_t h = hash(uint32_t(k) * 0x9E3779B9u + o.seed);
    uint32_t lit = 0;
    if (o.positional) {
      glm::vec3 to = o.position - origin;
      float dist = glm::length(to);
      if (!(dist > 0.0f) || !std::isfinite(dist)) return;
      glm::vec3 lw = to / dist, lx, ly;
      if (glm::dot(-lw, o.axis) < o.cos_outer) return;  // outside the cone: lit
      tangents(lw, lx, ly);
      for (uint32_t r = 0; r < rays; ++r) {
        glm::vec2 uv = hammersley(r, rays, h);
        // Uniform over the disk's area: radius sqrt(u).
        float rr = o.radius * std::sqrt(uv.x), phi = 6.28318531f * uv.y;
        glm::vec3 target = o.position + lx * (rr * std::cos(phi)) + ly * (rr * std::sin(phi));
        glm::vec3 d = target - origin;
        float len = glm::length(d);
        if (!(len > 0.0f) || !scene.occluded(origin, d / len, 0.0f, len)) ++lit;
      }
      out[k] = float(lit) / float(rays);
      return;
    }
    for (uint32_t r = 0; r < rays; ++r) {
      glm::vec2 uv = hammersley(r, rays, h);
      // Uniform over the cone's solid angle: cos(theta) uniform in [cos(cone), 1].
      float c = 1.0f - uv.x * (1.0f - cos_cone), s = std::sqrt(std::max(0.0f, 1.0f - c * c)), phi = 6.28318531f * uv.y;
      glm::vec3 d = tx * (s * std::cos(phi)) + ty * (s * std::sin(phi)) + w * c;
      if (!scene.occluded(origin, d, 0.0f, far)) ++lit;
    }
    out[k] = float(lit) / float(rays);
  });
  return out;
}

}  // namespace showroom::reference
