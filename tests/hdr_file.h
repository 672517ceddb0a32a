#pragma once
// A Radiance .hdr written by hand (flat RGBE scanlines, as the format allows for any width): for
// tests that need an environment without an image library.
#include <cstdint>
#include <string>

namespace showroom::test {

// w x h texels of one colour: RGBE (m, m, m, e), radiance m / 256 * 2^(e - 128). `resolution`:
// the line that gives the size and orientation ("" for the usual "-Y h +X w").
inline std::string radiance_hdr(int w, int h, uint8_t m = 128, uint8_t e = 129, std::string resolution = "") {
  if (resolution.empty()) resolution = "-Y " + std::to_string(h) + " +X " + std::to_string(w);
  std::string out = "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + resolution + "\n";
  for (int i = 0; i < w * h; ++i) out += {char(m), char(m), char(m), char(e)};
  return out;
}

}  // namespace showroom::test
