// ComputePass: a compute shader with declared bindings, push constants and cached variants.
#include "passes/passes.h"
#include "vk/pipeline.h"
#include "vk/spirv_reflect.h"

namespace showroom::passes {

ComputePass::ComputePass(VkDevice device, const SharedLayouts& shared, const char* shader, std::vector<VkDescriptorType> bindings,
                         uint32_t push_bytes)
    : device_(device), cache_(shared.pipeline_cache), shader_(shader), bindings_(std::move(bindings)), push_bytes_(push_bytes) {
  vk::check_bindings(shader, 1, bindings_);
  std::vector<VkDescriptorSetLayoutBinding> b;
  for (uint32_t i = 0; i < bindings_.size(); ++i) b.push_back({i, bindings_[i], 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr});
  set_layout_ = vk::UniqueSetLayout(device, vk::create_set_layout(device, b));
  layout_ = vk::UniquePipelineLayout(
      device, vk::create_pipeline_layout(device, {shared.frame, set_layout_}, push_bytes, VK_SHADER_STAGE_COMPUTE_BIT));
}

VkPipeline ComputePass::pipeline(const vk::SpecConstants& spec) const {
  auto it = pipelines_.find(spec);
  if (it != pipelines_.end()) return it->second;
  return pipelines_[spec] = vk::UniquePipeline(device_, vk::create_compute_pipeline(device_, cache_, shader_, layout_, spec));
}

void write_bindings(VkDevice device, VkDescriptorSet set, const std::vector<VkDescriptorType>& types,
                    const std::vector<Binding>& binds) {
  std::vector<VkDescriptorImageInfo> images(binds.size());
  std::vector<VkDescriptorBufferInfo> buffers(binds.size());
  std::vector<VkWriteDescriptorSet> writes(binds.size());
  for (uint32_t i = 0; i < binds.size(); ++i) {
    writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[i].dstSet = set;
    writes[i].dstBinding = i;
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = types[i];
    if (types[i] == VK_DESCRIPTOR_TYPE_STORAGE_BUFFER || types[i] == VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER) {
      buffers[i] = {binds[i].buffer, 0, VK_WHOLE_SIZE};
      writes[i].pBufferInfo = &buffers[i];
    } else {
      bool storage = types[i] == VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
      images[i] = {binds[i].sampler, binds[i].view, storage ? VK_IMAGE_LAYOUT_GENERAL : VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
      writes[i].pImageInfo = &images[i];
    }
  }
  vkUpdateDescriptorSets(device, uint32_t(writes.size()), writes.data(), 0, nullptr);
}

void ComputePass::dispatch(VkCommandBuffer cmd, const FrameSetup& f, const std::vector<Binding>& binds, const void* push,
                           uint32_t gx, uint32_t gy, uint32_t gz, const vk::SpecConstants& spec) const {
  if (binds.size() != bindings_.size()) throw std::logic_error(std::string(shader_) + ": dispatched with the wrong number of bindings");
  VkDescriptorSet set = f.arena->allocate(set_layout_);
  write_bindings(device_, set, bindings_, binds);
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline(spec));
  VkDescriptorSet sets[2] = {f.frame_set, set};
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, layout_, 0, 2, sets, 0, nullptr);
  if (push_bytes_) vkCmdPushConstants(cmd, layout_, VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes_, push);
  vkCmdDispatch(cmd, gx, gy, gz);
}

}  // namespace showroom::passes
