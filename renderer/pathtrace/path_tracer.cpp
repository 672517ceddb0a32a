#include "pathtrace/path_tracer.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>

#include "reference/sampling.h"

namespace showroom::pathtrace {

namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();
bool finite3(glm::vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
float smoothstep(float a, float b, float x) {
  float t = std::clamp((x - a) / (b - a), 0.0f, 1.0f);
  return t * t * (3.0f - 2.0f * t);
}

// A random walk under a subsurface material's surface (Chiang, Kutz and Burley 2016, "Practical
// and Controllable Subsurface Scattering for Production Path Tracing"; Cycles' "Random Walk"):
// a medium of extinction 1 / mean free path per channel whose single-scattering albedo is the
// inversion of the surface's colour that gives back that colour as the multiple-scattering
// albedo of a thick slab, with isotropic scattering. Distances are sampled from one channel
// picked by the path's throughput, weighted by the three channels' mixed density (spectral MIS,
// as Cycles does: a channel the path no longer carries is never sampled). The walk leaves
// where it meets a surface (the mesh is its boundary); it ends, absorbed, after kMaxSteps.
// Returns the exit as a surface hit: a white Lambert transmitter facing out, at which the path
// goes on as at any other vertex.
constexpr int kMaxWalkSteps = 256;
glm::vec3 walk_albedo(glm::vec3 colour) {
  glm::vec3 a = glm::clamp(colour, glm::vec3(0.0f), glm::vec3(1.0f));
  glm::vec3 x = 4.09712f + 4.20863f * a - glm::sqrt(9.59217f + 41.6808f * a + 17.7126f * a * a);
  return glm::clamp(1.0f - x * x, glm::vec3(0.0f), glm::vec3(1.0f));
}
std::optional<SurfaceHit> random_walk(const PathScene& scene, const SurfaceHit& entry, glm::vec3 d, glm::vec3& beta, Sampler& rng,
                                      uint64_t& rays) {
  const glm::vec3 sigma_t = 1.0f / glm::max(entry.material.subsurface_mfp, glm::vec3(1e-30f));
  const glm::vec3 sigma_s = sigma_t * walk_albedo(entry.material.albedo);
  // Just under the surface: a small part of the shortest free path, yet a few float steps at this
  // distance from the origin (offset_origin's 1e-4 of it would be a skin's whole free path at 10 m).
  const float scale = std::max(1.0f, glm::length(entry.position));
  const float inset = std::clamp(0.05f * std::min(entry.material.subsurface_mfp.x, std::min(entry.material.subsurface_mfp.y,
                                                                                                entry.material.subsurface_mfp.z)),
                                 2e-6f * scale, 1e-4f * scale);
  glm::vec3 o = entry.position - entry.face_normal * inset;
  for (int step = 0; step < kMaxWalkSteps; ++step) {
    const float sum = beta.x + beta.y + beta.z;
    if (!(sum > 0.0f)) return std::nullopt;
    const glm::vec3 pick = beta / sum;  // each channel's chance of giving the distance
    float u = rng.next(), uc = rng.next();
    int c = uc < pick.x ? 0 : uc < pick.x + pick.y ? 1 : 2;
    if (!(pick[c] > 0.0f)) c = pick.y > 0.0f ? 1 : pick.x > 0.0f ? 0 : 2;
    float t = -std::log(std::max(1.0f - u, 1e-30f)) / sigma_t[c];
    ++rays;
    std::optional<SurfaceHit> hit = scene.intersect(o, d, t, rng);
    if (hit) {  // out through the boundary: the chance of getting this far, per channel
      glm::vec3 tr = glm::exp(-sigma_t * hit->t);
      float p = glm::dot(pick, tr);
      if (!(p > 0.0f)) return std::nullopt;
      beta *= tr / p;
      SurfaceHit out = *hit;
      out.normal = -hit->normal;
      out.coat_normal = out.normal;
      out.face_normal = -hit->face_normal;
      out.front = !hit->front;
      out.stage = false;
      out.material = SurfaceMaterial{};
      out.material.albedo = glm::vec3(1.0f);
      out.material.f0 = 0.0f;
      out.material.specular = 0.0f;
      out.sigma = glm::vec3(0.0f);
      return out;
    }
    glm::vec3 tr = glm::exp(-sigma_t * t);
    float p = glm::dot(sigma_t * tr, pick);
    if (!(p > 0.0f)) return std::nullopt;
    beta *= sigma_s * tr / p;
    if (!finite3(beta) || !(max3(beta) > 0.0f)) return std::nullopt;
    if (step >= 8) {  // deep walks end by Russian roulette
      float q = std::max(0.05f, 1.0f - max3(beta));
      if (rng.next() < q) return std::nullopt;
      beta /= 1.0f - q;
    }
    o += d * t;
    glm::vec2 v = rng.next2();
    float z = 1.0f - 2.0f * v.x, r = std::sqrt(std::max(0.0f, 1.0f - z * z)), phi = 2.0f * kPi * v.y;
    d = glm::vec3(r * std::cos(phi), r * std::sin(phi), z);
  }
  return std::nullopt;
}
}  // namespace

glm::vec4 PathImage::mean(size_t pixel) const {
  return samples ? (even[pixel] + odd[pixel]) / float(samples) : glm::vec4(0.0f);
}

double PathImage::noise() const {
  if (samples < 2) return 0.0;
  double ne = (samples + 1) / 2, no = samples / 2, sum = 0.0;
  for (size_t i = 0; i < even.size(); ++i) {
    glm::dvec3 d = (glm::dvec3(even[i]) / ne - glm::dvec3(odd[i]) / no) * 0.5;
    sum += (d.x * d.x + d.y * d.y + d.z * d.z) / 3.0;
  }
  return even.empty() ? 0.0 : std::sqrt(sum / double(even.size()));
}

glm::vec4 trace_path(const PathScene& scene, glm::vec3 origin, glm::vec3 dir, const PathTraceOptions& opt, Sampler& rng,
                     uint64_t& rays) {
  ++rays;
  std::optional<SurfaceHit> hit = scene.intersect(origin, dir, kInf, rng);
  const bool clear = scene.backdrop().clear;
  if (!hit) return {clear ? glm::vec3(0.0f) : scene.backdrop_radiance(dir), clear ? 0.0f : 1.0f};
  // The stage fades into the backdrop over the outer half of its radius (combine.glsl's
  // surface_pixel): what the camera sees of it only, the light it reflects is the disc's.
  float fade = 1.0f;
  if (hit->stage) {
    const StageDisc& st = scene.stage();
    glm::vec2 r(hit->position.x - st.centre.x, hit->position.z - st.centre.z);
    fade = 1.0f - smoothstep(0.5f, 1.0f, glm::length(r) / std::max(st.radius, 1e-30f));
  }
  const EnvironmentLight& env = scene.environment();
  glm::vec3 L = hit->material.emission, beta(1.0f), sigma(0.0f);
  bool inside = false;
  glm::vec3 d = dir;
  for (uint32_t depth = 0;; ++depth) {
    const SurfaceHit h = *hit;
    Bsdf bsdf(h.material, h.normal, h.coat_normal, h.face_normal, -d, h.front);
    auto add = [&](glm::vec3 c) {
      if (opt.clamp > 0.0f && depth > 0) {
        float m = max3(c);
        if (m > opt.clamp) c *= opt.clamp / m;
      }
      if (finite3(c)) L += c;
    };
    // Next-event estimation: the environment, one emissive triangle and every light, once each.
    if (bsdf.has_smooth_lobes()) {
      glm::vec3 above = reference::offset_origin(h.position, h.face_normal);
      if (env.present())
        if (auto ls = env.sample(rng.next2())) {
          glm::vec3 f = bsdf.eval(ls->wi);
          if (max3(f) > 0.0f && max3(ls->radiance) > 0.0f) {
            ++rays;
            if (!scene.occluded(above, ls->wi, kInf, rng)) add(beta * f * ls->radiance * (power_heuristic(ls->pdf, bsdf.pdf(ls->wi)) / ls->pdf));
          }
        }
      if (scene.has_emitters()) {
        glm::vec2 u = rng.next2();
        if (auto ls = scene.sample_emitter(h.position, u, rng.next())) {
          glm::vec3 f = bsdf.eval(ls->wi);
          if (max3(f) > 0.0f && max3(ls->radiance) > 0.0f) {
            ++rays;
            if (!scene.occluded(above, ls->wi, ls->distance * (1.0f - 1e-3f), rng))
              add(beta * f * ls->radiance * (power_heuristic(ls->pdf, bsdf.pdf(ls->wi)) / ls->pdf));
          }
        }
      }
      for (const SceneLight& light : scene.lights())
        if (auto ls = light.sample(h.position, rng.next2())) {
          glm::vec3 f = bsdf.eval(ls->wi);
          if (!(max3(f) > 0.0f) || !(max3(ls->radiance) > 0.0f)) continue;
          ++rays;
          float tmax = std::isinf(ls->distance) ? kInf : ls->distance * (1.0f - 1e-4f);
          if (scene.occluded(above, ls->wi, tmax, rng)) continue;
          add(beta * f * ls->radiance * (ls->delta ? 1.0f : power_heuristic(ls->pdf, bsdf.pdf(ls->wi)) / ls->pdf));
        }
    }
    auto s = bsdf.sample(rng.next2(), rng.next());
    if (!s) break;
    beta *= s->weight;
    if (!finite3(beta) || !(max3(beta) > 0.0f)) break;
    if (s->subsurface) {  // the walk's exit is the next vertex (no light is met on the way)
      hit = random_walk(scene, h, s->wi, beta, rng, rays);
      if (!hit) break;
      d = -hit->normal;  // arriving from inside: the exit's Lambert lobe faces out
      --depth;  // the walk and its exit are the entry's diffuse scattering, not a bounce (bounces=0 keeps it)
      continue;
    }
    glm::vec3 o = reference::offset_origin(h.position, s->transmitted ? -h.face_normal : h.face_normal);
    d = s->wi;
    if (s->transmitted && !h.material.thin) {  // into or out of a volume
      inside = h.front;
      sigma = h.front ? h.sigma : glm::vec3(0.0f);
    }
    ++rays;
    hit = scene.intersect(o, d, kInf, rng);
    float t = hit ? hit->t : kInf;
    if (inside && hit) beta *= glm::exp(-sigma * t);
    // What this ray meets of the lights: sphere lights before the hit, sun disks and the
    // environment when it escapes; weighted against next-event estimation's density.
    for (const SceneLight& light : scene.lights())
      if (auto lh = light.hit(o, d, t)) add(beta * lh->radiance * (s->delta ? 1.0f : power_heuristic(s->pdf, lh->pdf)));
    if (!hit) {
      glm::vec3 le = env.radiance(d);
      if (max3(le) > 0.0f) add(beta * le * (s->delta || !env.present() ? 1.0f : power_heuristic(s->pdf, env.pdf(d))));
      break;
    }
    if (max3(hit->material.emission) > 0.0f)
      add(beta * hit->material.emission * (s->delta ? 1.0f : power_heuristic(s->pdf, scene.emitter_pdf(*hit, o))));
    if (depth >= opt.bounces) break;
    if (depth >= 2) {  // Russian roulette
      float q = std::max(0.05f, 1.0f - max3(beta));
      if (rng.next() < q) break;
      beta /= 1.0f - q;
    }
  }
  if (fade < 1.0f) {
    if (clear) return {L * fade, fade};
    return {glm::mix(scene.backdrop_radiance(dir), L, fade), 1.0f};
  }
  return {L, 1.0f};
}

PathTraceStats trace(const PathScene& scene, const CornerRays& cam, const PathTraceOptions& opt, PathImage& image, uint32_t count) {
  auto t0 = std::chrono::steady_clock::now();
  std::atomic<uint64_t> rays{0}, dropped{0};
  const uint32_t w = image.width, h = image.height, first = image.samples;
  reference::for_each_parallel(size_t(w) * h, opt.threads, [&](size_t k) {
    uint32_t x = uint32_t(k % w), y = uint32_t(k / w);
    uint64_t r = 0, bad = 0;
    glm::vec4 even(0.0f), odd(0.0f);
    for (uint32_t i = first; i < first + count; ++i) {
      Sampler rng(uint32_t(k), i, opt.seed);
      glm::vec2 j = rng.next2();
      float u = (x + j.x) / w, v = (y + j.y) / h;
      glm::vec3 o0 = glm::mix(cam.origin[0], cam.origin[1], u), o1 = glm::mix(cam.origin[3], cam.origin[2], u);
      glm::vec3 d0 = glm::mix(cam.dir[0], cam.dir[1], u), d1 = glm::mix(cam.dir[3], cam.dir[2], u);
      glm::vec3 o = glm::mix(o0, o1, v), d = -glm::normalize(glm::mix(d0, d1, v));
      glm::vec4 c = trace_path(scene, o, d, opt, rng, r);
      if (!std::isfinite(c.x + c.y + c.z + c.w)) {
        ++bad;
        continue;
      }
      (i % 2 == 0 ? even : odd) += c;
    }
    image.even[k] += even;
    image.odd[k] += odd;
    rays += r;
    dropped += bad;
  });
  image.samples += count;
  PathTraceStats st;
  st.rays = rays;
  st.dropped = dropped;
  st.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

}  // namespace showroom::pathtrace
