#include "device_resources.h"

#include <cstring>

#include "scene/scene.h"
#include "shared_structs.h"
#include "vk/pipeline.h"

namespace showroom {

namespace {
VkSampler make_sampler(VkDevice dev, VkFilter filter, VkSamplerAddressMode address) {
  VkSamplerCreateInfo sci{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
  sci.magFilter = sci.minFilter = filter;
  sci.mipmapMode = filter == VK_FILTER_LINEAR ? VK_SAMPLER_MIPMAP_MODE_LINEAR : VK_SAMPLER_MIPMAP_MODE_NEAREST;
  sci.addressModeU = sci.addressModeV = sci.addressModeW = address;
  sci.maxLod = filter == VK_FILTER_LINEAR ? VK_LOD_CLAMP_NONE : 0.0f;
  VkSampler s;
  VK_CHECK(vkCreateSampler(dev, &sci, nullptr, &s));
  return s;
}
}  // namespace

namespace {
// A view's set 0: its constants (binding 0) and the frame's lights (binding 1).
void write_view_set(VkDevice dev, VkDescriptorSet set, const vk::Buffer& constants, const vk::Buffer& lights) {
  passes::write_bindings(dev, set, {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                         {passes::Binding::of(constants.handle()), passes::Binding::of(lights.handle())});
}
}  // namespace

DeviceResources::DeviceResources(const vk::ContextOptions& options) : ctx_(std::make_unique<vk::Context>(options)) {
  VkDevice dev = ctx_->device();
  VkCommandPoolCreateInfo pci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pci.queueFamilyIndex = ctx_->queue_family();
  VkCommandPool pool;
  VK_CHECK(vkCreateCommandPool(dev, &pci, nullptr, &pool));
  pool_ = vk::UniqueCommandPool(dev, pool);

  const VkShaderStageFlags stages = VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT | VK_SHADER_STAGE_COMPUTE_BIT;
  frame_layout_ = vk::UniqueSetLayout(dev, vk::create_set_layout(dev, {{0, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, stages, nullptr},
                                                                       {1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, stages, nullptr}}));
  std::vector<VkDescriptorSetLayoutBinding> mb{{0, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, stages, nullptr}};
  for (uint32_t i = 1; i <= uint32_t(scene::slot_count); ++i) mb.push_back({i, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_FRAGMENT_BIT, nullptr});
  material_layout_ = vk::UniqueSetLayout(dev, vk::create_set_layout(dev, mb));
  scene_layout_ = vk::UniquePipelineLayout(dev, vk::create_pipeline_layout(dev, {frame_layout_, material_layout_}, 8));
  layouts_ = {frame_layout_, material_layout_, scene_layout_, ctx_->pipeline_cache()};

  point_ = vk::UniqueSampler(dev, make_sampler(dev, VK_FILTER_NEAREST, VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE));
  linear_ = vk::UniqueSampler(dev, make_sampler(dev, VK_FILTER_LINEAR, VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE));
  material_ = vk::UniqueSampler(dev, make_sampler(dev, VK_FILTER_LINEAR, VK_SAMPLER_ADDRESS_MODE_REPEAT));

  // A white texel for empty material slots.
  vk::ImageDesc wd;
  wd.usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  white_ = vk::Image(*ctx_, wd);
  vk::Buffer px(*ctx_, 4, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true);
  std::memset(px.mapped(), 0xFF, 4);
  vk::submit_and_wait(*ctx_, pool_, [&](VkCommandBuffer cmd) {
    vk::image_barrier(cmd, white_.handle(), VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED,
                      VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE,
                      VK_PIPELINE_STAGE_2_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    VkBufferImageCopy c{};
    c.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    c.imageExtent = {1, 1, 1};
    vkCmdCopyBufferToImage(cmd, px.handle(), white_.handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &c);
    vk::image_barrier(cmd, white_.handle(), VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                      VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_PIPELINE_STAGE_2_TRANSFER_BIT,
                      VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT,
                      VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
  });

  // Storage buffers, not uniform ones: see shaders/include/frame.glsl.
  frame_ = vk::Buffer(*ctx_, sizeof(gpu::FrameUniforms), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true);
  lights_ = vk::Buffer(*ctx_, sizeof(gpu::LightData) * kMaxLights, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true);
  VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 2}};
  VkDescriptorPoolCreateInfo dpci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dpci.maxSets = 1;
  dpci.poolSizeCount = 1;
  dpci.pPoolSizes = sizes;
  VkDescriptorPool fp;
  VK_CHECK(vkCreateDescriptorPool(dev, &dpci, nullptr, &fp));
  frame_pool_ = vk::UniqueDescriptorPool(dev, fp);
  VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  ai.descriptorPool = frame_pool_;
  ai.descriptorSetCount = 1;
  ai.pSetLayouts = &layouts_.frame;
  VK_CHECK(vkAllocateDescriptorSets(dev, &ai, &frame_set_));
  write_view_set(dev, frame_set_, frame_, lights_);

  arena_ = std::make_unique<passes::DescriptorArena>(dev);
  graph_pool_ = std::make_unique<GraphPool>(*ctx_);
}

DeviceResources::~DeviceResources() {
  if (ctx_) vkDeviceWaitIdle(ctx_->device());
}

VkDescriptorSet DeviceResources::view_set(const gpu::FrameUniforms& constants) {
  if (views_used_ == views_.size()) {
    VkDevice dev = device();
    constexpr uint32_t kPerPool = 16;
    if (views_.size() % kPerPool == 0) {
      VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 2 * kPerPool};
      VkDescriptorPoolCreateInfo ci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
      ci.maxSets = kPerPool;
      ci.poolSizeCount = 1;
      ci.pPoolSizes = &size;
      VkDescriptorPool pool;
      VK_CHECK(vkCreateDescriptorPool(dev, &ci, nullptr, &pool));
      view_pools_.emplace_back(dev, pool);
    }
    View v{vk::Buffer(*ctx_, sizeof(gpu::FrameUniforms), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true), VK_NULL_HANDLE};
    VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    ai.descriptorPool = view_pools_.back();
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &layouts_.frame;
    VK_CHECK(vkAllocateDescriptorSets(dev, &ai, &v.set));
    write_view_set(dev, v.set, v.constants, lights_);
    views_.push_back(std::move(v));
  }
  View& v = views_[views_used_++];
  std::memcpy(v.constants.mapped(), &constants, sizeof(constants));
  return v.set;
}

passes::FrameSetup DeviceResources::frame_setup() {
  views_used_ = 0;
  passes::FrameSetup f;
  f.views = this;
  f.frame_set = frame_set_;
  f.arena = arena_.get();
  f.point_sampler = point_;
  f.linear_sampler = linear_;
  f.white = &white_;
  f.environment_fallback = frame_.handle();
  f.device = device();
  return f;
}

}  // namespace showroom
