#pragma once
// Environments: equirectangular HDR images of the light around the scene (renderer/environment/).
// This file is the CPU side: the image, its validation and decoding, the built-in studio, and
// what is computed from it on the CPU (irradiance as spherical harmonics, the hemisphere means);
// gpu_environment.h prefilters it for the ibl effect.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>
#include <glm/glm.hpp>

namespace showroom::environment {

// Equirectangular: u = 0.5 + atan2(d.x, -d.z) / 2pi, v = acos(d.y) / pi (v = 0 is straight up),
// the same mapping as shaders/include/environment.glsl.
struct EnvironmentImage {
  uint32_t width = 0, height = 0;
  std::vector<float> rgb;  // linear radiance, 3 floats per texel, rows from the top
  glm::vec3 texel(uint32_t x, uint32_t y) const {
    const float* p = &rgb[(size_t(y) * width + x) * 3];
    return {p[0], p[1], p[2]};
  }
};

glm::vec3 equirect_direction(float u, float v);
glm::vec2 equirect_uv(glm::vec3 d);

// What an environment may be: at most this size (checked from the header, before decoding).
constexpr uint32_t kMaxWidth = 8192, kMaxHeight = 4096;
// The brightest radiance accepted: a direct sun is about 1e5 to 1e9 in HDR captures; beyond
// this, sums of a few thousand samples could leave float's range.
constexpr float kMaxRadiance = 1e10f;

// Decodes Radiance .hdr or OpenEXR from memory (stb_image and OpenEXR). Throws RenderError (invalid
// input: not an image, wrong size, a texel that is negative, NaN or infinite, named by its
// position) before anything reaches the GPU.
EnvironmentImage decode(std::span<const uint8_t> bytes);
// The same checks for an image made in memory; "" when it is valid.
std::string invalid_reason(const EnvironmentImage& image);

// Halved by 2x2 box averages (which keep a sun's energy; an odd last column or row is averaged
// with itself) until at most `max_width` wide.
EnvironmentImage downsampled(EnvironmentImage image, uint32_t max_width);
constexpr uint32_t kMaxKeptWidth = 4096;  // what the GPU keeps of a larger upload

// The built-in studio: soft boxes (a large overhead one, two strips at the sides, a small one
// behind) over a dim gradient, generated procedurally (no file).
EnvironmentImage studio(uint32_t width = 512);
// A uniform environment of one radiance (white-furnace tests).
EnvironmentImage uniform(glm::vec3 radiance, uint32_t width = 64);

// What the CPU computes from an environment once.
struct Lighting {
  // Irradiance / pi as 9 spherical-harmonic coefficients per channel, with the cosine lobe's
  // convolution folded in (Ramamoorthi and Hanrahan 2001, "An Efficient Representation for
  // Irradiance Environment Maps"), in the order of shaders/include/environment.glsl's sh9().
  std::array<glm::vec3, 9> sh{};
  // Mean radiance of the upper and lower hemispheres. The hemisphere rung and the lighting's fallback
  // take the SH's irradiance up and down instead (studio.cpp, gpu_environment.cpp).
  glm::vec3 sky{0.0f}, ground{0.0f};
  glm::vec3 mean{0.0f};
  float max_radiance = 0.0f;
};
Lighting compute_lighting(const EnvironmentImage& image);
// Irradiance / pi at normal n from the coefficients (the shaders' sh9 sum, for tests).
glm::vec3 sh_irradiance(const std::array<glm::vec3, 9>& sh, glm::vec3 n);

}  // namespace showroom::environment
