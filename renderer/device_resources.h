#pragma once
// What every frame on a device shares: the context, a command pool, the descriptor set layouts
// of the frame and the materials, samplers, the white texel, the frame constants and lights
// buffers with their set, the per-frame descriptor arena and the frame graph's resource pool.
// Every Vulkan object here is RAII.
#include <memory>

#include "graph_pool.h"
#include "shared_structs.h"
#include "passes/passes.h"
#include "vk/context.h"
#include "vk/resources.h"
#include "vk/unique.h"

namespace showroom {

class DeviceResources : public passes::ViewSets {
 public:
  static constexpr uint32_t kMaxLights = 256;
  explicit DeviceResources(const vk::ContextOptions& options);
  ~DeviceResources();
  DeviceResources(const DeviceResources&) = delete;
  DeviceResources& operator=(const DeviceResources&) = delete;

  const vk::Context& context() const { return *ctx_; }
  VkDevice device() const { return ctx_->device(); }
  VkCommandPool command_pool() const { return pool_; }
  const passes::SharedLayouts& layouts() const { return layouts_; }
  VkSampler point_sampler() const { return point_; }          // nearest, clamped: texel reads
  VkSampler linear_sampler() const { return linear_; }        // linear with mips, clamped: filtering, mip chains
  VkSampler material_sampler() const { return material_; }    // linear with mips, repeating: glTF's default
  const vk::Image& white() const { return white_; }
  vk::Buffer& frame_buffer() { return frame_; }
  vk::Buffer& lights_buffer() { return lights_; }
  passes::DescriptorArena& arena() { return *arena_; }
  GraphPool& graph_pool() { return *graph_pool_; }
  // The device-wide part of a frame's setup: sets, arena, samplers and views. Begins a frame:
  // the view sets of the last one are reused.
  passes::FrameSetup frame_setup();
  VkDescriptorSet view_set(const gpu::FrameUniforms& constants) override;

 private:
  std::unique_ptr<vk::Context> ctx_;  // first: destroyed last
  vk::UniqueCommandPool pool_;
  vk::UniqueSetLayout frame_layout_, material_layout_;
  vk::UniquePipelineLayout scene_layout_;
  passes::SharedLayouts layouts_;  // the handles above
  vk::UniqueSampler point_, linear_, material_;
  vk::Image white_;
  vk::Buffer frame_, lights_;
  vk::UniqueDescriptorPool frame_pool_;
  VkDescriptorSet frame_set_ = VK_NULL_HANDLE;
  std::unique_ptr<passes::DescriptorArena> arena_;
  std::unique_ptr<GraphPool> graph_pool_;
  // Views of their own: one buffer and set each, kept and reused frame after frame.
  struct View {
    vk::Buffer constants;
    VkDescriptorSet set;
  };
  std::vector<vk::UniqueDescriptorPool> view_pools_;
  std::vector<View> views_;
  size_t views_used_ = 0;
};

}  // namespace showroom
