#pragma once
#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "frame_graph.h"
#include "gpu_scene.h"
#include "passes/passes.h"
#include "render_params.h"
#include "scene/scene.h"
#include "vk/context.h"
#include "vk/resources.h"

namespace showroom {

struct RenderResult {
  protocol::ImageFormat format;
  uint32_t width = 0, height = 0;
  std::vector<uint8_t> rgba8;  // colour outputs: sRGB RGBA8
  std::vector<float> rgba32f;  // EXR: linear HDR RGBA
  std::vector<PassTiming> passes;  // the passes that ran, in order, with GPU time
  double wall_ms = 0.0;        // submit to fence, plus readback conversion
  uint64_t transient_bytes = 0;
};

// The graph one request would run, for reporting.
struct GraphReport {
  struct Pass {
    std::string name;
    bool culled;
    std::string why;
  };
  std::vector<Pass> passes;
  std::vector<std::string> resources;
};

// The Vulkan renderer: owns the device, pipelines and per-frame resources. Not thread-safe;
// the server gives it one render thread.
class Renderer {
 public:
  explicit Renderer(const vk::ContextOptions& options);
  ~Renderer();

  const vk::Context& context() const { return *ctx_; }
  std::unique_ptr<GpuScene> upload(const scene::Scene& scene);
  RenderResult render(const GpuScene& gpu, const protocol::RenderParams& params);

 private:
  class ImagePool;
  void build_graph(FrameGraph& g, passes::FrameSetup& f, const protocol::RenderParams& params) const;

  std::unique_ptr<vk::Context> ctx_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  passes::SharedLayouts layouts_;
  VkSampler point_sampler_ = VK_NULL_HANDLE, linear_sampler_ = VK_NULL_HANDLE;
  vk::Image white_;
  vk::Buffer frame_ubo_, lights_;
  VkDescriptorPool frame_pool_ = VK_NULL_HANDLE;
  VkDescriptorSet frame_set_ = VK_NULL_HANDLE;
  VkQueryPool queries_ = VK_NULL_HANDLE;
  static constexpr uint32_t kMaxQueries = 64;
  static constexpr uint32_t kMaxLights = 256;
  std::unique_ptr<ImagePool> images_;
  std::unique_ptr<passes::DescriptorArena> arena_;
  std::unique_ptr<passes::GBufferPass> gbuffer_;
  std::unique_ptr<passes::LightingPass> lighting_;
  std::unique_ptr<passes::CombinePass> combine_;
  std::unique_ptr<passes::ForwardBlendPass> forward_;
  std::unique_ptr<passes::TonemapPass> tonemap_;
};

// The lights a frame uses: the scene's KHR_lights_punctual, or a neutral studio rig when it has none.
std::vector<scene::Light> frame_lights(const scene::Scene& scene);

}  // namespace showroom
