#pragma once
// The path tracer (quality=reference's colour): unidirectional, next-event estimation at every
// vertex (the environment, each light and one emissive triangle) with multiple importance sampling
// against BSDF sampling (PBRT's PathIntegrator, Pharr,
// Jakob and Humphreys, 4th ed., 13.4), Russian roulette after the third vertex, and a box pixel
// filter (each sample at a random point of its pixel). Pixels are traced on worker threads.
// Samples accumulate into two half-buffers, even and odd sample indices, whose difference is the
// noise estimate the ladder needs.
#include <array>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "pathtrace/path_scene.h"

namespace showroom::pathtrace {

// The primary rays: the frame's four corner rays in NDC order (shared_structs.h's FrameUniforms
// ray_origin and ray_dir, as shaders/include/reconstruct.glsl's corner_ray reads them); a pixel's
// ray is their bilinear blend, its direction the blend's opposite.
struct CornerRays {
  std::array<glm::vec3, 4> origin{}, dir{};
};

struct PathTraceOptions {
  uint32_t bounces = 8;   // 0: direct light only (the rasterizer's model)
  float clamp = 0.0f;     // > 0: each indirect contribution's largest channel at most this
  uint32_t seed = 0;
  unsigned threads = 0;   // 0: the hardware's
};

// Sums of samples per pixel: rgb and alpha, even and odd sample indices apart.
struct PathImage {
  uint32_t width = 0, height = 0;
  uint32_t samples = 0;  // traced so far: indices [0, samples)
  std::vector<glm::vec4> even, odd;
  PathImage() = default;
  PathImage(uint32_t w, uint32_t h) : width(w), height(h), even(size_t(w) * h, glm::vec4(0.0f)), odd(size_t(w) * h, glm::vec4(0.0f)) {}
  glm::vec4 mean(size_t pixel) const;
  // The RMS over pixels of half the difference of the two halves' means (the standard error of
  // the mean of all samples, per channel, averaged over rgb): 0 before two samples.
  double noise() const;
};

struct PathTraceStats {
  uint64_t rays = 0;       // traced: camera, bounce and shadow rays
  uint64_t dropped = 0;    // samples that came out not finite (counted, never added)
  double ms = 0.0;         // wall time
};

// Adds samples [image.samples, image.samples + count) to every pixel. Cancellable between blocks
// of pixels (core/cancel.h): a cancelled call throws and leaves `image` partly added to.
PathTraceStats trace(const PathScene& scene, const CornerRays& camera, const PathTraceOptions& options, PathImage& image,
                     uint32_t count);

// One sample's radiance and alpha along a camera ray (the tests trace single paths).
glm::vec4 trace_path(const PathScene& scene, glm::vec3 origin, glm::vec3 dir, const PathTraceOptions& options, Sampler& rng,
                     uint64_t& rays);

}  // namespace showroom::pathtrace
