#pragma once
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace showroom::scene {

// One vertex as the G-buffer pass reads it, already in world space.
struct Vertex {
  glm::vec3 position{0.0f};
  glm::vec3 normal{0.0f, 1.0f, 0.0f};
  glm::vec4 tangent{1.0f, 0.0f, 0.0f, 1.0f};
  glm::vec2 uv0{0.0f};
  glm::vec2 uv1{0.0f};
  glm::vec4 color{1.0f};
};

enum class AlphaMode { opaque, mask, blend };

struct TextureRef {
  int image = -1;    // index into Scene::images; -1: no texture in this slot
  int sampler = -1;  // index into Scene::samplers; -1: default (linear, repeat)
  int texcoord = 0;  // 0 or 1
  glm::mat3 transform{1.0f};  // KHR_texture_transform, applied to the texcoord
};

// In the order of shared_structs.h's SR_TEX_* and the material descriptor set.
enum TextureSlot {
  base_color = 0,
  metallic_roughness,
  normal,
  occlusion,
  emissive,
  clearcoat,            // KHR_materials_clearcoat: R is the factor
  clearcoat_roughness,  // G is the roughness
  clearcoat_normal,
  sheen_color,          // KHR_materials_sheen: RGB (sRGB) scales the colour
  sheen_roughness,      // A scales the roughness
  slot_count
};

// SHOWROOM_materials_carpaint (docs/materials.md, docs/carpaint.schema.json): the Porsche showcase's paint,
// a GGX base with metallic flakes under a clear coat, and a Fresnel-based second colour.
struct CarPaint {
  bool enabled = false;
  float flake_density = 0.5f;    // the share of the surface that is flake, 0..1
  float flake_size = 0.0005f;    // a flake's width, world units (metres), > 0
  float flake_roughness = 0.3f;  // how far flakes tilt from the surface (0: aligned), 0..1
  glm::vec3 flake_color{0.9f};   // the flakes' metallic reflectance (F0)
  glm::vec3 flip_color{0.0f};    // the base colour seen at grazing angles (the two-tone layer)
  float flip_strength = 0.0f;    // 0: no second colour, 1: all of it at grazing
};

// SHOWROOM_materials_subsurface (docs/sss.md, docs/subsurface.schema.json) and
// KHR_materials_diffuse_transmission: how light scatters under a material's surface, after the
// seed's "Deferred Subsurface Scattering using Compute Shaders" (Helix's ExtendedMaterialProfile):
// a diffusion profile as a sum of Gaussians (Jimenez), and back-lit transmittance.
constexpr size_t kMaxSubsurfaceGaussians = 4;  // shared_structs.h's SR_MAX_SSS_GAUSSIANS
constexpr size_t kMaxSubsurfaceProfiles = 15;  // SR_MAX_SSS_PROFILES less id 0, "none"
struct SubsurfaceProfile {
  std::string name;                // skin, wax, marble, jade, custom; or "none" (transmittance only)
  std::vector<float> variances;    // mm^2, one per Gaussian (none: no same-side scattering)
  std::vector<glm::vec3> weights;  // each Gaussian's share per channel; the rest stays unblurred
  float mm_per_unit = 1000.0f;     // how many millimetres a world unit is (1000: the scene is in metres)
  // Back-lit transmittance, tint x exp(-sigma thickness) (Beer-Lambert) when distance_based, else
  // the tint alone (thin surfaces: leaves, paper). sigma per world unit: the volume's attenuation,
  // or a built-in profile's; thickness: the volume's thicknessFactor, or a built-in profile's
  // measuring distance without a volume; tint: KHR_materials_diffuse_transmission's colour.
  glm::vec3 sigma{0.0f};
  glm::vec3 tint{1.0f};
  bool distance_based = false;
  float thickness = 0.0f;
  bool operator==(const SubsurfaceProfile&) const = default;
};

struct Material {
  std::string name;
  glm::vec4 base_color{1.0f};
  float metallic = 1.0f;
  float roughness = 1.0f;
  glm::vec3 emissive{0.0f};  // emissiveFactor * KHR_materials_emissive_strength
  float normal_scale = 1.0f;
  float occlusion_strength = 1.0f;
  float alpha_cutoff = 0.5f;
  float reflectivity = 0.5f;  // dielectric F0 = 0.16 * reflectivity^2 (Filament's): from KHR_materials_ior and _specular
  // KHR_materials_specular's specularFactor (folded into reflectivity too): the path tracer scales
  // the whole dielectric Fresnel by it, F0 and the grazing term, as the extension says.
  float specular = 1.0f;
  float clearcoat = 0.0f, clearcoat_roughness = 0.0f, clearcoat_normal_scale = 1.0f;  // KHR_materials_clearcoat
  CarPaint carpaint;
  // KHR_materials_sheen (fabric): a Charlie-distribution sheen lobe of this colour over the base.
  glm::vec3 sheen_color{0.0f};
  float sheen_roughness = 0.0f;
  // KHR_materials_transmission (the factor; drawn as glass in the forward pass) and
  // KHR_materials_volume (Beer-Lambert: sigma = -ln(attenuation_color) / attenuation_distance).
  float transmission = 0.0f;
  float thickness = 0.0f;             // world units through the surface; 0: thin-walled
  float attenuation_distance = 0.0f;  // 0: infinite (no absorption)
  glm::vec3 attenuation_color{1.0f};
  // extras.showroom.glow (the Porsche showcase's rim and glow materials): the emissive colour with
  // a Fresnel-like fall-off, (1 - n.v)^glow_power, added over the frame; 0: not a glow material.
  float glow_power = 0.0f;
  // Subsurface scattering: the profile (as the material says it; the import gathers the scene's
  // distinct ones into Scene::subsurface_profiles and sets subsurface_id, 1-based, 0: none) and
  // the share of back light let through (KHR_materials_diffuse_transmission's factor).
  std::optional<SubsurfaceProfile> subsurface;
  uint32_t subsurface_id = 0;
  float translucency = 0.0f;
  AlphaMode alpha_mode = AlphaMode::opaque;
  bool double_sided = false;
  std::array<TextureRef, slot_count> textures;
};

// Decoded texels, always RGBA8; whether they are sRGB is decided by the slot that samples them.
struct ImageData {
  std::string name;
  uint32_t width = 0, height = 0;
  std::vector<uint8_t> rgba8;
};

// glTF sampler enums as given (9728 NEAREST ... 10497 REPEAT).
struct Sampler {
  int mag_filter = 9729, min_filter = 9987, wrap_s = 10497, wrap_t = 10497;
};

// One drawn primitive instance: a range of the scene's index buffer and its material.
struct Draw {
  uint32_t first_index = 0;
  uint32_t index_count = 0;
  uint32_t material = 0;
  uint32_t node = 0;
  bool mirrored = false;  // the world transform flips handedness: front faces wind clockwise
  // KHR_materials_variants: (variant index, material) for the variants that remap this draw.
  std::vector<std::pair<uint32_t, uint32_t>> variant_materials;
  glm::vec3 bounds_min{0.0f}, bounds_max{0.0f};
  bool reflector = false;  // its node is a SHOWROOM_planar_reflector (the floor_reflection effect mirrors in it)
};

enum class LightType { directional, point, spot };
struct Light {
  LightType type = LightType::directional;
  glm::vec3 color{1.0f};
  float intensity = 1.0f;
  float range = 0.0f;  // 0: infinite
  float inner_cone = 0.0f, outer_cone = 0.7853982f;
  glm::vec3 position{0.0f};
  glm::vec3 direction{0.0f, 0.0f, -1.0f};  // direction the light travels
  // extras.showroom: castShadows (directional and spot lights cast unless false; point lights do
  // not), angularDiameterDeg (directional: the disk it subtends, default the sun's), radius (spot
  // and point: of the emitting sphere).
  bool cast_shadows = true;
  float angular_diameter = 0.00925f;  // radians: 0.53 degrees
  float radius = 0.0f;
};

// SHOWROOM_glow (docs/glow.md, docs/glow.schema.json): a glow sprite at a node, the Porsche showcase's
// small lights and flares: a camera-facing disc of `radiance` at its centre fading to nothing at
// `size`, drawn over the geometry and faded by how much of its core (`radius`) is occluded.
struct Glow {
  glm::vec3 position{0.0f};  // world
  glm::vec3 radiance{1.0f};  // linear, at the centre: colour x intensity
  float size = 0.1f;         // world units, the sprite's radius (> 0)
  float radius = 0.025f;     // world units, the occluded core (0 < radius <= size)
  uint32_t node = 0;
};

// SHOWROOM_reflection_probe (docs/probes.md, docs/reflection_probe.schema.json): a local reflection probe,
// an axis-aligned box in world space (the world bound of the node's box): the probes effect
// captures a cube of the scene from its centre, and points inside it reflect that cube with the
// reflection ray intersected with the box (parallax correction).
constexpr size_t kMaxReflectionProbes = 4;  // shared_structs.h's SR_MAX_PROBES
struct ReflectionProbe {
  glm::vec3 min{0.0f}, max{0.0f};  // world; every extent above 0
  uint32_t node = 0;
  glm::vec3 centre() const { return (min + max) * 0.5f; }
};

struct Camera {
  std::string name;
  bool orthographic = false;
  float yfov = 0.8f;         // radians, perspective
  float aspect = 0.0f;       // 0: the output's aspect
  float xmag = 1, ymag = 1;  // orthographic half extents
  float znear = 0.1f, zfar = 0.0f;  // zfar 0: none given (infinite perspective)
  glm::mat4 world{1.0f};     // camera-to-world
  bool placed = false;       // some node of the scene uses this camera
};

struct Bounds {
  glm::vec3 min{std::numeric_limits<float>::max()};
  glm::vec3 max{-std::numeric_limits<float>::max()};
  bool empty() const { return min.x > max.x; }
  void add(const glm::vec3& p) {
    min = glm::min(min, p);
    max = glm::max(max, p);
  }
  glm::vec3 center() const { return empty() ? glm::vec3(0.0f) : (min + max) * 0.5f; }
  float radius() const { return empty() ? 1.0f : glm::length(max - min) * 0.5f; }
};

// A glTF scene flattened for drawing: node transforms, bind-pose skins and default-weight
// morph targets are baked into world-space vertices.
struct Scene {
  std::vector<Vertex> vertices;
  std::vector<uint32_t> indices;
  std::vector<Draw> draws;
  std::vector<Material> materials;
  std::vector<ImageData> images;
  std::vector<Sampler> samplers;
  std::vector<Light> lights;
  std::vector<Glow> glows;
  std::vector<ReflectionProbe> probes;
  std::vector<SubsurfaceProfile> subsurface_profiles;  // Material::subsurface_id - 1 indexes it
  // SHOWROOM_planar_reflector nodes (docs/floor-reflection.md, docs/planar_reflector.schema.json): planar meshes,
  // all in this plane (xyz its unit normal, w its offset: n.p = w on it), that the
  // floor_reflection effect mirrors the scene in. Either side reflects: the frame's eye picks it.
  std::optional<glm::vec4> reflector_plane;
  std::vector<Camera> cameras;  // indexed like the glTF's cameras; world from the first node using it
  std::vector<std::string> node_names;
  std::vector<std::string> variants;  // KHR_materials_variants names, by index
  Bounds bounds;
  // Repairs made while loading ("meshes[2].primitives[0]: 12 zero-length normals replaced by face normals").
  std::vector<std::string> warnings;
  uint64_t triangle_count() const { return indices.size() / 3; }
  // The material draw `d` uses under variant `variant` (-1: the default materials).
  uint32_t material_of(const Draw& d, int variant) const {
    if (variant >= 0)
      for (auto& [v, m] : d.variant_materials)
        if (int(v) == variant) return m;
    return d.material;
  }
  int variant_index(const std::string& name) const {
    for (size_t i = 0; i < variants.size(); ++i)
      if (variants[i] == name) return int(i);
    return -1;
  }
};

}  // namespace showroom::scene
