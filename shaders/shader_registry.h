#pragma once
#include <cstddef>
#include <cstdint>

namespace showroom::shaders {
// One compiled shader, embedded at build time from shaders/<name>.
struct Spirv {
  const char* name;
  const uint32_t* words;
  size_t word_count;
};
// nullptr when no shader of that source name was compiled in.
const Spirv* find(const char* name);
}  // namespace showroom::shaders
