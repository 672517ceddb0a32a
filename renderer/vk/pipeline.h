#pragma once
#include <vector>
#include <vulkan/vulkan.h>

namespace showroom::vk {

enum class Blend { none, premultiplied_over };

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
};

VkShaderModule create_shader_module(VkDevice device, const char* name);
VkPipeline create_graphics_pipeline(VkDevice device, const GraphicsPipelineDesc& desc);
VkDescriptorSetLayout create_set_layout(VkDevice device, const std::vector<VkDescriptorSetLayoutBinding>& bindings);
// A set of `count` combined image samplers at bindings 0..count-1, for the fragment shader.
VkDescriptorSetLayout create_sampler_set_layout(VkDevice device, uint32_t count);
VkPipelineLayout create_pipeline_layout(VkDevice device, const std::vector<VkDescriptorSetLayout>& sets,
                                        uint32_t push_constant_bytes = 0);

}  // namespace showroom::vk
