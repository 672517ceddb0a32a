#include "effects/irradiance_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pathtrace/path_tracer.h"
#include "reference/sampling.h"

namespace showroom::effects {

namespace {
constexpr float kPi = 3.14159265358979f;
// DDGI's exponent of the cosine that spreads a ray's distance over the map's texels (Majercik et
// al. 2019 use 50 at 16x16 texels; at 8x8 a wider lobe, so a texel averages a few rays of 256).
constexpr float kDistanceSharpness = 16.0f;
constexpr float kInsideFraction = 0.25f;  // more back-face hits than this: the probe is inside something
}  // namespace

glm::vec3 octahedral_direction(glm::vec2 e) {
  glm::vec3 n(e.x, e.y, 1.0f - std::abs(e.x) - std::abs(e.y));
  if (n.z < 0.0f) {
    glm::vec2 w((1.0f - std::abs(n.y)) * (n.x >= 0.0f ? 1.0f : -1.0f), (1.0f - std::abs(n.x)) * (n.y >= 0.0f ? 1.0f : -1.0f));
    n.x = w.x, n.y = w.y;
  }
  return glm::normalize(n);
}

namespace {
gpu::IrradianceGrid layout_along(glm::vec3 lo, glm::vec3 hi, uint32_t along) {
  gpu::IrradianceGrid g{};
  glm::vec3 e = glm::max(hi - lo, glm::vec3(0.0f));
  float longest = std::max({e.x, e.y, e.z});
  if (!(longest > 0.0f) || !std::isfinite(longest)) longest = 1.0f, e = glm::vec3(1.0f), lo = glm::vec3(-0.5f);
  const float step = longest / float(along - 1);
  glm::ivec3 n;
  for (int a = 0; a < 3; ++a) n[a] = std::clamp(int(std::ceil(e[a] / step - 1e-3f)) + 1, 2, int(along));
  // Centred on the box: an axis with fewer probes overhangs it evenly on both sides.
  glm::vec3 span = glm::vec3(n - 1) * step;
  g.origin = glm::vec4(lo + 0.5f * (e - span), 0.2f * step);
  g.spacing = glm::vec4(glm::vec3(step), 0.0f);
  g.counts = glm::ivec4(n, 1);
  return g;
}
}  // namespace

gpu::IrradianceGrid grid_layout(glm::vec3 lo, glm::vec3 hi, uint32_t along, uint32_t most) {
  // Fewer along the longest axis until the grid holds at most `most` (a cube of a scene would
  // hold along^3).
  for (along = std::clamp(along, 2u, 32u);; --along) {
    gpu::IrradianceGrid g = layout_along(lo, hi, along);
    if (along == 2 || uint64_t(g.counts.x) * g.counts.y * g.counts.z <= most) return g;
  }
}

ProbeGrid bake_grid(const pathtrace::PathScene& scene, const gpu::IrradianceGrid& layout, uint32_t rays, uint32_t bounces) {
  ProbeGrid out;
  out.header = layout;
  const glm::ivec3 n(layout.counts);
  out.probes = uint32_t(n.x * n.y * n.z);
  rays = std::max(rays, 16u);
  const glm::vec3 origin(layout.origin), spacing(layout.spacing);
  // Misses count as this far: beyond any receiver a probe serves (DDGI's maximum distance).
  const float far = 2.0f * glm::length(spacing);
  struct Ray {
    glm::vec3 dir, light;
    float t;
    bool back;
  };
  std::vector<Ray> traced(size_t(out.probes) * rays);
  pathtrace::PathTraceOptions o;
  o.bounces = bounces;
  o.threads = 1;
  reference::for_each_parallel(traced.size(), 0, [&](size_t k) {
    const uint32_t probe = uint32_t(k / rays), r = uint32_t(k % rays);
    const glm::ivec3 c(int(probe) % n.x, (int(probe) / n.x) % n.y, int(probe) / (n.x * n.y));
    const glm::vec3 p = origin + glm::vec3(c) * spacing;
    // Spherical Fibonacci, turned about y by the probe's own angle.
    const float z = 1.0f - (2.0f * float(r) + 1.0f) / float(rays), s = std::sqrt(std::max(0.0f, 1.0f - z * z));
    const float phi = float(r) * 2.39996323f + float(reference::hash(probe + 1u)) * (2.0f * kPi / 4294967296.0f);
    const glm::vec3 d(s * std::cos(phi), z, s * std::sin(phi));
    Ray& out_ray = traced[k];
    out_ray = {d, glm::vec3(0.0f), far, false};
    pathtrace::Sampler rng(probe, r, 0x2545f491u);
    auto hit = scene.intersect(p, d, std::numeric_limits<float>::infinity(), rng);
    if (!hit) return;  // the environment's: the ibl effect's part, under the occlusion
    out_ray.t = std::min(hit->t, far);
    out_ray.back = !hit->front;
    if (out_ray.back) return;
    uint64_t count = 0;
    pathtrace::Sampler path_rng(probe, r, 0x68e31da4u);
    glm::vec4 l = pathtrace::trace_path(scene, p, d, o, path_rng, count);
    if (std::isfinite(l.x + l.y + l.z)) out_ray.light = glm::max(glm::vec3(l), glm::vec3(0.0f));
  });

  constexpr int kOct = SR_GRID_OCT;
  std::vector<glm::vec3> texel_dir(kOct * kOct);
  for (int ty = 0; ty < kOct; ++ty)
    for (int tx = 0; tx < kOct; ++tx)
      texel_dir[ty * kOct + tx] = octahedral_direction(glm::vec2((tx + 0.5f) / kOct, (ty + 0.5f) / kOct) * 2.0f - 1.0f);
  out.data.assign(size_t(out.probes) * (4 + kOct * kOct), glm::vec4(0.0f));
  // L1 SH of the light from surfaces (Monte Carlo over uniform directions: 4 pi / rays per ray),
  // convolved with the clamped cosine (Ramamoorthi and Hanrahan 2001: A0 = pi, A1 = 2 pi / 3) and
  // divided by pi: c.x = Y00 L00, c.yzw = (2/3) Y1 (L11, L1-1, L10) in x, y, z order.
  constexpr float kY0 = 0.282095f, kY1 = 0.488603f;
  const float w = 4.0f * kPi / float(rays);
  for (uint32_t probe = 0; probe < out.probes; ++probe) {
    glm::vec4 sh[3] = {glm::vec4(0.0f), glm::vec4(0.0f), glm::vec4(0.0f)};
    uint32_t back = 0;
    std::vector<glm::dvec2> moments(kOct * kOct, glm::dvec2(0.0));
    std::vector<double> weights(kOct * kOct, 0.0);
    for (uint32_t r = 0; r < rays; ++r) {
      const Ray& ray = traced[size_t(probe) * rays + r];
      back += ray.back;
      for (int ch = 0; ch < 3; ++ch) {
        sh[ch].x += w * ray.light[ch] * kY0 * kY0;
        sh[ch] += glm::vec4(0.0f, ray.dir) * (w * ray.light[ch] * kY1 * kY1 * (2.0f / 3.0f));
      }
      for (int t = 0; t < kOct * kOct; ++t) {
        float c = glm::dot(texel_dir[t], ray.dir);
        if (c <= 0.0f) continue;
        double wt = std::pow(double(c), double(kDistanceSharpness));
        moments[t] += wt * glm::dvec2(ray.t, double(ray.t) * ray.t), weights[t] += wt;
      }
    }
    glm::vec4* irr = &out.data[size_t(probe) * 4];
    const bool inside = float(back) > kInsideFraction * float(rays);
    out.inside += inside;
    for (int ch = 0; ch < 3; ++ch) irr[ch] = sh[ch];
    irr[3] = glm::vec4(inside ? 0.0f : 1.0f, 0.0f, 0.0f, 0.0f);
    glm::vec4* dist = &out.data[size_t(out.probes) * 4 + size_t(probe) * kOct * kOct];
    for (int t = 0; t < kOct * kOct; ++t) {
      glm::dvec2 m = weights[t] > 0.0 ? moments[t] / weights[t] : glm::dvec2(far, double(far) * far);
      dist[t] = glm::vec4(float(m.x), float(m.y), 0.0f, 0.0f);
    }
  }
  return out;
}

}  // namespace showroom::effects
