#pragma once
#include <cstdint>
#include <vector>

#include "renderer.h"

namespace showroom {

// Encodes a render in memory: PNG, JPEG or WebP from the sRGB RGBA8 display image; EXR (32-bit
// float, OpenEXR) from the output layers, one channel set per output, in one multi-layer file.
std::vector<uint8_t> encode_image(const RenderResult& r, const EncodeSettings& s = {});

// The display encoders alone, on w*h sRGB RGBA8 pixels (encode_image picks one by format; the
// bench times each). PNG: libdeflate at level 4, rows unfiltered (bench --only encode measured
// that against libpng through OpenImageIO, libspng, and the other levels and filters). JPEG:
// libjpeg-turbo, 4:2:0. WebP: libwebp, lossy at method 0 (the fastest) or lossless; alpha kept.
std::vector<uint8_t> encode_png(const uint8_t* rgba, uint32_t w, uint32_t h, int level = 4);
std::vector<uint8_t> encode_jpeg(const uint8_t* rgba, uint32_t w, uint32_t h, int quality);
std::vector<uint8_t> encode_webp(const uint8_t* rgba, uint32_t w, uint32_t h, int quality, bool lossless);

}  // namespace showroom
