#pragma once
// The path tracer's random numbers for one pixel sample. The first pairs a sample draws (the
// camera's jitter, the first lights' and BSDF's directions) come from a (0,2)-sequence, Sobol's
// first two dimensions, Owen-scrambled and shuffled per pixel and pair with Burley's hash
// ("Practical Hash-based Owen Scrambling", JCGT 2020): stratified across a pixel's samples, where
// independent numbers left 2-4x Cycles' noise at equal samples. Later pairs and single numbers
// come from a PCG32 stream (O'Neill 2014). Every number depends on the pixel, the sample's index
// and the seed only, so a sample is the same whichever thread or slice traces it.
#include <cstdint>

#include <glm/glm.hpp>

#include "reference/sampling.h"

namespace showroom::pathtrace {

class Sampler {
 public:
  static constexpr uint32_t kStratifiedPairs = 6;

  Sampler(uint32_t pixel, uint32_t sample, uint32_t seed) : pixel_(pixel), sample_(sample), seed_(seed) {
    uint64_t key = (uint64_t(pixel) << 32) | sample;
    inc_ = (mix(key ^ (uint64_t(seed) * 0x9E3779B97F4A7C15ull)) << 1u) | 1u;
    state_ = 0;
    next_u32();
    state_ += mix(key + seed);
    next_u32();
  }
  uint32_t next_u32() {
    uint64_t old = state_;
    state_ = old * 6364136223846793005ull + inc_;
    uint32_t xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
    uint32_t rot = uint32_t(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
  }
  // Uniform in [0, 1): 24 bits, so 1 is never reached in float.
  float next() { return float(next_u32() >> 8) * (1.0f / 16777216.0f); }
  glm::vec2 next2() {
    if (pair_ < kStratifiedPairs) return sobol_owen(pair_++);
    float a = next();
    return {a, next()};
  }

  // Sobol's first two dimensions of index i (the first: the radical inverse base 2), as fixed point.
  static uint32_t sobol0(uint32_t i) { return reverse_bits(i); }
  static uint32_t sobol1(uint32_t i) {
    uint32_t r = 0;
    for (uint32_t v = 1u << 31; i; i >>= 1, v ^= v >> 1)
      if (i & 1u) r ^= v;
    return r;
  }

 private:
  static uint32_t reverse_bits(uint32_t x) { return reference::reverse_bits(x); }
  static uint32_t laine_karras(uint32_t x, uint32_t seed) {
    x += seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return x;
  }
  static uint32_t owen(uint32_t x, uint32_t seed) { return reverse_bits(laine_karras(reverse_bits(x), seed)); }
  glm::vec2 sobol_owen(uint32_t pair) const {
    uint32_t s = uint32_t(mix(mix((uint64_t(pixel_) << 32) | pair) ^ seed_));
    uint32_t i = owen(sample_, s);  // this pixel's and pair's own order of the points
    uint32_t x = owen(sobol0(i), s ^ 0xa511e9b3u), y = owen(sobol1(i), s ^ 0x63d83595u);
    return {float(x >> 8) * (1.0f / 16777216.0f), float(y >> 8) * (1.0f / 16777216.0f)};
  }
  static uint64_t mix(uint64_t z) {  // splitmix64's finalizer
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  uint32_t pixel_, sample_, seed_;
  uint32_t pair_ = 0;
  uint64_t state_ = 0, inc_ = 1;
};

}  // namespace showroom::pathtrace
