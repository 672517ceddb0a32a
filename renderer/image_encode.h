#pragma once
#include <cstdint>
#include <vector>

#include "renderer.h"

namespace showroom {
// Encodes a render with OpenImageIO, in memory: PNG or JPEG from the sRGB bytes, EXR (32-bit
// float) from the output layers, one channel set per output, in one multi-layer file.
std::vector<uint8_t> encode_image(const RenderResult& r, int jpeg_quality = 90);
}  // namespace showroom
