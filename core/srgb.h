#pragma once
// 8-bit sRGB to linear (IEC 61966-2-1), one table for every decoder: the albedo AOV, the ladder's
// display luminance, the path tracer's textures.
#include <array>
#include <cmath>
#include <cstdint>

namespace showroom {

inline const std::array<float, 256>& srgb8_to_linear() {
  static const std::array<float, 256> table = [] {
    std::array<float, 256> t{};
    for (int v = 0; v < 256; ++v) {
      float x = v / 255.0f;
      t[v] = x <= 0.04045f ? x / 12.92f : std::pow((x + 0.055f) / 1.055f, 2.4f);
    }
    return t;
  }();
  return table;
}

}  // namespace showroom
