#pragma once
// Helpers shared by the glTF import stages (gltf_import.cpp runs them in order).
#include <cmath>
#include <string>
#include <glm/glm.hpp>

namespace showroom::scene::gltf {

// "nodes[3]": how details name a glTF object.
inline std::string idx(const char* kind, size_t i) { return std::string(kind) + "[" + std::to_string(i) + "]"; }

inline bool finite(float f) { return std::isfinite(f); }
template <int N>
bool finite(const glm::vec<N, float>& v) {
  for (int i = 0; i < N; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

}  // namespace showroom::scene::gltf
