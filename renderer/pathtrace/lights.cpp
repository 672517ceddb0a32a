#include "pathtrace/lights.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pathtrace/bsdf.h"

namespace showroom::pathtrace {

namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();

// A direction in the cone about `axis` of 1 - cos(half angle) = one_minus_cos, uniform in solid angle.
glm::vec3 sample_cone(glm::vec3 axis, float one_minus_cos, glm::vec2 u) {
  float cos_t = 1.0f - u.x * one_minus_cos;
  float sin_t = std::sqrt(std::max(0.0f, 1.0f - cos_t * cos_t)), phi = 2.0f * kPi * u.y;
  Frame fr(axis);
  return glm::normalize(fr.to_world({sin_t * std::cos(phi), sin_t * std::sin(phi), cos_t}));
}
}  // namespace

float power_heuristic(float a, float b) {
  if (std::isinf(a)) return 1.0f;
  if (!(a > 0.0f)) return 0.0f;
  float r = b / a;  // as a ratio: a^2 overflows for a tiny, far emitter
  return std::isfinite(r) ? 1.0f / (1.0f + r * r) : 0.0f;
}

EnvironmentLight::EnvironmentLight(std::shared_ptr<const environment::EnvironmentImage> image, float intensity, glm::vec2 rotation,
                                   bool sampled)
    : image_(std::move(image)), intensity_(intensity), rot_(rotation) {
  if (!image_ || image_->width == 0 || image_->height == 0 || !(intensity_ > 0.0f)) {
    image_.reset();
    return;
  }
  if (!sampled) return;
  uint32_t w = image_->width, h = image_->height;
  weight_.resize(size_t(w) * h);
  col_cdf_.resize(size_t(h) * (w + 1));
  row_cdf_.resize(h + 1);
  row_cdf_[0] = 0.0f;
  double total = 0.0;
  std::vector<double> rows(h);
  for (uint32_t y = 0; y < h; ++y) {
    float sin_t = std::sin((y + 0.5f) / h * kPi);
    double row = 0.0;
    float* cdf = &col_cdf_[size_t(y) * (w + 1)];
    cdf[0] = 0.0f;
    std::vector<double> acc(w + 1, 0.0);
    for (uint32_t x = 0; x < w; ++x) {
      float v = max3(image_->texel(x, y)) * sin_t;
      weight_[size_t(y) * w + x] = v;
      row += v;
      acc[x + 1] = row;
    }
    for (uint32_t x = 1; x <= w; ++x) cdf[x] = row > 0.0 ? float(acc[x] / row) : float(x) / w;
    rows[y] = row;
    total += row;
  }
  double acc = 0.0;
  for (uint32_t y = 0; y < h; ++y) {
    acc += rows[y];
    row_cdf_[y + 1] = total > 0.0 ? float(acc / total) : float(y + 1) / h;
  }
  total_ = total;
}

glm::vec3 EnvironmentLight::radiance(glm::vec3 d) const {
  if (!image_) return glm::vec3(0.0f);
  glm::vec2 uv = environment::equirect_uv(to_env(d));
  uint32_t x = std::min(uint32_t(std::max(0.0f, uv.x) * image_->width), image_->width - 1);
  uint32_t y = std::min(uint32_t(std::max(0.0f, uv.y) * image_->height), image_->height - 1);
  return image_->texel(x, y) * intensity_;
}

float EnvironmentLight::pdf(glm::vec3 d) const {
  if (!present()) return 0.0f;
  glm::vec2 uv = environment::equirect_uv(to_env(d));
  uint32_t w = image_->width, h = image_->height;
  uint32_t x = std::min(uint32_t(std::max(0.0f, uv.x) * w), w - 1), y = std::min(uint32_t(std::max(0.0f, uv.y) * h), h - 1);
  float sin_t = std::sin(uv.y * kPi);
  if (!(sin_t > 0.0f)) return 0.0f;
  double pdf_uv = double(weight_[size_t(y) * w + x]) * w * h / total_;
  return float(pdf_uv / (2.0 * kPi * kPi * sin_t));
}

std::optional<LightSample> EnvironmentLight::sample(glm::vec2 u) const {
  if (!present()) return std::nullopt;
  uint32_t w = image_->width, h = image_->height;
  auto find = [](const float* cdf, uint32_t n, float x) {
    uint32_t i = uint32_t(std::upper_bound(cdf, cdf + n + 1, x) - cdf);
    return std::clamp<uint32_t>(i, 1, n) - 1;
  };
  uint32_t y = find(row_cdf_.data(), h, u.y);
  float y0 = row_cdf_[y], y1 = row_cdf_[y + 1];
  float fy = y1 > y0 ? (u.y - y0) / (y1 - y0) : 0.5f;
  const float* cdf = &col_cdf_[size_t(y) * (w + 1)];
  uint32_t x = find(cdf, w, u.x);
  float x0 = cdf[x], x1 = cdf[x + 1];
  float fx = x1 > x0 ? (u.x - x0) / (x1 - x0) : 0.5f;
  glm::vec2 uv((x + std::clamp(fx, 0.0f, 0.999f)) / w, (y + std::clamp(fy, 0.0f, 0.999f)) / h);
  LightSample s;
  s.wi = glm::normalize(to_world(environment::equirect_direction(uv.x, uv.y)));
  s.distance = kInf;
  s.pdf = pdf(s.wi);
  if (!(s.pdf > 0.0f)) return std::nullopt;
  s.radiance = radiance(s.wi);
  return s;
}

SceneLight::SceneLight(const scene::Light& light) : l_(light) {
  glm::vec3 c = l_.color * l_.intensity;
  if (!std::isfinite(c.x + c.y + c.z)) c = glm::vec3(0.0f);
  l_.direction = glm::length(l_.direction) > 0.0f ? glm::normalize(l_.direction) : glm::vec3(0, 0, -1);
  if (l_.type == scene::LightType::directional) {
    float a = 0.5f * l_.angular_diameter;  // the disk's half angle
    if (std::isfinite(a) && a >= 1e-4f) {
      a = std::min(a, 0.5f * kPi - 1e-3f);
      delta_ = false;
      float s = std::sin(0.5f * a);
      one_minus_cos_ = 2.0f * s * s;  // 1 - cos(a), without cancellation
      cos_max_ = std::cos(a);
      float sin_a = std::sin(a);
      radiance_ = c / (kPi * sin_a * sin_a);
    } else {
      radiance_ = c;
    }
  } else {
    if (std::isfinite(l_.radius) && l_.radius > 0.0f) {
      delta_ = false;
      radiance_ = c / (kPi * l_.radius * l_.radius);
    } else {
      radiance_ = c;
    }
  }
}

glm::vec3 SceneLight::emitted(glm::vec3 p) const {
  glm::vec3 d = l_.position - p;
  float dist2 = std::max(glm::dot(d, d), 1e-8f);
  float atten = 1.0f;
  if (l_.range > 0.0f) {  // the windowing function KHR_lights_punctual recommends
    float r = dist2 / (l_.range * l_.range);
    atten *= std::clamp(1.0f - r * r, 0.0f, 1.0f);
  }
  if (l_.type == scene::LightType::spot) {
    float cos_outer = std::cos(l_.outer_cone), cos_inner = std::cos(l_.inner_cone);
    float cd = glm::dot(l_.direction, -d / std::sqrt(dist2));
    float t = std::clamp((cd - cos_outer) / std::max(1e-4f, cos_inner - cos_outer), 0.0f, 1.0f);
    atten *= t * t;
  }
  return radiance_ * atten;
}

std::optional<LightSample> SceneLight::sample(glm::vec3 p, glm::vec2 u) const {
  LightSample s;
  if (l_.type == scene::LightType::directional) {
    glm::vec3 to_light = -l_.direction;
    s.distance = kInf;
    if (delta_) {
      s.wi = to_light, s.radiance = radiance_, s.delta = true;
      return s;
    }
    s.wi = sample_cone(to_light, one_minus_cos_, u);
    s.pdf = 1.0f / (2.0f * kPi * one_minus_cos_);
    s.radiance = radiance_;
    return s;
  }
  glm::vec3 d = l_.position - p;
  float dist2 = glm::dot(d, d), dist = std::sqrt(dist2);
  if (!(dist > 0.0f) || !std::isfinite(dist)) return std::nullopt;
  glm::vec3 axis = d / dist;
  if (delta_) {
    s.wi = axis, s.distance = dist, s.delta = true;
    s.radiance = emitted(p) / std::max(dist2, 1e-8f);
    return s;
  }
  float r = l_.radius;
  if (dist <= r) return std::nullopt;  // inside the emitter: it lights nothing here
  float sin2 = r * r / dist2;
  float cos_max = std::sqrt(std::max(0.0f, 1.0f - sin2));
  float omc = sin2 < 1e-4f ? 0.5f * sin2 : 1.0f - cos_max;
  s.wi = sample_cone(axis, omc, u);
  s.pdf = 1.0f / (2.0f * kPi * omc);
  // The distance to the sphere along wi (the nearer root).
  float b = glm::dot(s.wi, d), c = dist2 - r * r;
  float disc = std::max(0.0f, b * b - c);
  s.distance = std::max(0.0f, b - std::sqrt(disc));
  s.radiance = emitted(p);
  return s;
}

std::optional<LightSample> SceneLight::hit(glm::vec3 p, glm::vec3 dir, float tmax) const {
  if (delta_) return std::nullopt;
  LightSample s;
  s.wi = dir;
  if (l_.type == scene::LightType::directional) {
    if (!std::isinf(tmax) || glm::dot(dir, -l_.direction) < cos_max_) return std::nullopt;
    s.distance = kInf;
    s.pdf = 1.0f / (2.0f * kPi * one_minus_cos_);
    s.radiance = radiance_;
    return s;
  }
  glm::vec3 d = l_.position - p;
  float dist2 = glm::dot(d, d), r = l_.radius;
  if (dist2 <= r * r) return std::nullopt;
  float b = glm::dot(dir, d), c = dist2 - r * r, disc = b * b - c;
  if (disc < 0.0f || b <= 0.0f) return std::nullopt;
  float t = b - std::sqrt(disc);
  if (!(t > 0.0f) || t >= tmax) return std::nullopt;
  float sin2 = r * r / dist2;
  float omc = sin2 < 1e-4f ? 0.5f * sin2 : 1.0f - std::sqrt(std::max(0.0f, 1.0f - sin2));
  s.distance = t;
  s.pdf = 1.0f / (2.0f * kPi * omc);
  s.radiance = emitted(p);
  return s;
}

}  // namespace showroom::pathtrace
