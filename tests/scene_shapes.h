#pragma once
// Scenes built in code for the tests: spheres, floors and boxes as scene::Scene draws, and a
// Lambert material.
#include <array>
#include <cmath>
#include <glm/glm.hpp>

#include "scene/scene.h"

namespace showroom::test {

inline constexpr float kShapesPi = 3.14159265358979f;

// Appends a UV sphere with its normals as one draw of material `material`, its front faces out.
inline void add_sphere(scene::Scene& s, glm::vec3 centre, float r, uint32_t material, int segments = 96) {
  uint32_t base = uint32_t(s.vertices.size()), first = uint32_t(s.indices.size());
  int rings = segments / 2;
  for (int i = 0; i <= rings; ++i)
    for (int j = 0; j <= segments; ++j) {
      float theta = kShapesPi * i / rings, phi = 2 * kShapesPi * j / segments;
      scene::Vertex v;
      v.normal = glm::vec3(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
      v.position = centre + r * v.normal;
      s.vertices.push_back(v);
      s.bounds.add(v.position);
    }
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      uint32_t a = base + i * (segments + 1) + j, b = a + segments + 1;
      s.indices.insert(s.indices.end(), {a, a + 1, b, a + 1, b + 1, b});  // counter-clockwise seen from outside, as glTF's
    }
  scene::Draw d;
  d.first_index = first;
  d.index_count = uint32_t(s.indices.size()) - first;
  d.material = material;
  s.draws.push_back(d);
}

// A quad of corners a, b, c, d (in order around it) facing `normal`, as one draw.
inline void add_quad(scene::Scene& s, std::array<glm::vec3, 4> corners, glm::vec3 normal, uint32_t material) {
  uint32_t base = uint32_t(s.vertices.size()), first = uint32_t(s.indices.size());
  for (glm::vec3 c : corners) {
    scene::Vertex v;
    v.position = c;
    v.normal = normal;
    s.vertices.push_back(v);
    s.bounds.add(v.position);
  }
  // Wound counter-clockwise seen from the side the normal faces.
  bool ccw = glm::dot(glm::cross(corners[1] - corners[0], corners[2] - corners[0]), normal) > 0.0f;
  if (ccw)
    s.indices.insert(s.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  else
    s.indices.insert(s.indices.end(), {base, base + 2, base + 1, base, base + 3, base + 2});
  scene::Draw d;
  d.first_index = first;
  d.index_count = 6;
  d.material = material;
  s.draws.push_back(d);
}

// A square of half-size h on y = y0, facing up.
inline void add_floor(scene::Scene& s, float y0, float h, uint32_t material) {
  add_quad(s, {glm::vec3(-h, y0, -h), glm::vec3(h, y0, -h), glm::vec3(h, y0, h), glm::vec3(-h, y0, h)}, {0, 1, 0}, material);
}

// The inside of a closed cube of half-size h, its faces facing in.
inline void add_box(scene::Scene& s, float h, uint32_t material) {
  uint32_t first = uint32_t(s.indices.size());
  for (int axis = 0; axis < 3; ++axis)
    for (float side : {-1.0f, 1.0f}) {
      uint32_t base = uint32_t(s.vertices.size());
      int u = (axis + 1) % 3, w = (axis + 2) % 3;
      for (glm::vec2 c : {glm::vec2(-1, -1), glm::vec2(1, -1), glm::vec2(1, 1), glm::vec2(-1, 1)}) {
        scene::Vertex v;
        v.position[axis] = side * h;
        v.position[u] = c.x * h;
        v.position[w] = c.y * h;
        v.normal = glm::vec3(0.0f);
        v.normal[axis] = -side;
        s.vertices.push_back(v);
        s.bounds.add(v.position);
      }
      s.indices.insert(s.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
    }
  scene::Draw d;
  d.first_index = first;
  d.index_count = uint32_t(s.indices.size()) - first;
  d.material = material;
  s.draws.push_back(d);
}

inline scene::Material lambert(float albedo) {
  scene::Material m;
  m.base_color = glm::vec4(glm::vec3(albedo), 1.0f);
  m.metallic = 0.0f;
  m.roughness = 1.0f;
  m.specular = 0.0f;  // KHR_materials_specular 0: no Fresnel at all, Lambert alone
  m.reflectivity = 0.0f;
  return m;
}

}  // namespace showroom::test
