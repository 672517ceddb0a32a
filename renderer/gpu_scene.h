#pragma once
#include <memory>

#include "reference/ray_scene.h"
#include <map>
#include <memory>
#include <vector>
#include <vulkan/vulkan.h>

#include "core/settings.h"
#include "scene/scene.h"
#include "shared_structs.h"
#include "vk/resources.h"
#include "vk/unique.h"

namespace showroom {

// Shared GPU objects a scene upload needs from the renderer.
struct UploadContext {
  const vk::Context* ctx;
  VkCommandPool pool;
  VkDescriptorSetLayout material_layout;
  VkImageView white_view;  // bound to empty texture slots
  VkSampler default_sampler;
};

// A material with the request's factor overrides of it (`index` is its index in the scene) applied
// in order: what the GPU's uniform slots hold (GpuScene::apply_material_overrides) and the path
// tracer shades.
scene::Material with_overrides(scene::Material material, uint32_t index, const std::vector<MaterialOverride>& overrides);

// A scene resident on the GPU: geometry, textures with mips, samplers and one descriptor set per
// material (lavapipe has no descriptor indexing, so textures are bound per draw).
class GpuScene {
 public:
  GpuScene(const UploadContext& up, const scene::Scene& scene);
  // The same, keeping the scene alive as long as this or a trace that took shared_scene() lives.
  GpuScene(const UploadContext& up, std::shared_ptr<const scene::Scene> scene);
  ~GpuScene();
  GpuScene(const GpuScene&) = delete;
  GpuScene& operator=(const GpuScene&) = delete;

  VkBuffer vertex_buffer() const { return vertices_.handle(); }
  VkBuffer index_buffer() const { return indices_.handle(); }
  VkDescriptorSet material_set(uint32_t m) const { return material_sets_[m]; }
  const scene::Scene& scene() const { return scene_; }
  // Unique per upload in this process (an address may be reused after a scene is freed).
  uint64_t uid() const { return uid_; }
  // Whether the upload `uid` still lives: what an effect keeps per scene (the shadows effect's
  // maps) goes when its scene does.
  static bool live(uint64_t uid);
  uint64_t gpu_bytes() const { return bytes_; }
  // Whether a material has a clear coat (or is car paint) with the overrides last applied.
  bool coated(uint32_t material) const;
  // Whether it has a sheen (KHR_materials_sheen's colour is not black).
  bool sheened(uint32_t material) const;
  // Sets every material's factors to the glTF's, with `overrides` on top, rewriting only the
  // uniform slots that change. Call between frames (the render thread waits on each frame).
  void apply_material_overrides(const std::vector<MaterialOverride>& overrides) const;
  // The scene's triangles as a BVH for the CPU references, built on first use and kept with the
  // scene (its build time: ray_scene().build_ms()). Build it on the render thread; once built it is
  // immutable, and the shared one may be traced from any thread (picks answered off the queue).
  const reference::RayScene& ray_scene(int variant = -1) const { return *shared_ray_scene(variant); }
  // The scene for a trace on another thread to hold (the path tracer reads its vertices and
  // textures): owning when it was uploaded shared, else (the tests', the benches') only pointing.
  std::shared_ptr<const scene::Scene> shared_scene() const {
    return keep_ ? keep_ : std::shared_ptr<const scene::Scene>(std::shared_ptr<const scene::Scene>(), &scene_);
  }
  std::shared_ptr<const reference::RayScene> shared_ray_scene(int variant = -1, bool with_blend = false) const;
  // The scene's subsurface profiles (gpu::SubsurfaceProfiles; the sss effect reads them).
  VkBuffer subsurface_profiles() const { return profiles_.handle(); }
  // Whether a material's profile blurs (has a Gaussian): the sss effect is called for by it.
  bool scatters(uint32_t material) const;
  // Whether a material lets back light through (a profile and a translucency): the lighting
  // wants the shadowed light's path through it.
  bool back_lit(uint32_t material) const;

 private:
  const vk::Image& texture(uint32_t image, bool srgb);
  VkSampler sampler(int index) const;

  const vk::Context& ctx_;
  std::shared_ptr<const scene::Scene> keep_;  // before scene_: set when uploaded shared
  const scene::Scene& scene_;
  UploadContext up_;
  vk::Buffer vertices_, indices_, materials_, profiles_;
  std::map<std::pair<uint32_t, bool>, vk::Image> textures_;
  std::vector<vk::UniqueSampler> samplers_;
  vk::UniqueDescriptorPool pool_;
  std::vector<VkDescriptorSet> material_sets_;
  uint64_t bytes_ = 0;
  uint64_t uid_ = 0;
  VkDeviceSize material_slot_ = 0;
  mutable std::vector<gpu::MaterialUniforms> material_uniforms_;
  mutable std::map<std::pair<int, bool>, std::shared_ptr<const reference::RayScene>> rays_;  // per variant (BLEND draws differ), with BLEND or not  // what the uniform slots hold now
};

}  // namespace showroom
