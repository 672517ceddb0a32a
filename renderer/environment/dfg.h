#pragma once
// The split-sum DFG table (Karis 2013, "Real Shading in Unreal Engine 4"): for n.v and perceptual
// roughness, the directional albedo of the GGX lobe with height-correlated Smith visibility,
// split into the part scaled by F0 (x) and the part that is not (y): E(F0) = F0 x + y. Its sum
// x + y is the lobe's single-scattering albedo, which the energy compensation divides by
// (Fdez-Aguera 2019, "A Multiple-Scattering Microfacet Model for Real-Time Image-based Lighting").
#include <cstdint>
#include <vector>
#include <glm/glm.hpp>

namespace showroom::environment {

// size x size texels, texel (i, j) at n.v = (i + 0.5) / size, roughness = (j + 0.5) / size,
// rows by roughness; computed by `samples` Hammersley points per texel.
std::vector<glm::vec2> dfg_table(uint32_t size, uint32_t samples);

// The same integral at one point (tests, and the table's texels).
glm::vec2 dfg(float n_v, float roughness, uint32_t samples);

constexpr uint32_t kDfgSize = 64;
constexpr uint32_t kDfgSamples = 1024;

}  // namespace showroom::environment
