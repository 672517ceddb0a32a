#pragma once
#include <memory>
#include <mutex>
#include <cstdint>
#include <utility>
#include <vector>
#include <vulkan/vulkan.h>

#include "vk/unique.h"

namespace showroom::vk {

// premultiplied_over: src + dst (1 - src alpha); multiply: dst * src colour, dst alpha kept;
// add: src + dst colour (light added), alpha as premultiplied_over.
enum class Blend { none, premultiplied_over, multiply, add };

// Specialization constants by constant_id, each a 32-bit value (int, uint, float or bool bits).
using SpecConstants = std::vector<std::pair<uint32_t, uint32_t>>;

struct GraphicsPipelineDesc {
  const char* vertex_shader = "fullscreen.vert";
  const char* fragment_shader = nullptr;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  std::vector<VkFormat> color_formats;
  VkFormat depth_format = VK_FORMAT_UNDEFINED;
  bool scene_vertices = false;  // scene::Vertex input; else a vertex-less fullscreen triangle
  bool depth_test = false;
  bool depth_write = false;
  VkCompareOp depth_compare = VK_COMPARE_OP_GREATER_OR_EQUAL;  // reversed-Z
  Blend blend = Blend::none;
  bool dynamic_cull = false;  // cull mode set per draw (double-sided materials)
  SpecConstants fragment_spec;  // the fragment shader's variant
  // Clockwise where the view is a reflection (a cube map face's, whose texel axes are
  // left-handed), so the scene's triangles keep their facing.
  VkFrontFace front_face = VK_FRONT_FACE_COUNTER_CLOCKWISE;
  // false: the colour attachments' alpha is kept as it is (the floor reflection's mirrored render
  // keeps its sigma under the glass blended over it).
  bool write_alpha = true;
};

VkShaderModule create_shader_module(VkDevice device, const char* name);
// Through `cache` (Context::pipeline_cache()), which a later process may load from a file.
VkPipeline create_compute_pipeline(VkDevice device, VkPipelineCache cache, const char* shader, VkPipelineLayout layout,
                                   const SpecConstants& spec = {});
VkPipeline create_graphics_pipeline(VkDevice device, VkPipelineCache cache, const GraphicsPipelineDesc& desc);

// A graphics pipeline compiled on first use: a process (a test, a daemon that only ever serves
// draft frames) pays only for the passes its frames run. get() may be called from any thread (a
// worker may compile it ahead of the render thread, which then waits for it: LightingPass).
class GraphicsPipeline {
 public:
  GraphicsPipeline() = default;
  GraphicsPipeline(VkDevice device, VkPipelineCache cache, GraphicsPipelineDesc desc)
      : device_(device), cache_(cache), desc_(std::move(desc)) {}
  VkPipeline get() const {
    std::lock_guard<std::mutex> hold(*lock_);
    if (!pipeline_) pipeline_ = UniquePipeline(device_, create_graphics_pipeline(device_, cache_, desc_));
    return pipeline_;
  }
  bool compiled() const {
    std::lock_guard<std::mutex> hold(*lock_);
    return bool(pipeline_);
  }

 private:
  VkDevice device_ = VK_NULL_HANDLE;
  VkPipelineCache cache_ = VK_NULL_HANDLE;
  GraphicsPipelineDesc desc_;
  mutable UniquePipeline pipeline_;
  std::unique_ptr<std::mutex> lock_ = std::make_unique<std::mutex>();  // movable
};
VkDescriptorSetLayout create_set_layout(VkDevice device, const std::vector<VkDescriptorSetLayoutBinding>& bindings);
// A set of `count` combined image samplers at bindings 0..count-1, for the fragment shader.
VkDescriptorSetLayout create_sampler_set_layout(VkDevice device, uint32_t count);
VkPipelineLayout create_pipeline_layout(VkDevice device, const std::vector<VkDescriptorSetLayout>& sets,
                                        uint32_t push_constant_bytes = 0,
                                        VkShaderStageFlags push_stages = VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT);

}  // namespace showroom::vk
