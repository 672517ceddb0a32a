#include "pathtrace/bsdf.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "environment/dfg.h"

namespace showroom::pathtrace {

float luminance(glm::vec3 c) { return 0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b; }
float max3(glm::vec3 c) { return std::max(c.r, std::max(c.g, c.b)); }

float ior_from_f0(float f0) {
  float s = std::sqrt(std::clamp(f0, 0.0f, 0.99f));
  return (1.0f + s) / (1.0f - s);
}

float d_ggx(float n_h, float a2) {
  float d = n_h * n_h * (a2 - 1.0f) + 1.0f;
  return a2 / (kPi * d * d);
}
// The same from the half vector itself: 1 - n.h^2 as |n x h|^2, which keeps its precision where a
// smooth lobe peaks (a2 is 4e-6 at the clamped roughness, below float's step of 1 - n.h^2 there).
float d_ggx(glm::vec3 n, glm::vec3 h, float a2) {
  float n_h = std::max(glm::dot(n, h), 0.0f);
  glm::vec3 c = glm::cross(n, h);
  float d = n_h * n_h * a2 + glm::dot(c, c);
  return d > 0.0f ? a2 / (kPi * d * d) : 0.0f;
}
float v_smith_ggx_correlated(float n_v, float n_l, float a2) {
  float gv = n_l * std::sqrt(n_v * n_v * (1.0f - a2) + a2);
  float gl = n_v * std::sqrt(n_l * n_l * (1.0f - a2) + a2);
  return 0.5f / std::max(gv + gl, 1e-7f);
}
float smith_g1(float n_v, float a2) { return 2.0f * n_v / (n_v + std::sqrt(a2 + (1.0f - a2) * n_v * n_v)); }

float sheen_dv(float n_h, float n_v, float n_l, float roughness) {
  return float(environment::sheen_dv(n_h, n_v, n_l, roughness));
}

float sheen_albedo(float n_v, float roughness) {
  // E by n.v (columns) and roughness (rows) at texel centres, bilinear between them.
  constexpr int kSize = 32;
  static const std::vector<float> table = [] {
    std::vector<float> t(kSize * kSize);
    for (int j = 0; j < kSize; ++j)
      for (int i = 0; i < kSize; ++i) t[j * kSize + i] = environment::sheen_albedo((i + 0.5f) / kSize, (j + 0.5f) / kSize, 256);
    return t;
  }();
  float x = std::clamp(n_v * kSize - 0.5f, 0.0f, kSize - 1.0f), y = std::clamp(roughness * kSize - 0.5f, 0.0f, kSize - 1.0f);
  int x0 = int(x), y0 = int(y), x1 = std::min(x0 + 1, kSize - 1), y1 = std::min(y0 + 1, kSize - 1);
  float fx = x - x0, fy = y - y0;
  auto at = [&](int i, int j) { return table[j * kSize + i]; };
  return (at(x0, y0) * (1 - fx) + at(x1, y0) * fx) * (1 - fy) + (at(x0, y1) * (1 - fx) + at(x1, y1) * fx) * fy;
}

Frame::Frame(glm::vec3 nn) : n(nn) {
  float sign = std::copysign(1.0f, n.z);
  float a = -1.0f / (sign + n.z), b0 = n.x * n.y * a;
  t = {1.0f + sign * n.x * n.x * a, sign * b0, -sign * n.x};
  b = {b0, sign + n.y * n.y * a, -n.y};
}

namespace {
glm::vec3 schlick(glm::vec3 f0, float v_h) {
  float f = std::pow(1.0f - std::clamp(v_h, 0.0f, 1.0f), 5.0f);
  return f0 + (1.0f - f0) * f;
}

// Heitz 2018, "Sampling the GGX Distribution of Visible Normals": the reflected direction.
glm::vec3 sample_vndf(const Frame& fr, glm::vec3 wo, float alpha, glm::vec2 u) {
  glm::vec3 v = fr.to_local(wo);
  glm::vec3 vh = glm::normalize(glm::vec3(alpha * v.x, alpha * v.y, std::max(v.z, 1e-6f)));
  float lensq = vh.x * vh.x + vh.y * vh.y;
  glm::vec3 t1 = lensq > 0.0f ? glm::vec3(-vh.y, vh.x, 0.0f) / std::sqrt(lensq) : glm::vec3(1, 0, 0);
  glm::vec3 t2 = glm::cross(vh, t1);
  float r = std::sqrt(u.x), phi = 2.0f * kPi * u.y;
  float p1 = r * std::cos(phi), p2 = r * std::sin(phi);
  float s = 0.5f * (1.0f + vh.z);
  p2 = (1.0f - s) * std::sqrt(std::max(0.0f, 1.0f - p1 * p1)) + s * p2;
  glm::vec3 nh = p1 * t1 + p2 * t2 + std::sqrt(std::max(0.0f, 1.0f - p1 * p1 - p2 * p2)) * vh;
  glm::vec3 ne = glm::normalize(glm::vec3(alpha * nh.x, alpha * nh.y, std::max(0.0f, nh.z)));
  glm::vec3 m = fr.to_world(ne);
  return 2.0f * glm::dot(wo, m) * m - wo;
}

float vndf_pdf(glm::vec3 n, glm::vec3 wo, glm::vec3 wi, float a2) {
  glm::vec3 h = wo + wi;
  float len = glm::length(h);
  if (!(len > 0.0f)) return 0.0f;
  h /= len;
  float n_h = glm::dot(n, h);
  if (n_h <= 0.0f || glm::dot(wo, h) <= 0.0f) return 0.0f;
  float n_v = std::max(glm::dot(n, wo), 1e-4f);
  return d_ggx(n, h, a2) * smith_g1(n_v, a2) / (4.0f * n_v);
}

glm::vec3 sample_cosine(const Frame& fr, glm::vec2 u) {
  float r = std::sqrt(u.x), phi = 2.0f * kPi * u.y;
  return fr.to_world({r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0f, 1.0f - u.x))});
}

float alpha_of(float roughness) {
  float r = std::max(roughness, kMinRoughness);
  return r * r;
}
}  // namespace

Bsdf::Bsdf(const SurfaceMaterial& m, glm::vec3 n, glm::vec3 coat_n, glm::vec3 ng, glm::vec3 wo, bool front)
    : m_(m), n_(n), coat_n_(coat_n), ng_(ng), wo_(wo), front_(front) {
  m_.metallic = std::clamp(m_.metallic, 0.0f, 1.0f);
  m_.transmission = std::clamp(m_.transmission, 0.0f, 1.0f);
  m_.coat = std::clamp(m_.coat, 0.0f, 1.0f);
  m_.albedo = glm::clamp(m_.albedo, glm::vec3(0.0f), glm::vec3(1.0f));
  n_v_ = std::clamp(glm::dot(n_, wo_), 1e-4f, 1.0f);
  alpha_ = alpha_of(m_.roughness);
  a2_ = alpha_ * alpha_;
  m_.f0 = std::clamp(m_.f0, 0.0f, 1.0f);
  m_.specular = std::clamp(m_.specular, 0.0f, 1.0f);
  glm::vec3 f_v = fresnel(n_v_);
  diffuse_ = m_.albedo * (1.0f - m_.metallic) * (1.0f - m_.transmission);
  float keep = 1.0f;  // what the layers above leave the base, seen from wo
  if (max3(m_.sheen_color) > 0.0f) {
    sheen_e_v_ = sheen_albedo(n_v_, std::max(m_.sheen_roughness, kMinSheenRoughness));
    keep *= 1.0f - max3(m_.sheen_color) * std::min(sheen_e_v_, 1.0f);
  }
  float fc_v = 0.0f;
  if (m_.coat > 0.0f) {
    coat_alpha_ = alpha_of(m_.coat_roughness);
    coat_a2_ = coat_alpha_ * coat_alpha_;
    fc_v = schlick(glm::vec3(0.04f), std::clamp(glm::dot(coat_n_, wo_), 1e-4f, 1.0f)).x * m_.coat;
  }
  transmit_ = m_.albedo * (1.0f - m_.metallic) * m_.transmission * (1.0f - f_v) * (1.0f - fc_v);
  float w_subsurface = 0.0f;
  if (max3(m_.subsurface_mfp) > 0.0f) {  // the diffuse base goes under the surface, and is not evaluated
    subsurface_ = (1.0f - m_.metallic) * (1.0f - m_.transmission) * (1.0f - f_v) * keep * (1.0f - fc_v);
    w_subsurface = max3(diffuse_) * (1.0f - max3(f_v)) * keep * (1.0f - fc_v);
    diffuse_ = glm::vec3(0.0f);
  }
  // Lobe choice by what each reflects towards wo (an estimate; any positive split is unbiased).
  float w_spec = std::max(max3(f_v), 0.02f) * keep * (1.0f - fc_v);
  float w_diff = (max3(diffuse_) * (1.0f - max3(f_v)) * keep + max3(m_.sheen_color) * sheen_e_v_) * (1.0f - fc_v);
  float w_coat = fc_v;
  float w_trans = max3(transmit_);
  float sum = w_spec + w_diff + w_coat + w_trans + w_subsurface;
  if (!(sum > 0.0f) || !std::isfinite(sum)) return;  // reflects nothing: sample() ends the path
  p_spec_ = w_spec / sum, p_diffuse_ = w_diff / sum, p_coat_ = w_coat / sum, p_transmit_ = w_trans / sum;
  p_subsurface_ = w_subsurface / sum;
}

glm::vec3 Bsdf::fresnel(float v_h) const {
  return glm::mix(m_.specular * schlick(glm::vec3(m_.f0), v_h), schlick(m_.albedo, v_h), m_.metallic);
}

glm::vec3 Bsdf::base(glm::vec3 wi, float n_l) const {
  glm::vec3 h = glm::normalize(wo_ + wi);
  float v_h = std::clamp(glm::dot(wo_, h), 0.0f, 1.0f), n_h = std::clamp(glm::dot(n_, h), 0.0f, 1.0f);
  glm::vec3 f = fresnel(v_h);
  glm::vec3 spec = f * (d_ggx(n_, h, a2_) * v_smith_ggx_correlated(n_v_, n_l, a2_));
  glm::vec3 diff = (1.0f - f) * diffuse_ * (1.0f / kPi);  // glTF's fresnel_mix, by v.h
  if (max3(m_.sheen_color) > 0.0f) {
    float sr = std::max(m_.sheen_roughness, kMinSheenRoughness);
    float e = std::max(sheen_e_v_, sheen_albedo(n_l, sr));
    float scale = 1.0f - max3(m_.sheen_color) * std::min(e, 1.0f);
    float norm = e > 1.0f ? 1.0f / e : 1.0f;
    spec = spec * scale + m_.sheen_color * (sheen_dv(n_h, n_v_, n_l, sr) * norm);
    diff *= scale;
  }
  glm::vec3 out = (spec + diff) * n_l;
  if (m_.coat > 0.0f) {
    float c_l = glm::dot(coat_n_, wi);
    float c_v = std::clamp(glm::dot(coat_n_, wo_), 1e-4f, 1.0f);
    float fc = schlick(glm::vec3(0.04f), v_h).x * m_.coat;
    out *= 1.0f - fc;
    if (c_l > 0.0f) {
      out += glm::vec3(fc * d_ggx(coat_n_, h, coat_a2_) * v_smith_ggx_correlated(c_v, c_l, coat_a2_) * c_l);
    }
  }
  return out;
}

glm::vec3 Bsdf::eval(glm::vec3 wi) const {
  float n_l = glm::dot(n_, wi);
  if (n_l <= 0.0f || glm::dot(ng_, wi) <= 0.0f || !has_smooth_lobes()) return glm::vec3(0.0f);
  return base(wi, n_l);
}

float Bsdf::pdf(glm::vec3 wi) const {
  float n_l = glm::dot(n_, wi);
  if (n_l <= 0.0f || glm::dot(ng_, wi) <= 0.0f) return 0.0f;
  float p = p_diffuse_ * n_l / kPi;
  if (p_spec_ > 0.0f) p += p_spec_ * vndf_pdf(n_, wo_, wi, a2_);
  if (p_coat_ > 0.0f) p += p_coat_ * vndf_pdf(coat_n_, wo_, wi, coat_a2_);
  return p;
}

std::optional<Bsdf::Sample> Bsdf::sample(glm::vec2 u, float u_lobe) const {
  Sample s;
  if (u_lobe < p_transmit_) {
    // Through a microfacet of the base's roughness, from its visible normals (the surface's own when
    // smooth). Only sampled, never evaluated: light arrives through it by BSDF sampling alone, so it
    // counts as a delta lobe; its weight is the tint times the masking of the way out.
    s.delta = true;
    s.transmitted = true;
    glm::vec3 m = n_;
    bool rough = alpha_ > kMinRoughness * kMinRoughness * 1.01f;
    if (rough) m = glm::normalize(wo_ + sample_vndf(Frame(n_), wo_, alpha_, u));
    if (m_.thin) {  // the reflection about m mirrored through the surface: -wo when smooth
      glm::vec3 r = 2.0f * glm::dot(wo_, m) * m - wo_;
      s.wi = r - 2.0f * glm::dot(r, n_) * n_;
    } else {
      float eta = front_ ? 1.0f / ior_from_f0(m_.f0) : ior_from_f0(m_.f0);
      glm::vec3 r = glm::refract(-wo_, m, eta);
      if (glm::dot(r, r) > 0.0f) {
        s.wi = glm::normalize(r);
      } else {  // total internal reflection
        s.wi = glm::reflect(-wo_, m);
        s.transmitted = false;
      }
    }
    float out = std::abs(glm::dot(s.wi, n_));
    if (!(out > 0.0f) || (s.transmitted && glm::dot(s.wi, ng_) >= 0.0f) || (!s.transmitted && glm::dot(s.wi, ng_) <= 0.0f))
      return std::nullopt;
    s.weight = transmit_ / p_transmit_ * (rough ? smith_g1(out, a2_) : 1.0f);
    return s;
  }
  float x = u_lobe - p_transmit_;
  if (x < p_subsurface_) {  // under the surface, cosine-distributed about -n; the walk follows
    s.delta = true;
    s.transmitted = true;
    s.subsurface = true;
    s.wi = sample_cosine(Frame(-n_), u);
    if (!(glm::dot(s.wi, ng_) < 0.0f)) return std::nullopt;
    s.weight = subsurface_ / p_subsurface_;
    return s;
  }
  x -= p_subsurface_;
  Frame fr(n_);
  if (x < p_diffuse_) s.wi = sample_cosine(fr, u);
  else if (x < p_diffuse_ + p_spec_) s.wi = sample_vndf(fr, wo_, alpha_, u);
  else if (p_coat_ > 0.0f) s.wi = sample_vndf(Frame(coat_n_), wo_, coat_alpha_, u);
  else return std::nullopt;
  s.pdf = pdf(s.wi);
  if (!(s.pdf > 0.0f) || !std::isfinite(s.pdf)) return std::nullopt;
  s.weight = eval(s.wi) / s.pdf;
  if (!std::isfinite(s.weight.x + s.weight.y + s.weight.z)) return std::nullopt;
  return s;
}

}  // namespace showroom::pathtrace
