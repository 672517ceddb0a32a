#pragma once
// The path tracer's random numbers: one PCG32 stream (O'Neill 2014, "PCG: A Family of Simple Fast
// Space-Efficient Statistically Good Algorithms for Random Number Generation") per pixel sample,
// seeded from the pixel, the sample's index and the request's seed. A sample is the same whichever
// thread or slice traces it, so the sum of slices is one long run.
#include <cstdint>

#include <glm/glm.hpp>

namespace showroom::pathtrace {

class Sampler {
 public:
  Sampler(uint32_t pixel, uint32_t sample, uint32_t seed) {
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
    float a = next();
    return {a, next()};
  }

 private:
  static uint64_t mix(uint64_t z) {  // splitmix64's finalizer
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  uint64_t state_ = 0, inc_ = 1;
};

}  // namespace showroom::pathtrace
