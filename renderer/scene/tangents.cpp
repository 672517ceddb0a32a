#include "scene/tangents.h"

#include <cmath>

namespace showroom::scene {

std::vector<glm::vec4> generate_tangents(const std::vector<glm::vec3>& positions, const std::vector<glm::vec3>& normals,
                                         const std::vector<glm::vec2>& uvs, const std::vector<uint32_t>& indices) {
  size_t n = positions.size();
  std::vector<glm::vec3> tan(n, glm::vec3(0.0f)), bit(n, glm::vec3(0.0f));
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    uint32_t i0 = indices[t], i1 = indices[t + 1], i2 = indices[t + 2];
    glm::vec3 e1 = positions[i1] - positions[i0], e2 = positions[i2] - positions[i0];
    glm::vec2 d1 = uvs[i1] - uvs[i0], d2 = uvs[i2] - uvs[i0];
    float det = d1.x * d2.y - d2.x * d1.y;
    if (std::abs(det) < 1e-20f || !std::isfinite(det)) continue;  // degenerate UVs: no gradient
    float r = 1.0f / det;
    glm::vec3 s = (e1 * d2.y - e2 * d1.y) * r;
    glm::vec3 b = (e2 * d1.x - e1 * d2.x) * r;
    for (uint32_t i : {i0, i1, i2}) {
      tan[i] += s;
      bit[i] += b;
    }
  }
  std::vector<glm::vec4> out(n);
  for (size_t i = 0; i < n; ++i) {
    const glm::vec3& nn = normals[i];
    glm::vec3 t = tan[i] - nn * glm::dot(nn, tan[i]);
    float len = glm::length(t);
    if (!(len > 1e-12f) || !std::isfinite(len)) {
      // Any vector perpendicular to the normal keeps the basis valid.
      glm::vec3 a = std::abs(nn.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
      t = glm::normalize(glm::cross(a, nn));
    } else {
      t /= len;
    }
    float w = glm::dot(glm::cross(nn, t), bit[i]) < 0.0f ? -1.0f : 1.0f;
    out[i] = glm::vec4(t, w);
  }
  return out;
}

}  // namespace showroom::scene
