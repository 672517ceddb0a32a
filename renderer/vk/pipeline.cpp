#include "vk/pipeline.h"

#include <cstddef>
#include <stdexcept>
#include <string>

#include "scene/scene.h"
#include "shader_registry.h"
#include "vk/check.h"
#include "vk/unique.h"

namespace showroom::vk {

VkShaderModule create_shader_module(VkDevice device, const char* name) {
  const shaders::Spirv* s = shaders::find(name);
  if (!s) throw std::logic_error(std::string("shader not compiled in: ") + name);
  VkShaderModuleCreateInfo ci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  ci.codeSize = s->word_count * 4;
  ci.pCode = s->words;
  VkShaderModule m;
  VK_CHECK(vkCreateShaderModule(device, &ci, nullptr, &m));
  return m;
}

namespace {
// The VkSpecializationInfo of `spec`, pointing into `data` and `entries`.
VkSpecializationInfo specialization(const SpecConstants& spec, std::vector<VkSpecializationMapEntry>& entries,
                                    std::vector<uint32_t>& data) {
  entries.clear();
  data.clear();
  for (auto& [id, value] : spec) {
    entries.push_back({id, uint32_t(data.size() * 4), 4});
    data.push_back(value);
  }
  VkSpecializationInfo info{};
  info.mapEntryCount = uint32_t(entries.size());
  info.pMapEntries = entries.data();
  info.dataSize = data.size() * 4;
  info.pData = data.data();
  return info;
}
}  // namespace

VkPipeline create_compute_pipeline(VkDevice device, VkPipelineCache cache, const char* shader, VkPipelineLayout layout,
                                   const SpecConstants& spec) {
  UniqueShaderModule m(device, create_shader_module(device, shader));
  std::vector<VkSpecializationMapEntry> entries;
  std::vector<uint32_t> data;
  VkSpecializationInfo si = specialization(spec, entries, data);
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  ci.stage.module = m;
  ci.stage.pName = "main";
  ci.stage.pSpecializationInfo = spec.empty() ? nullptr : &si;
  ci.layout = layout;
  VkPipeline p;
  VK_CHECK(vkCreateComputePipelines(device, cache, 1, &ci, nullptr, &p));
  return p;
}

VkPipeline create_graphics_pipeline(VkDevice device, VkPipelineCache cache, const GraphicsPipelineDesc& d) {
  UniqueShaderModule vs(device, create_shader_module(device, d.vertex_shader));
  UniqueShaderModule fs(device, create_shader_module(device, d.fragment_shader));
  VkPipelineShaderStageCreateInfo stages[2]{{VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO},
                                            {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO}};
  stages[0].stage = VK_SHADER_STAGE_VERTEX_BIT;
  stages[0].module = vs;
  stages[0].pName = "main";
  stages[1].stage = VK_SHADER_STAGE_FRAGMENT_BIT;
  stages[1].module = fs;
  stages[1].pName = "main";
  std::vector<VkSpecializationMapEntry> entries;
  std::vector<uint32_t> data;
  VkSpecializationInfo si = specialization(d.fragment_spec, entries, data);
  if (!d.fragment_spec.empty()) stages[1].pSpecializationInfo = &si;

  using scene::Vertex;
  VkVertexInputBindingDescription binding{0, sizeof(Vertex), VK_VERTEX_INPUT_RATE_VERTEX};
  VkVertexInputAttributeDescription attrs[] = {
      {0, 0, VK_FORMAT_R32G32B32_SFLOAT, offsetof(Vertex, position)},
      {1, 0, VK_FORMAT_R32G32B32_SFLOAT, offsetof(Vertex, normal)},
      {2, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(Vertex, tangent)},
      {3, 0, VK_FORMAT_R32G32_SFLOAT, offsetof(Vertex, uv0)},
      {4, 0, VK_FORMAT_R32G32_SFLOAT, offsetof(Vertex, uv1)},
      {5, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(Vertex, color)},
  };
  VkPipelineVertexInputStateCreateInfo vi{VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
  if (d.scene_vertices) {
    vi.vertexBindingDescriptionCount = 1;
    vi.pVertexBindingDescriptions = &binding;
    vi.vertexAttributeDescriptionCount = 6;
    vi.pVertexAttributeDescriptions = attrs;
  }
  VkPipelineInputAssemblyStateCreateInfo ia{VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
  ia.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
  VkPipelineViewportStateCreateInfo vp{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
  vp.viewportCount = 1;
  vp.scissorCount = 1;
  VkPipelineRasterizationStateCreateInfo rs{VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
  rs.polygonMode = VK_POLYGON_MODE_FILL;
  rs.cullMode = VK_CULL_MODE_NONE;
  rs.frontFace = d.front_face;
  rs.lineWidth = 1.0f;
  VkPipelineMultisampleStateCreateInfo ms{VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
  ms.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
  VkPipelineDepthStencilStateCreateInfo ds{VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
  ds.depthTestEnable = d.depth_test;
  ds.depthWriteEnable = d.depth_write;
  ds.depthCompareOp = d.depth_compare;
  std::vector<VkPipelineColorBlendAttachmentState> blends(d.color_formats.size());
  for (auto& b : blends) {
    b.colorWriteMask = VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT | VK_COLOR_COMPONENT_B_BIT |
                       (d.write_alpha ? VK_COLOR_COMPONENT_A_BIT : 0);
    // Colour source and destination factors, then alpha's.
    auto factors = [&b](VkBlendFactor sc, VkBlendFactor dc, VkBlendFactor sa, VkBlendFactor da) {
      b.blendEnable = VK_TRUE;
      b.srcColorBlendFactor = sc, b.dstColorBlendFactor = dc, b.colorBlendOp = VK_BLEND_OP_ADD;
      b.srcAlphaBlendFactor = sa, b.dstAlphaBlendFactor = da, b.alphaBlendOp = VK_BLEND_OP_ADD;
    };
    constexpr VkBlendFactor one = VK_BLEND_FACTOR_ONE, zero = VK_BLEND_FACTOR_ZERO, one_minus_a = VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA;
    if (d.blend == Blend::premultiplied_over) factors(one, one_minus_a, one, one_minus_a);
    else if (d.blend == Blend::add) factors(one, one, one, one_minus_a);
    else if (d.blend == Blend::multiply) factors(zero, VK_BLEND_FACTOR_SRC_COLOR, zero, one);
  }
  VkPipelineColorBlendStateCreateInfo cb{VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
  cb.attachmentCount = uint32_t(blends.size());
  cb.pAttachments = blends.data();
  std::vector<VkDynamicState> dyn{VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR};
  if (d.dynamic_cull) dyn.push_back(VK_DYNAMIC_STATE_CULL_MODE);
  VkPipelineDynamicStateCreateInfo dy{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};
  dy.dynamicStateCount = uint32_t(dyn.size());
  dy.pDynamicStates = dyn.data();
  VkPipelineRenderingCreateInfo rendering{VK_STRUCTURE_TYPE_PIPELINE_RENDERING_CREATE_INFO};
  rendering.colorAttachmentCount = uint32_t(d.color_formats.size());
  rendering.pColorAttachmentFormats = d.color_formats.data();
  rendering.depthAttachmentFormat = d.depth_format;

  VkGraphicsPipelineCreateInfo ci{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
  ci.pNext = &rendering;
  ci.stageCount = 2;
  ci.pStages = stages;
  ci.pVertexInputState = &vi;
  ci.pInputAssemblyState = &ia;
  ci.pViewportState = &vp;
  ci.pRasterizationState = &rs;
  ci.pMultisampleState = &ms;
  ci.pDepthStencilState = &ds;
  ci.pColorBlendState = &cb;
  ci.pDynamicState = &dy;
  ci.layout = d.layout;
  VkPipeline p;
  VK_CHECK(vkCreateGraphicsPipelines(device, cache, 1, &ci, nullptr, &p));
  return p;
}

VkDescriptorSetLayout create_set_layout(VkDevice device, const std::vector<VkDescriptorSetLayoutBinding>& bindings) {
  VkDescriptorSetLayoutCreateInfo ci{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  ci.bindingCount = uint32_t(bindings.size());
  ci.pBindings = bindings.data();
  VkDescriptorSetLayout l;
  VK_CHECK(vkCreateDescriptorSetLayout(device, &ci, nullptr, &l));
  return l;
}

VkDescriptorSetLayout create_sampler_set_layout(VkDevice device, uint32_t count) {
  std::vector<VkDescriptorSetLayoutBinding> b(count);
  for (uint32_t i = 0; i < count; ++i)
    b[i] = {i, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_FRAGMENT_BIT, nullptr};
  return create_set_layout(device, b);
}

VkPipelineLayout create_pipeline_layout(VkDevice device, const std::vector<VkDescriptorSetLayout>& sets,
                                        uint32_t push_constant_bytes, VkShaderStageFlags push_stages) {
  VkPushConstantRange range{push_stages, 0, push_constant_bytes};
  VkPipelineLayoutCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  ci.setLayoutCount = uint32_t(sets.size());
  ci.pSetLayouts = sets.data();
  ci.pushConstantRangeCount = push_constant_bytes ? 1 : 0;
  ci.pPushConstantRanges = &range;
  VkPipelineLayout l;
  VK_CHECK(vkCreatePipelineLayout(device, &ci, nullptr, &l));
  return l;
}

}  // namespace showroom::vk
