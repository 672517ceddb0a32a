#include "pathtrace/path_scene.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/srgb.h"
#include "shared_structs.h"
#include "reference/sampling.h"

namespace showroom::pathtrace {

namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr int kMaxPassThrough = 64;  // cut-out or transparent layers one ray may cross

float wrap(float x, int mode) {
  if (mode == 33071) return std::clamp(x, 0.0f, 1.0f);  // CLAMP_TO_EDGE
  if (mode == 33648) {                                   // MIRRORED_REPEAT
    float f = x - 2.0f * std::floor(x * 0.5f);
    return f > 1.0f ? 2.0f - f : f;
  }
  return x - std::floor(x);  // REPEAT
}

bool finite3(glm::vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
glm::vec3 unit_or(glm::vec3 v, glm::vec3 fallback) {
  float l = glm::length(v);
  return l > 1e-20f && std::isfinite(l) ? v / l : fallback;
}

// shaders/include/material.glsl's cell_hash (pcg3d, Jarzynski and Olano 2020), bit for bit: the
// path tracer's flakes are the raster's.
glm::vec3 cell_hash(glm::ivec3 c) {
  glm::uvec3 v = glm::uvec3(uint32_t(c.x), uint32_t(c.y), uint32_t(c.z)) * 1664525u + 1013904223u;
  v.x += v.y * v.z; v.y += v.z * v.x; v.z += v.x * v.y;
  v ^= v >> 16u;
  v.x += v.y * v.z; v.y += v.z * v.x; v.z += v.x * v.y;
  return glm::vec3(v & 0xFFFFFFu) / 16777216.0f;
}

// material.glsl's apply_carpaint: the flip colour towards grazing views of `n` (the geometry's
// side, normal-mapped), and in world cells of the flake size, at the flake density, a metallic
// flake of the flake colour tilted at random by the flake roughness.
void apply_carpaint(const scene::CarPaint& cp, glm::vec3 p, glm::vec3 wo, glm::vec3& n, SurfaceMaterial& sm) {
  float n_v = std::clamp(std::abs(glm::dot(n, wo)), 0.0f, 1.0f);
  float flip = cp.flip_strength * (1.0f - n_v) * (1.0f - n_v);
  sm.albedo = glm::mix(sm.albedo, cp.flip_color, std::clamp(flip, 0.0f, 1.0f));
  glm::vec3 q = glm::clamp(glm::floor(p * (1.0f / cp.flake_size)), glm::vec3(-2.0e9f), glm::vec3(2.0e9f));
  if (!finite3(q)) return;
  glm::ivec3 cell(q);
  if (cell_hash(cell).x >= cp.flake_density) return;
  glm::vec3 r = cell_hash(cell + glm::ivec3(7919, 104729, 1299709)) * 2.0f - 1.0f;
  glm::vec3 tilted = n + cp.flake_roughness * r;
  float tl = glm::length(tilted);
  if (tl > 1e-6f && glm::dot(tilted, n) > 0.0f) n = tilted / tl;
  sm.albedo = cp.flake_color;
  sm.metallic = 1.0f;
}
}  // namespace

PathScene::PathScene(const scene::Scene& scene, std::shared_ptr<const reference::RayScene> rays, std::vector<scene::Material> materials,
                     int variant, std::vector<scene::Light> lights, EnvironmentLight environment, StageDisc stage, Backdrop backdrop)
    : scene_(scene), rays_(std::move(rays)), materials_(std::move(materials)), environment_(std::move(environment)),
      stage_(stage), backdrop_(std::move(backdrop)) {
  if (materials_.empty()) materials_.push_back({});
  for (const scene::Draw& d : scene_.draws) {
    uint32_t m = scene_.material_of(d, variant);
    if (m >= materials_.size()) m = 0;
    draw_material_.push_back(m);
    if (materials_[m].alpha_mode != scene::AlphaMode::opaque) any_alpha_ = true;
  }
  for (const scene::Light& l : lights) lights_.emplace_back(l);
  std::vector<double> power;
  for (uint32_t prim = 0; prim < rays_->triangles(); ++prim) {
    uint32_t draw = rays_->triangle_draw(prim);
    if (draw >= draw_material_.size()) continue;
    float e = max3(materials_[draw_material_[draw]].emissive);
    if (!(e > 0.0f) || !std::isfinite(e)) continue;
    auto t = rays_->triangle(prim);
    const auto& v = scene_.vertices;
    float area = 0.5f * glm::length(glm::cross(v[t[1]].position - v[t[0]].position, v[t[2]].position - v[t[0]].position));
    if (!(area > 0.0f) || !std::isfinite(area)) continue;
    emitter_of_prim_[prim] = uint32_t(emitters_.size());
    emitters_.push_back({prim, area});
    power.push_back(double(area) * e);
  }
  double total = 0.0;
  for (double p : power) total += p;
  emitter_cdf_.assign(1, 0.0);
  for (double p : power) {
    emitter_cdf_.push_back(emitter_cdf_.back() + p / total);
    emitter_prob_.push_back(float(p / total));
  }
}

glm::vec3 PathScene::emission(const scene::Material& m, glm::vec2 uv0, glm::vec2 uv1) const {
  return m.emissive * glm::vec3(texture(m.textures[scene::TextureSlot::emissive], uv0, uv1, true));
}

std::optional<LightSample> PathScene::sample_emitter(glm::vec3 p, glm::vec2 u, float u_pick) const {
  if (emitters_.empty()) return std::nullopt;
  size_t k = size_t(std::upper_bound(emitter_cdf_.begin(), emitter_cdf_.end(), double(u_pick)) - emitter_cdf_.begin());
  k = std::clamp<size_t>(k, 1, emitters_.size()) - 1;
  const Emitter& em = emitters_[k];
  auto t = rays_->triangle(em.prim);
  const auto& v = scene_.vertices;
  float su = std::sqrt(u.x), b0 = 1.0f - su, b1 = u.y * su, b2 = 1.0f - b0 - b1;
  glm::vec3 q = b0 * v[t[0]].position + b1 * v[t[1]].position + b2 * v[t[2]].position;
  glm::vec3 ng = glm::cross(v[t[1]].position - v[t[0]].position, v[t[2]].position - v[t[0]].position);
  glm::vec3 d = q - p;
  float dist2 = glm::dot(d, d), dist = std::sqrt(dist2);
  if (!(dist > 0.0f) || !std::isfinite(dist)) return std::nullopt;
  LightSample s;
  s.wi = d / dist;
  float cos_l = std::abs(glm::dot(glm::normalize(ng), s.wi));
  if (!(cos_l > 1e-6f)) return std::nullopt;
  s.distance = dist;
  s.pdf = emitter_prob_[k] / em.area * dist2 / cos_l;
  const scene::Material& m = materials_[draw_material_[rays_->triangle_draw(em.prim)]];
  glm::vec2 uv0 = b0 * v[t[0]].uv0 + b1 * v[t[1]].uv0 + b2 * v[t[2]].uv0, uv1 = b0 * v[t[0]].uv1 + b1 * v[t[1]].uv1 + b2 * v[t[2]].uv1;
  s.radiance = emission(m, uv0, uv1);
  if (m.alpha_mode != scene::AlphaMode::opaque) {  // what intersect() would see of it there
    float a = m.base_color.a * (b0 * v[t[0]].color.a + b1 * v[t[1]].color.a + b2 * v[t[2]].color.a) *
              texture(m.textures[scene::TextureSlot::base_color], uv0, uv1, true).a;
    if (m.alpha_mode == scene::AlphaMode::mask && !(a >= m.alpha_cutoff)) return std::nullopt;
    if (m.alpha_mode == scene::AlphaMode::blend) s.radiance *= std::clamp(a, 0.0f, 1.0f);
  }
  if (!finite3(s.radiance) || !(s.pdf > 0.0f) || !std::isfinite(s.pdf)) return std::nullopt;
  return s;
}

float PathScene::emitter_pdf(const SurfaceHit& hit, glm::vec3 from) const {
  auto it = hit.prim == UINT32_MAX ? emitter_of_prim_.end() : emitter_of_prim_.find(hit.prim);
  if (it == emitter_of_prim_.end()) return 0.0f;
  glm::vec3 d = hit.position - from;
  float dist2 = glm::dot(d, d);
  float cos_l = std::abs(glm::dot(hit.face_normal, d)) / std::sqrt(std::max(dist2, 1e-30f));
  if (!(cos_l > 1e-6f)) return 0.0f;
  return emitter_prob_[it->second] / emitters_[it->second].area * dist2 / cos_l;
}

glm::vec3 PathScene::backdrop_radiance(glm::vec3 dir) const {
  if (backdrop_.environment.has_image()) {
    glm::vec3 e = backdrop_.environment.radiance(dir);
    return finite3(e) ? e : glm::vec3(0.0f);
  }
  const float t = std::clamp(dir.y / float(SR_SWEEP_RISE), 0.0f, 1.0f);
  return glm::mix(backdrop_.bottom, backdrop_.top, t * t * (3.0f - 2.0f * t));  // combine.glsl's smoothstep
}

float PathScene::stage_hit(glm::vec3 o, glm::vec3 d, float tmax) const {
  if (!stage_.present || d.y == 0.0f) return kInf;
  float t = (stage_.centre.y - o.y) / d.y;
  if (!(t > 0.0f) || t >= tmax) return kInf;
  glm::vec3 p = o + t * d;
  glm::vec2 r(p.x - stage_.centre.x, p.z - stage_.centre.z);
  return glm::dot(r, r) < stage_.radius * stage_.radius ? t : kInf;
}

glm::vec4 PathScene::texture(const scene::TextureRef& ref, glm::vec2 uv0, glm::vec2 uv1, bool srgb) const {
  if (ref.image < 0 || size_t(ref.image) >= scene_.images.size()) return glm::vec4(1.0f);
  const scene::ImageData& img = scene_.images[ref.image];
  if (img.width == 0 || img.height == 0 || img.rgba8.size() != size_t(img.width) * img.height * 4) return {1, 0, 1, 1};
  scene::Sampler smp;
  if (ref.sampler >= 0 && size_t(ref.sampler) < scene_.samplers.size()) smp = scene_.samplers[ref.sampler];
  glm::vec2 uv = ref.texcoord == 1 ? uv1 : uv0;
  glm::vec3 t = ref.transform * glm::vec3(uv, 1.0f);
  float u = wrap(t.x, smp.wrap_s), v = wrap(t.y, smp.wrap_t);
  if (!std::isfinite(u) || !std::isfinite(v)) u = v = 0.0f;
  const auto& lut = srgb8_to_linear();
  auto texel = [&](int x, int y) {
    const uint8_t* p = &img.rgba8[(size_t(y) * img.width + x) * 4];
    return srgb ? glm::vec4(lut[p[0]], lut[p[1]], lut[p[2]], p[3] / 255.0f) : glm::vec4(p[0], p[1], p[2], p[3]) / 255.0f;
  };
  int w = int(img.width), h = int(img.height);
  float x = u * w - 0.5f, y = v * h - 0.5f;
  if (smp.mag_filter == 9728) return texel(std::clamp(int(std::floor(x + 0.5f)), 0, w - 1), std::clamp(int(std::floor(y + 0.5f)), 0, h - 1));
  int x0 = int(std::floor(x)), y0 = int(std::floor(y));
  float fx = x - x0, fy = y - y0;
  auto at = [&](int xi, int yi) {
    bool clamp_s = smp.wrap_s == 33071, clamp_t = smp.wrap_t == 33071;
    xi = clamp_s ? std::clamp(xi, 0, w - 1) : ((xi % w) + w) % w;
    yi = clamp_t ? std::clamp(yi, 0, h - 1) : ((yi % h) + h) % h;
    return texel(xi, yi);
  };
  return glm::mix(glm::mix(at(x0, y0), at(x0 + 1, y0), fx), glm::mix(at(x0, y0 + 1), at(x0 + 1, y0 + 1), fx), fy);
}

SurfaceHit PathScene::shade(const reference::RayHit& h, glm::vec3 origin, glm::vec3 dir, float* alpha) const {
  SurfaceHit s;
  s.t = h.t;
  s.prim = h.prim;
  s.position = origin + h.t * dir;
  s.face_normal = h.face_normal;
  s.front = h.front;
  s.normal = h.normal;
  *alpha = 1.0f;
  if (h.draw >= draw_material_.size()) {  // a scene of bare triangles: the default material
    s.coat_normal = s.normal;
    return s;
  }
  const scene::Material& m = materials_[draw_material_[h.draw]];
  const auto& v = scene_.vertices;
  const scene::Vertex &a = v[h.vertices[0]], &b = v[h.vertices[1]], &c = v[h.vertices[2]];
  float w1 = h.barycentric.x, w2 = h.barycentric.y, w0 = 1.0f - w1 - w2;
  glm::vec2 uv0 = w0 * a.uv0 + w1 * b.uv0 + w2 * c.uv0, uv1 = w0 * a.uv1 + w1 * b.uv1 + w2 * c.uv1;
  glm::vec4 color = w0 * a.color + w1 * b.color + w2 * c.color;
  glm::vec4 tangent = w0 * a.tangent + w1 * b.tangent + w2 * c.tangent;
  using S = scene::TextureSlot;
  glm::vec4 base = m.base_color * color * texture(m.textures[S::base_color], uv0, uv1, true);
  *alpha = m.alpha_mode == scene::AlphaMode::opaque ? 1.0f
           : m.alpha_mode == scene::AlphaMode::mask ? (base.a >= m.alpha_cutoff ? 1.0f : 0.0f)
                                                    : std::clamp(base.a, 0.0f, 1.0f);
  glm::vec4 mr = texture(m.textures[S::metallic_roughness], uv0, uv1, false);
  SurfaceMaterial& sm = s.material;
  sm.albedo = glm::vec3(base);
  sm.metallic = m.metallic * mr.b;
  sm.roughness = m.roughness * mr.g;
  // reflectivity holds F0 with specularFactor folded in (the G-buffer's one F0): taken apart again.
  sm.specular = m.specular;
  sm.f0 = m.specular > 0.0f ? std::min(1.0f, 0.16f * m.reflectivity * m.reflectivity / m.specular) : 0.04f;
  sm.emission = emission(m, uv0, uv1);
  sm.coat = m.clearcoat * texture(m.textures[S::clearcoat], uv0, uv1, false).r;
  sm.coat_roughness = m.clearcoat_roughness * texture(m.textures[S::clearcoat_roughness], uv0, uv1, false).g;
  sm.sheen_color = m.sheen_color * glm::vec3(texture(m.textures[S::sheen_color], uv0, uv1, true));
  sm.sheen_roughness = m.sheen_roughness * texture(m.textures[S::sheen_roughness], uv0, uv1, false).a;
  sm.transmission = m.transmission;
  sm.thin = !(m.thickness > 0.0f);
  // Subsurface: the walk's mean free path per channel is the diffusion profile's spread, the
  // RMS of its Gaussians' standard deviations by their weights (the same reach as the raster's
  // blur, not the same profile shape); a profile with no Gaussians (transmittance only) stays
  // a diffuse surface.
  if (m.subsurface && !m.subsurface->variances.empty()) {
    const scene::SubsurfaceProfile& p = *m.subsurface;
    for (int k = 0; k < 3; ++k) {
      float wv = 0.0f, w = 0.0f;
      for (size_t i = 0; i < p.variances.size() && i < p.weights.size(); ++i) wv += p.weights[i][k] * p.variances[i], w += p.weights[i][k];
      float mm = w > 0.0f ? std::sqrt(std::max(wv / w, 0.0f)) : 0.0f;
      // A channel the profile does not spread scatters at 0.1 mm (a metre-scale scene's), so
      // that it comes out where it went in instead of starting its walk many free paths deep.
      sm.subsurface_mfp[k] = std::max(mm / std::max(p.mm_per_unit, 1e-30f), 1e-4f);
    }
    if (!finite3(sm.subsurface_mfp)) sm.subsurface_mfp = glm::vec3(0.0f);
  }
  if (!sm.thin && m.attenuation_distance > 0.0f && std::isfinite(m.attenuation_distance))
    for (int k = 0; k < 3; ++k) s.sigma[k] = -std::log(std::clamp(m.attenuation_color[k], 1e-6f, 1.0f)) / m.attenuation_distance;
  // Normal maps in the tangent frame of the geometry's own side; the result turned to the ray's.
  glm::vec3 n_geo = h.front ? h.normal : -h.normal;
  glm::vec3 t = unit_or(glm::vec3(tangent) - n_geo * glm::dot(n_geo, glm::vec3(tangent)), Frame(n_geo).t);
  glm::vec3 bt = glm::cross(n_geo, t) * (tangent.w < 0.0f ? -1.0f : 1.0f);
  auto mapped = [&](const scene::TextureRef& ref, float scale) {
    if (ref.image < 0) return n_geo;
    glm::vec3 tn = glm::vec3(texture(ref, uv0, uv1, false)) * 2.0f - 1.0f;
    tn.x *= scale, tn.y *= scale;
    return unit_or(t * tn.x + bt * tn.y + n_geo * tn.z, n_geo);
  };
  glm::vec3 wo = -dir;
  auto facing = [&](glm::vec3 n) {
    n = h.front ? n : -n;
    return glm::dot(n, wo) > 1e-3f ? n : h.normal;  // a mapped normal turned away from the eye: the geometry's
  };
  glm::vec3 n_base = mapped(m.textures[S::normal], m.normal_scale);
  if (m.carpaint.enabled) apply_carpaint(m.carpaint, s.position, wo, n_base, sm);
  s.normal = facing(n_base);
  s.coat_normal = sm.coat > 0.0f ? facing(mapped(m.textures[S::clearcoat_normal], m.clearcoat_normal_scale)) : s.normal;
  if (!finite3(sm.albedo) || !finite3(sm.emission)) sm.albedo = glm::vec3(0.0f), sm.emission = glm::vec3(0.0f);
  return s;
}

std::optional<SurfaceHit> PathScene::intersect(glm::vec3 origin, glm::vec3 dir, float tmax, Sampler& rng) const {
  float travelled = 0.0f;
  glm::vec3 o = origin;
  for (int k = 0; k < kMaxPassThrough; ++k) {
    float left = tmax - travelled;
    auto h = rays_->intersect(o, dir, 0.0f, left);
    float ts = stage_hit(o, dir, h ? h->t : left);
    if (ts < kInf) {
      SurfaceHit s;
      s.t = travelled + ts;
      s.position = o + ts * dir;
      s.position.y = stage_.centre.y;
      s.normal = s.coat_normal = s.face_normal = glm::vec3(0.0f, dir.y < 0.0f ? 1.0f : -1.0f, 0.0f);
      s.front = dir.y < 0.0f;
      s.stage = true;
      s.material = stage_.material;
      return s;
    }
    if (!h) return std::nullopt;
    float alpha = 1.0f;
    SurfaceHit s = shade(*h, o, dir, &alpha);
    if (alpha >= 1.0f || (alpha > 0.0f && rng.next() < alpha)) {
      s.t += travelled;
      return s;
    }
    travelled += h->t;
    o = reference::offset_origin(s.position, -h->face_normal);
  }
  return std::nullopt;
}

bool PathScene::occluded(glm::vec3 origin, glm::vec3 dir, float tmax, Sampler& rng) const {
  if (stage_hit(origin, dir, tmax) < kInf) return true;
  if (!any_alpha_) return rays_->occluded(origin, dir, 0.0f, tmax);
  return intersect(origin, dir, tmax, rng).has_value();
}

}  // namespace showroom::pathtrace
