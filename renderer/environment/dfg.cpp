#include "environment/dfg.h"

#include <algorithm>
#include <cmath>

#include "reference/sampling.h"

namespace showroom::environment {

namespace {
constexpr float kPi = 3.14159265358979f;
constexpr float kMinRoughness = 0.045f;  // as shaders/include/brdf.glsl

float v_smith_correlated(float n_v, float n_l, float a2) {
  float gv = n_l * std::sqrt(n_v * n_v * (1.0f - a2) + a2);
  float gl = n_v * std::sqrt(n_l * n_l * (1.0f - a2) + a2);
  return 0.5f / std::max(gv + gl, 1e-7f);
}
}  // namespace

glm::vec2 dfg(float n_v, float roughness, uint32_t samples) {
  float r = std::max(roughness, kMinRoughness);
  float a2 = r * r * r * r;
  glm::vec3 v(std::sqrt(std::max(0.0f, 1.0f - n_v * n_v)), 0.0f, n_v);  // n = +z
  double x = 0, y = 0;
  for (uint32_t i = 0; i < samples; ++i) {
    float u1 = (i + 0.5f) / samples, u2 = reference::radical_inverse(i);
    // GGX half vectors, pdf(h) = D(h) (n.h).
    float cos_t = std::sqrt((1.0f - u1) / (1.0f + (a2 - 1.0f) * u1));
    float sin_t = std::sqrt(std::max(0.0f, 1.0f - cos_t * cos_t));
    float phi = 2.0f * kPi * u2;
    glm::vec3 h(sin_t * std::cos(phi), sin_t * std::sin(phi), cos_t);
    glm::vec3 l = 2.0f * glm::dot(v, h) * h - v;
    float n_l = l.z, n_h = h.z, v_h = glm::dot(v, h);
    if (n_l <= 0.0f || v_h <= 0.0f) continue;
    // f cos / pdf(l) with pdf(l) = D (n.h) / (4 v.h) and f = D V F: V F 4 (v.h) (n.l) / (n.h).
    float w = v_smith_correlated(n_v, n_l, a2) * 4.0f * v_h * n_l / n_h;
    float fc = std::pow(1.0f - v_h, 5.0f);
    x += (1.0f - fc) * w;
    y += fc * w;
  }
  return {float(x / samples), float(y / samples)};
}

double sheen_dv(double n_h, double n_v, double n_l, double roughness) {
  double r = std::max(double(roughness), double(kMinSheenRoughness));
  double inv_a = 1.0 / (r * r);
  double sin2 = std::max(0.0, 1.0 - n_h * n_h);
  double d = (2.0 + inv_a) * std::pow(sin2, 0.5 * inv_a) / (2.0 * kPi);
  return d / (4.0 * (n_l + n_v - n_l * n_v));
}

float sheen_albedo(float n_v, float roughness, uint32_t samples) {
  glm::dvec3 v(std::sqrt(std::max(0.0, 1.0 - double(n_v) * n_v)), 0.0, n_v);  // n = +z
  double e = 0;
  for (uint32_t i = 0; i < samples; ++i) {
    // Uniform over the hemisphere (pdf 1 / 2 pi): the lobe is wide, and grazing where it peaks.
    double z = (i + 0.5) / samples, phi = 2.0 * kPi * reference::radical_inverse(i);
    double s = std::sqrt(std::max(0.0, 1.0 - z * z));
    glm::dvec3 l(s * std::cos(phi), s * std::sin(phi), z);
    glm::dvec3 h = glm::normalize(v + l);
    e += sheen_dv(h.z, n_v, z, roughness) * z;
  }
  return float(e * 2.0 * kPi / samples);
}

std::vector<glm::vec4> dfg_table(uint32_t size, uint32_t samples) {
  std::vector<glm::vec4> t(size_t(size) * size);
  for (uint32_t j = 0; j < size; ++j)
    for (uint32_t i = 0; i < size; ++i) {
      float n_v = (i + 0.5f) / size, r = (j + 0.5f) / size;
      t[size_t(j) * size + i] = glm::vec4(dfg(n_v, r, samples), sheen_albedo(n_v, r, samples), 0.0f);
    }
  return t;
}

}  // namespace showroom::environment
