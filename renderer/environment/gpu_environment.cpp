#include "environment/gpu_environment.h"

#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>

#include "environment/dfg.h"

namespace showroom::environment {

namespace {
constexpr VkDescriptorType kSampled = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
constexpr VkDescriptorType kStorage = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;

struct PrefilterPush {
  float params[4];  // roughness, source face size, source mips, output face size
  int32_t count[4];
};

// An image filled from host floats, left in SHADER_READ_ONLY_OPTIMAL.
void upload(const vk::Context& ctx, VkCommandBuffer cmd, const vk::Image& img, const vk::Buffer& staging) {
  vk::image_barrier(cmd, img.handle(), VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                    VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE, VK_PIPELINE_STAGE_2_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
  VkBufferImageCopy c{};
  c.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  c.imageExtent = {img.width(), img.height(), 1};
  vkCmdCopyBufferToImage(cmd, staging.handle(), img.handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &c);
  vk::image_barrier(cmd, img.handle(), VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                    VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_PIPELINE_STAGE_2_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                    VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
  (void)ctx;
}

// Compute writes of some mips (GENERAL) made readable by later compute and fragment shaders.
void written_to_read(VkCommandBuffer cmd, const vk::Image& img, uint32_t mip, uint32_t count) {
  vk::image_barrier(cmd, img.handle(), VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                    VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                    VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT, mip, count);
}
void to_general(VkCommandBuffer cmd, const vk::Image& img) {
  vk::image_barrier(cmd, img.handle(), VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL,
                    VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                    VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
}

uint32_t groups(uint32_t n) { return (n + 7) / 8; }
}  // namespace

vk::ImageDesc cube_desc(uint32_t size, uint32_t mips) {
  vk::ImageDesc d;
  d.width = d.height = size;
  d.mip_levels = mips;
  d.format = kEnvironmentFormat;
  d.usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT;
  d.layers = 6;
  d.cube = true;
  return d;
}

EnvironmentBaker::EnvironmentBaker(const vk::Context& ctx, VkCommandPool pool, const passes::SharedLayouts& layouts,
                                   VkDescriptorSet frame_set, VkSampler linear)
    : ctx_(ctx),
      pool_(pool),
      frame_set_(frame_set),
      linear_(linear),
      arena_(ctx.device()),
      to_cube_(ctx.device(), layouts, "env_cube_from_equirect.comp", {kSampled, kStorage}, 16),
      mips_(ctx.device(), layouts, "env_cube_mips.comp", {kSampled, kStorage}),
      prefilter_(ctx.device(), layouts, "env_prefilter.comp", {kSampled, kStorage}, sizeof(PrefilterPush)) {
  // The DFG table, integrated at build time.
  const size_t table_bytes = sizeof kBakedDfgTable;
  vk::ImageDesc d;
  d.width = d.height = kDfgSize;
  d.format = VK_FORMAT_R32G32B32A32_SFLOAT;
  d.usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  dfg_ = vk::Image(ctx, d);
  vk::Buffer staging(ctx, table_bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true);
  std::memcpy(staging.mapped(), kBakedDfgTable, table_bytes);
  vk::ImageDesc cd = cube_desc(1, 1);
  cd.usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  black_cube_ = vk::Image(ctx, cd);
  vk::submit_and_wait(ctx, pool, [&](VkCommandBuffer cmd) {
    upload(ctx, cmd, dfg_, staging);
    vk::image_barrier(cmd, black_cube_.handle(), VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED,
                      VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE,
                      VK_PIPELINE_STAGE_2_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    VkClearColorValue black{};
    VkImageSubresourceRange all{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 6};
    vkCmdClearColorImage(cmd, black_cube_.handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &black, 1, &all);
    vk::image_barrier(cmd, black_cube_.handle(), VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                      VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_PIPELINE_STAGE_2_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                      VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
  });
}

std::unique_ptr<GpuEnvironment> EnvironmentBaker::bake(const EnvironmentImage& image) {
  auto t0 = std::chrono::steady_clock::now();
  auto env = std::make_unique<GpuEnvironment>();
  static std::atomic<uint64_t> next_uid{1};
  env->uid_ = next_uid++;
  env->width_ = image.width;
  env->height_ = image.height;
  env->lighting_ = compute_lighting(image);
  env->image_ = std::make_shared<const EnvironmentImage>(image.width > kTracedWidth ? downsampled(image, kTracedWidth) : image);

  vk::ImageDesc sd;
  sd.width = image.width;
  sd.height = image.height;
  sd.format = kEnvironmentFormat;
  sd.usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  env->source_ = vk::Image(ctx_, sd);
  size_t texels = size_t(image.width) * image.height;
  vk::Buffer staging(ctx_, texels * 16, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true);
  float* dst = static_cast<float*>(staging.mapped());
  for (size_t i = 0; i < texels; ++i)
    dst[i * 4] = image.rgb[i * 3], dst[i * 4 + 1] = image.rgb[i * 3 + 1], dst[i * 4 + 2] = image.rgb[i * 3 + 2], dst[i * 4 + 3] = 1.0f;

  // The source cube: about as many texels per radian as the image has at its equator.
  uint32_t face = std::clamp(std::bit_floor(std::max(1u, image.width / 4)), 32u, 512u);
  uint32_t face_mips = uint32_t(std::bit_width(face));
  vk::Image cube(ctx_, cube_desc(face, face_mips));
  uint32_t spec_size = std::min(face, kSpecularSize);
  uint32_t spec_mips = std::min(kSpecularMips, uint32_t(std::bit_width(spec_size)));
  env->specular_ = vk::Image(ctx_, cube_desc(spec_size, spec_mips));
  for (int i = 0; i < 3; ++i) env->maps_[i] = vk::Image(ctx_, cube_desc(std::min(face, kMapSize[i]), 1));

  passes::FrameSetup f;
  f.frame_set = frame_set_;
  f.arena = &arena_;
  arena_.reset();
  vk::submit_and_wait(ctx_, pool_, [&](VkCommandBuffer cmd) {
    upload(ctx_, cmd, env->source_, staging);
    to_general(cmd, cube);
    int32_t size_push[4] = {int32_t(face), 0, 0, 0};
    to_cube_.dispatch(cmd, f,
                      {passes::Binding::sampled(env->source_.view(), linear_),
                       passes::Binding::storage(cube.view({0, 1, 0, 6}, VK_IMAGE_VIEW_TYPE_2D_ARRAY))},
                      size_push, groups(face), groups(face), 6);
    written_to_read(cmd, cube, 0, 1);
    for (uint32_t m = 1; m < face_mips; ++m) {
      uint32_t n = std::max(1u, face >> m);
      mips_.dispatch(cmd, f,
                     {passes::Binding::sampled(cube.view({m - 1, 1, 0, 6}, VK_IMAGE_VIEW_TYPE_2D_ARRAY), linear_),
                      passes::Binding::storage(cube.view({m, 1, 0, 6}, VK_IMAGE_VIEW_TYPE_2D_ARRAY))},
                     nullptr, groups(n), groups(n), 6);
      written_to_read(cmd, cube, m, 1);
    }
    auto prefilter = [&](const vk::Image& out, uint32_t mip, float roughness) {
      uint32_t n = out.width(mip);
      PrefilterPush push{{roughness, float(face), float(face_mips), float(n)},
                         {roughness > 0.0f ? int32_t(kPrefilterSamples) : 1, 0, 0, 0}};
      prefilter_.dispatch(cmd, f,
                          {passes::Binding::sampled(cube.view(), linear_),
                           passes::Binding::storage(out.view({mip, 1, 0, 6}, VK_IMAGE_VIEW_TYPE_2D_ARRAY))},
                          &push, groups(n), groups(n), 6);
    };
    to_general(cmd, env->specular_);
    for (uint32_t m = 0; m < spec_mips; ++m) prefilter(env->specular_, m, spec_mips > 1 ? float(m) / float(spec_mips - 1) : 0.0f);
    written_to_read(cmd, env->specular_, 0, spec_mips);
    for (int i = 0; i < 3; ++i) {
      to_general(cmd, env->maps_[i]);
      prefilter(env->maps_[i], 0, kMapRoughness[i]);
      written_to_read(cmd, env->maps_[i], 0, 1);
    }
  });
  arena_.reset();

  gpu::EnvironmentLight light{};
  for (int k = 0; k < 9; ++k) light.sh[k] = glm::vec4(env->lighting_.sh[k], 0.0f);
  // The hemisphere rung's sky and ground: irradiance / pi on an upward and a downward face, as the
  // lighting's fallback has them (studio.cpp), not the hemispheres' mean radiance.
  light.sky = glm::vec4(glm::max(sh_irradiance(env->lighting_.sh, glm::vec3(0.0f, 1.0f, 0.0f)), glm::vec3(0.0f)), 0.0f);
  light.ground = glm::vec4(glm::max(sh_irradiance(env->lighting_.sh, glm::vec3(0.0f, -1.0f, 0.0f)), glm::vec3(0.0f)), 0.0f);
  light.maps = glm::vec4(float(spec_mips), kMapRoughness[0], kMapRoughness[1], kMapRoughness[2]);
  env->light_buffer_ = vk::Buffer(ctx_, sizeof(light), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true);
  std::memcpy(env->light_buffer_.mapped(), &light, sizeof(light));
  env->prefilter_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return env;
}

}  // namespace showroom::environment
