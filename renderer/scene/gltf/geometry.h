#pragma once
// Stage 5, geometry: a primitive's attributes as read, triangulated, repaired, and flattened into
// the scene's world-space vertex and index arrays (the G-buffer and the ray-traced reference both
// draw those arrays, so they see the same triangles).
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "scene/gltf/common.h"
#include "scene/scene.h"

namespace showroom::scene::gltf {

struct Geometry {
  std::vector<glm::vec3> positions, normals;
  std::vector<glm::vec4> tangents, colors;
  std::vector<glm::vec2> uv0, uv1;
  std::vector<glm::uvec4> joints;
  std::vector<glm::vec4> weights;
  std::vector<uint32_t> indices;  // triangle list
};

// A triangle list from glTF mode 4, 5 or 6 (strips keep their winding).
std::vector<uint32_t> triangulate(int mode, const std::vector<uint32_t>& in, const std::string& who,
                                  std::vector<std::string>& warnings);

void check_finite_positions(const std::vector<glm::vec3>& p, const std::string& who);

// Replaces missing, zero-length or non-finite normals with area-weighted face normals.
void repair_normals(Geometry& g, const std::string& who, std::vector<std::string>& warnings);

template <int N>
void repair_finite(std::vector<glm::vec<N, float>>& v, glm::vec<N, float> fallback, const std::string& what,
                   std::vector<std::string>& warnings) {
  size_t bad = 0;
  for (auto& x : v)
    if (!finite(x)) x = fallback, ++bad;
  if (bad) warnings.push_back(what + ": " + std::to_string(bad) + " NaN or Inf values replaced");
}

// glTF's "flat shading" for a primitive without normals: every triangle gets its own vertices.
void unweld(Geometry& g);

// Appends `g` to the scene as `draw` (material, variants and node set by the caller): vertices
// through `world`, or skinned at bind pose through `joint_matrices`; mirroring transforms
// rewound so that every draw has the same front face; bounds.
void flatten_into(Scene& scene, Draw draw, const Geometry& g, const glm::mat4& world,
                  const std::vector<glm::mat4>& joint_matrices, const std::string& who, int node);

}  // namespace showroom::scene::gltf
