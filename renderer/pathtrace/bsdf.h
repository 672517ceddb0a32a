#pragma once
// The path tracer's surface scattering: the raster path's material model (shaders/include/brdf.glsl),
// which is glTF 2.0's (the specification's Appendix B), as a BSDF that can be sampled, so that the
// truth and the rasterizer differ in light transport only:
//  - a base of Lambert diffuse, albedo (1 - metallic), under GGX specular (glTF's fresnel_mix by
//    v.h, which reflects more than it receives at grazing views: a white dielectric of roughness
//    0.3 reflects 1.27 at n.v 0.1, measured by tests/test_pathtrace.cpp) with the
//    height-correlated Smith visibility and Schlick's Fresnel, mix(specular Schlick(f0), Schlick(albedo),
//    metallic): KHR_materials_specular's factor scales the whole dielectric Fresnel, F0 and F90;
//    perceptual roughness clamped to brdf.glsl's MIN_ROUGHNESS;
//  - KHR_materials_sheen: the Charlie lobe over the base, which keeps 1 - max(colour) E of it (the
//    extension's albedo scaling, with E the larger of the two directions' for reciprocity);
//  - KHR_materials_clearcoat: a GGX layer of F0 0.04 over both; the layer below gets 1 - Fc;
//  - KHR_materials_transmission: that share of the diffuse base becomes a dielectric transmission
//    through microfacets of the base's roughness, tinted by the albedo: when thin-walled the
//    microfacet reflection mirrored through the surface (straight through when smooth), else
//    refracted at the IOR (KHR_materials_volume absorbs along the path inside);
//  - subsurface scattering: the diffuse base's light goes under the surface (1 - F(n.v) of it,
//    from wo) for a random walk that the path tracer runs (path_tracer.cpp); not evaluated, so
//    light reaches it only through the walk's exit.
// Directions are world-space unit vectors pointing away from the surface; eval() includes the
// cosine of the incident direction.
#include <optional>

#include <glm/glm.hpp>

namespace showroom::pathtrace {

constexpr float kPi = 3.14159265358979f;
constexpr float kMinRoughness = 0.045f;       // brdf.glsl's MIN_ROUGHNESS
constexpr float kMinSheenRoughness = 0.07f;   // brdf.glsl's MIN_SHEEN_ROUGHNESS

// What a material is at one point, its textures applied.
struct SurfaceMaterial {
  glm::vec3 albedo{0.8f};
  float metallic = 0.0f;
  float roughness = 1.0f;      // perceptual
  float f0 = 0.04f;            // dielectric Fresnel at normal incidence (from the IOR and specular colour)
  float specular = 1.0f;       // KHR_materials_specular's factor
  float coat = 0.0f, coat_roughness = 0.0f;
  glm::vec3 sheen_color{0.0f};
  float sheen_roughness = 0.0f;
  float transmission = 0.0f;
  bool thin = true;            // thin-walled transmission: no refraction
  glm::vec3 emission{0.0f};
  // > 0: the diffuse base scatters under the surface, a random walk (path_tracer.cpp) with this
  // mean free path per channel, in world units; the walk's medium gives back the albedo.
  glm::vec3 subsurface_mfp{0.0f};
};

float luminance(glm::vec3 c);
float max3(glm::vec3 c);
// The dielectric IOR whose normal-incidence Fresnel is f0.
float ior_from_f0(float f0);

class Bsdf {
 public:
  // `n`: the shading normal, `coat_n` the coat's, `ng` the face's; all facing `wo`'s side.
  Bsdf(const SurfaceMaterial& m, glm::vec3 n, glm::vec3 coat_n, glm::vec3 ng, glm::vec3 wo, bool front);
  // f(wo, wi) |n.wi| of the lobes that are not delta; 0 below the surface.
  glm::vec3 eval(glm::vec3 wi) const;
  // The solid-angle density with which sample() picks wi among the lobes that are not delta.
  float pdf(glm::vec3 wi) const;
  struct Sample {
    glm::vec3 wi{0.0f};
    glm::vec3 weight{0.0f};  // f |n.wi| / pdf
    float pdf = 0.0f;        // 0 for a delta lobe
    bool delta = false;
    bool transmitted = false;  // wi goes through the surface
    bool subsurface = false;   // into the surface for a random walk (wi cosine-distributed below it)
  };
  // A direction by the lobes' weights; none when the path ends here (all absorbed).
  std::optional<Sample> sample(glm::vec2 u, float u_lobe) const;
  bool has_smooth_lobes() const { return p_diffuse_ + p_spec_ + p_coat_ > 0.0f; }

 private:
  glm::vec3 base(glm::vec3 wi, float n_l) const;
  glm::vec3 fresnel(float v_h) const;
  SurfaceMaterial m_;
  glm::vec3 n_, coat_n_, ng_, wo_;
  bool front_;
  glm::vec3 diffuse_, transmit_;
  float n_v_, a2_, alpha_, coat_a2_ = 0, coat_alpha_ = 0, sheen_e_v_ = 0;
  glm::vec3 subsurface_{0.0f};  // what the base lets into a subsurface walk, seen from wo (the walk adds the colour)
  float p_diffuse_ = 0, p_spec_ = 0, p_coat_ = 0, p_transmit_ = 0, p_subsurface_ = 0;
};

// GGX pieces, shared with the tests.
float d_ggx(float n_h, float a2);
float d_ggx(glm::vec3 n, glm::vec3 h, float a2);  // precise where the lobe peaks
float v_smith_ggx_correlated(float n_v, float n_l, float a2);
float smith_g1(float n_v, float a2);
// The sheen lobe's D V (brdf.glsl's sheen_dv) and its directional albedo E(n.v, roughness), from a
// table computed once.
float sheen_dv(float n_h, float n_v, float n_l, float roughness);
float sheen_albedo(float n_v, float roughness);

// An orthonormal frame about n (Duff et al. 2017, "Building an Orthonormal Basis, Revisited").
struct Frame {
  glm::vec3 t, b, n;
  explicit Frame(glm::vec3 n);
  glm::vec3 to_local(glm::vec3 v) const { return {glm::dot(v, t), glm::dot(v, b), glm::dot(v, n)}; }
  glm::vec3 to_world(glm::vec3 v) const { return t * v.x + b * v.y + n * v.z; }
};

}  // namespace showroom::pathtrace
