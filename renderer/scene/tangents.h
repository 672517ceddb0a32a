#pragma once
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace showroom::scene {
// Per-vertex tangents from UV gradients (Lengyel, "Computing Tangent Space Basis Vectors for an
// Arbitrary Mesh", 2001), for normal-mapped primitives that come without TANGENT. glTF asks for
// MikkTSpace; no Debian package ships it, and the two agree on smooth, well-mapped meshes.
std::vector<glm::vec4> generate_tangents(const std::vector<glm::vec3>& positions, const std::vector<glm::vec3>& normals,
                                         const std::vector<glm::vec2>& uvs, const std::vector<uint32_t>& indices);
}  // namespace showroom::scene
