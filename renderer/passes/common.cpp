// Shared by the passes: the per-frame descriptor arena, scene passes and fullscreen passes.
#include "passes/passes.h"
#include "vk/pipeline.h"
#include "vk/spirv_reflect.h"

namespace showroom::passes {

DescriptorArena::DescriptorArena(VkDevice device) : device_(device) { pools_.push_back(make_pool()); }

vk::UniqueDescriptorPool DescriptorArena::make_pool() {
  VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 256},
                                  {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 16},
                                  {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 16},
                                  {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 64}};
  VkDescriptorPoolCreateInfo ci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  ci.maxSets = kSetsPerPool;
  ci.poolSizeCount = 4;
  ci.pPoolSizes = sizes;
  VkDescriptorPool pool;
  VK_CHECK(vkCreateDescriptorPool(device_, &ci, nullptr, &pool));
  return vk::UniqueDescriptorPool(device_, pool);
}

VkDescriptorSet DescriptorArena::allocate(VkDescriptorSetLayout layout) {
  // A pool holds kSetsPerPool sets: counted here, since some drivers (lavapipe) allocate past
  // maxSets rather than answer VK_ERROR_OUT_OF_POOL_MEMORY.
  if (sets_in_current_ == kSetsPerPool) {
    if (++current_ == pools_.size()) pools_.push_back(make_pool());
    sets_in_current_ = 0;
  }
  for (;;) {
    VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    ai.descriptorPool = pools_[current_];
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &layout;
    VkDescriptorSet s;
    VkResult r = vkAllocateDescriptorSets(device_, &ai, &s);
    if (r == VK_SUCCESS) {
      ++sets_in_current_;
      return s;
    }
    if (r != VK_ERROR_OUT_OF_POOL_MEMORY && r != VK_ERROR_FRAGMENTED_POOL) VK_CHECK(r);
    if (++current_ == pools_.size()) pools_.push_back(make_pool());  // this one is full: the next
    sets_in_current_ = 0;
  }
}

void DescriptorArena::reset() {
  for (auto& p : pools_) vkResetDescriptorPool(device_, p, 0);
  current_ = 0;
  sets_in_current_ = 0;
}

void draw_scene(VkCommandBuffer cmd, VkPipeline pipeline, VkPipelineLayout layout, const FrameSetup& f,
                const std::vector<uint32_t>& draws, VkDescriptorSet view) {
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline);
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, layout, 0, 1, &view, 0, nullptr);
  VkBuffer vb = f.gpu->vertex_buffer();
  VkDeviceSize off = 0;
  vkCmdBindVertexBuffers(cmd, 0, 1, &vb, &off);
  vkCmdBindIndexBuffer(cmd, f.gpu->index_buffer(), 0, VK_INDEX_TYPE_UINT32);
  const auto& scene = f.gpu->scene();
  uint32_t bound = UINT32_MAX;
  for (uint32_t i : draws) {
    const scene::Draw& d = scene.draws[i];
    uint32_t material = f.draw_material[i];
    if (material != bound) {
      VkDescriptorSet ms = f.gpu->material_set(material);
      vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, layout, 1, 1, &ms, 0, nullptr);
      bound = material;
    }
    vkCmdSetCullMode(cmd, scene.materials[material].double_sided ? VK_CULL_MODE_NONE : VK_CULL_MODE_BACK_BIT);
    uint32_t push[2] = {d.node | (d.reflector ? SR_DRAW_REFLECTOR_BIT : 0u), material};
    vkCmdPushConstants(cmd, layout, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(push), push);
    vkCmdDrawIndexed(cmd, d.index_count, 1, d.first_index, 0, 0);
  }
}

ScenePass::ScenePass(VkDevice device, const SharedLayouts& shared, vk::GraphicsPipelineDesc d)
    : device_(device), layout_(d.layout ? d.layout : shared.scene_pipeline) {
  d.vertex_shader = "gbuffer.vert";
  d.layout = layout_;
  d.depth_format = kDepthFormat;
  d.scene_vertices = true;
  d.depth_test = true;
  d.dynamic_cull = true;
  pipeline_ = vk::GraphicsPipeline(device, shared.pipeline_cache, std::move(d));
}

FullscreenPass::FullscreenPass(VkDevice device, const SharedLayouts& shared, const char* fragment_shader,
                               uint32_t sampled_inputs, std::vector<VkFormat> outputs, Filter filter, VkFormat depth,
                               uint32_t linear_inputs, Pixels pixels, vk::SpecConstants spec)
    : device_(device), input_count_(sampled_inputs), filter_(filter), linear_inputs_(linear_inputs), pixels_(pixels) {
  // The inputs are declared here once; the shader must bind exactly them (set 1).
  vk::check_bindings(fragment_shader, 1, std::vector<VkDescriptorType>(sampled_inputs, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER));
  inputs_layout_ = vk::UniqueSetLayout(device, vk::create_sampler_set_layout(device, sampled_inputs));
  layout_ = vk::UniquePipelineLayout(device, vk::create_pipeline_layout(device, {shared.frame, inputs_layout_}));
  vk::GraphicsPipelineDesc d;
  d.fragment_shader = fragment_shader;
  d.layout = layout_;
  d.color_formats = std::move(outputs);
  if (depth != VK_FORMAT_UNDEFINED) d.depth_format = depth, d.depth_test = d.depth_write = true;
  if (pixels != Pixels::all) {
    if (depth != VK_FORMAT_UNDEFINED) throw std::logic_error("a fullscreen pass both writes depth and tests the G-buffer's");
    // The triangle is at depth 0, the reversed-Z far plane where nothing was drawn.
    d.depth_format = kDepthFormat;
    d.depth_test = true;
    d.depth_compare = pixels == Pixels::geometry ? VK_COMPARE_OP_LESS : VK_COMPARE_OP_EQUAL;
  }
  d.fragment_spec = std::move(spec);
  d.fragment_spec.push_back({SR_PIXELS_CONSTANT_ID, uint32_t(pixels)});
  pipeline_ = vk::GraphicsPipeline(device, shared.pipeline_cache, std::move(d));
}

void FullscreenPass::record(VkCommandBuffer cmd, const PassResources& res, const FrameSetup& f,
                            const std::vector<ResourceId>& inputs) const {
  std::vector<VkImageView> views;
  for (ResourceId id : inputs) views.push_back(res.view(id));
  record_views(cmd, f, views);
}

void FullscreenPass::record_views(VkCommandBuffer cmd, const FrameSetup& f, const std::vector<VkImageView>& views) const {
  if (views.size() != input_count_) throw std::logic_error("a fullscreen pass was recorded with the wrong number of inputs");
  VkDescriptorSet set = f.arena->allocate(inputs_layout_);
  std::vector<VkDescriptorImageInfo> infos(input_count_);
  std::vector<VkWriteDescriptorSet> writes(input_count_);
  for (uint32_t i = 0; i < input_count_; ++i) {
    infos[i].sampler = filter_ == Filter::linear || (linear_inputs_ >> i & 1u) ? f.linear_sampler : f.point_sampler;
    infos[i].imageView = views[i];
    infos[i].imageLayout = i == 0 && pixels_ != Pixels::all ? VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL : VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
    writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[i].dstSet = set;
    writes[i].dstBinding = i;
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
    writes[i].pImageInfo = &infos[i];
  }
  vkUpdateDescriptorSets(device_, input_count_, writes.data(), 0, nullptr);
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline_.get());
  VkDescriptorSet sets[2] = {f.frame_set, set};
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, layout_, 0, 2, sets, 0, nullptr);
  vkCmdDraw(cmd, 3, 1, 0, 0);
}

}  // namespace showroom::passes
