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
// rows by roughness; computed by `samples` Hammersley points per texel. x, y: dfg(); z: the
// sheen's albedo, sheen_albedo() at that sheen roughness; w: 0.
std::vector<glm::vec4> dfg_table(uint32_t size, uint32_t samples);

// The same integral at one point (tests, and the table's texels).
glm::vec2 dfg(float n_v, float roughness, uint32_t samples);

// KHR_materials_sheen's lobe: the Charlie distribution (Estevez and Kulla 2017, "Production
// Friendly Microfacet Sheen BRDF") with alpha = roughness^2, and Neubelt and Pettineo's
// visibility 1 / (4 (n.l + n.v - n.l n.v)) (2013, "Crafting a Next-Gen Material Pipeline for The
// Order: 1886"), as Filament has it; roughness is clamped to kMinSheenRoughness as in
// shaders/include/brdf.glsl.
double sheen_dv(double n_h, double n_v, double n_l, double roughness);
// Its directional albedo for sheen colour 1: the integral of sheen_dv n.l over the hemisphere,
// by `samples` stratified uniform directions. The layer below gets 1 - max(colour) times it
// (the extension's albedo scaling).
float sheen_albedo(float n_v, float roughness, uint32_t samples);
constexpr float kMinSheenRoughness = 0.07f;

constexpr uint32_t kDfgSize = 64;
constexpr uint32_t kDfgSamples = 1024;
// dfg_table(kDfgSize, kDfgSamples) as RGBA floats, computed at build time (make_dfg_table.cpp).
extern const float kBakedDfgTable[kDfgSize * kDfgSize * 4];

}  // namespace showroom::environment
