#include "reference/ao_reference.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

namespace showroom::reference {

namespace {
// Radical inverse base 2: the second Hammersley coordinate.
float radical_inverse(uint32_t b) {
  b = (b << 16u) | (b >> 16u);
  b = ((b & 0x55555555u) << 1u) | ((b & 0xAAAAAAAAu) >> 1u);
  b = ((b & 0x33333333u) << 2u) | ((b & 0xCCCCCCCCu) >> 2u);
  b = ((b & 0x0F0F0F0Fu) << 4u) | ((b & 0xF0F0F0F0u) >> 4u);
  b = ((b & 0x00FF00FFu) << 8u) | ((b & 0xFF00FF00u) >> 8u);
  return float(b) * 2.3283064365386963e-10f;
}
uint32_t hash(uint32_t x) {  // a per-sample rotation of the point set (Cranley-Patterson)
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}
}  // namespace

std::vector<float> trace_ao(const RayScene& scene, const std::vector<AoSample>& samples, const AoReferenceOptions& o) {
  std::vector<float> out(samples.size(), 1.0f);
  const float radius = o.radius, radius2 = radius * radius;
  const uint32_t rays = std::max(1u, o.rays);
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t i; (i = next.fetch_add(256)) < samples.size();)
      for (size_t k = i; k < std::min(samples.size(), i + 256); ++k) {
        glm::vec3 p = samples[k].position, n = samples[k].normal;
        float nl = glm::length(n);
        if (!std::isfinite(nl) || std::abs(nl - 1.0f) > 1e-2f || !std::isfinite(p.x + p.y + p.z)) continue;
        n /= nl;
        glm::vec3 up = std::abs(n.y) < 0.99f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
        glm::vec3 tx = glm::normalize(glm::cross(up, n)), ty = glm::cross(n, tx);
        // Offset along the normal, scaled to the position's magnitude so float rounding of a
        // far-away point does not hit its own triangle.
        float eps = 1e-4f * std::max({1.0f, std::abs(p.x), std::abs(p.y), std::abs(p.z)});
        glm::vec3 origin = p + n * eps;
        uint32_t h = hash(uint32_t(k) * 0x9E3779B9u + o.seed);
        float ru = (h & 0xFFFFu) / 65536.0f, rv = (h >> 16) / 65536.0f;
        double occlusion = 0.0;
        for (uint32_t r = 0; r < rays; ++r) {
          float u = std::fmod((r + 0.5f) / float(rays) + ru, 1.0f), v = std::fmod(radical_inverse(r) + rv, 1.0f);
          // Cosine-weighted: a uniform disk point lifted to the hemisphere (Malley's method).
          float rad = std::sqrt(u), phi = 6.28318531f * v;
          glm::vec3 d = tx * (rad * std::cos(phi)) + ty * (rad * std::sin(phi)) + n * std::sqrt(std::max(0.0f, 1.0f - u));
          float t = scene.hit_distance(origin, d, 0.0f, radius);
          if (t >= 0.0f) occlusion += std::clamp(1.0f - t * t / radius2, 0.0f, 1.0f);
        }
        out[k] = float(1.0 - occlusion / rays);
      }
  };
  unsigned threads = o.threads ? o.threads : std::max(1u, std::thread::hardware_concurrency());
  {
    std::vector<std::jthread> pool;  // joined however this block is left (a thread that cannot start throws)
    for (unsigned t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
  }
  return out;
}

}  // namespace showroom::reference
