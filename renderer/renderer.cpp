#include "renderer.h"

#include <algorithm>
#include <cstring>
#include <glm/gtc/packing.hpp>

#include "camera.h"
#include "shared_structs.h"
#include "vk/pipeline.h"

namespace showroom {

using Clock = std::chrono::steady_clock;
static double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// Keeps the graph's images between frames of the same size, so a warm request allocates nothing.
class Renderer::ImagePool : public ImageAllocator {
 public:
  explicit ImagePool(const vk::Context& ctx) : ctx_(ctx) {}
  const vk::Image& acquire(const ImageResource& r, uint32_t w, uint32_t h, VkImageUsageFlags usage) override {
    if (w != width_ || h != height_) {
      images_.clear();
      width_ = w;
      height_ = h;
    }
    auto key = std::make_tuple(r.name, r.format, usage);
    auto it = images_.find(key);
    if (it != images_.end()) return it->second;
    vk::ImageDesc d;
    d.width = w;
    d.height = h;
    d.format = r.format;
    d.usage = usage;
    return images_.emplace(key, vk::Image(ctx_, d)).first->second;
  }

 private:
  const vk::Context& ctx_;
  uint32_t width_ = 0, height_ = 0;
  std::map<std::tuple<std::string, VkFormat, VkImageUsageFlags>, vk::Image> images_;
};

std::vector<scene::Light> frame_lights(const scene::Scene& scene) {
  if (!scene.lights.empty()) return scene.lights;
  // A neutral three-point studio rig (key, fill, rim) for scenes that bring no lights.
  auto dir = [](glm::vec3 d) { return glm::normalize(d); };
  scene::Light key, fill, rim;
  key.direction = dir({-0.5f, -0.8f, -0.45f});
  key.color = {1.0f, 0.97f, 0.92f};
  key.intensity = 2.6f;
  fill.direction = dir({0.8f, -0.35f, -0.3f});
  fill.color = {0.85f, 0.9f, 1.0f};
  fill.intensity = 0.7f;
  rim.direction = dir({0.1f, -0.4f, 0.9f});
  rim.color = {1.0f, 1.0f, 1.0f};
  rim.intensity = 1.4f;
  return {key, fill, rim};
}

Renderer::Renderer(const vk::ContextOptions& options) : ctx_(std::make_unique<vk::Context>(options)) {
  VkDevice dev = ctx_->device();
  VkCommandPoolCreateInfo pci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pci.queueFamilyIndex = ctx_->queue_family();
  VK_CHECK(vkCreateCommandPool(dev, &pci, nullptr, &pool_));

  const VkShaderStageFlags vf = VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT;
  layouts_.frame = vk::create_set_layout(dev, {{0, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 1, vf, nullptr},
                                               {1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, vf, nullptr}});
  std::vector<VkDescriptorSetLayoutBinding> mb{{0, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 1, vf, nullptr}};
  for (uint32_t i = 1; i <= 5; ++i) mb.push_back({i, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_FRAGMENT_BIT, nullptr});
  layouts_.material = vk::create_set_layout(dev, mb);
  layouts_.scene_pipeline = vk::create_pipeline_layout(dev, {layouts_.frame, layouts_.material}, 8);

  VkSamplerCreateInfo sci{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
  sci.magFilter = sci.minFilter = VK_FILTER_NEAREST;
  sci.addressModeU = sci.addressModeV = sci.addressModeW = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
  VK_CHECK(vkCreateSampler(dev, &sci, nullptr, &point_sampler_));
  sci.magFilter = sci.minFilter = VK_FILTER_LINEAR;
  sci.mipmapMode = VK_SAMPLER_MIPMAP_MODE_LINEAR;
  sci.addressModeU = sci.addressModeV = sci.addressModeW = VK_SAMPLER_ADDRESS_MODE_REPEAT;
  sci.maxLod = VK_LOD_CLAMP_NONE;
  VK_CHECK(vkCreateSampler(dev, &sci, nullptr, &linear_sampler_));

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

  frame_ubo_ = vk::Buffer(*ctx_, sizeof(gpu::FrameUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, true);
  lights_ = vk::Buffer(*ctx_, sizeof(gpu::LightData) * kMaxLights, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true);
  VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 1}, {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1}};
  VkDescriptorPoolCreateInfo dpci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dpci.maxSets = 1;
  dpci.poolSizeCount = 2;
  dpci.pPoolSizes = sizes;
  VK_CHECK(vkCreateDescriptorPool(dev, &dpci, nullptr, &frame_pool_));
  VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  ai.descriptorPool = frame_pool_;
  ai.descriptorSetCount = 1;
  ai.pSetLayouts = &layouts_.frame;
  VK_CHECK(vkAllocateDescriptorSets(dev, &ai, &frame_set_));
  VkDescriptorBufferInfo ub{frame_ubo_.handle(), 0, sizeof(gpu::FrameUniforms)};
  VkDescriptorBufferInfo lb{lights_.handle(), 0, VK_WHOLE_SIZE};
  VkWriteDescriptorSet w[2]{{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET}, {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET}};
  w[0].dstSet = w[1].dstSet = frame_set_;
  w[0].dstBinding = 0;
  w[0].descriptorCount = 1;
  w[0].descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;
  w[0].pBufferInfo = &ub;
  w[1].dstBinding = 1;
  w[1].descriptorCount = 1;
  w[1].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
  w[1].pBufferInfo = &lb;
  vkUpdateDescriptorSets(dev, 2, w, 0, nullptr);

  if (ctx_->timestamps_supported()) {
    VkQueryPoolCreateInfo qci{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qci.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qci.queryCount = kMaxQueries;
    VK_CHECK(vkCreateQueryPool(dev, &qci, nullptr, &queries_));
  }
  images_ = std::make_unique<ImagePool>(*ctx_);
  arena_ = std::make_unique<passes::DescriptorArena>(dev);
  gbuffer_ = std::make_unique<passes::GBufferPass>(dev, layouts_);
  lighting_ = std::make_unique<passes::LightingPass>(dev, layouts_);
  combine_ = std::make_unique<passes::CombinePass>(dev, layouts_);
  forward_ = std::make_unique<passes::ForwardBlendPass>(dev, layouts_);
  tonemap_ = std::make_unique<passes::TonemapPass>(dev, layouts_);
}

Renderer::~Renderer() {
  VkDevice dev = ctx_->device();
  vkDeviceWaitIdle(dev);
  gbuffer_.reset();
  lighting_.reset();
  combine_.reset();
  forward_.reset();
  tonemap_.reset();
  arena_.reset();
  images_.reset();
  if (queries_) vkDestroyQueryPool(dev, queries_, nullptr);
  vkDestroyDescriptorPool(dev, frame_pool_, nullptr);
  frame_ubo_.reset();
  lights_.reset();
  white_.reset();
  vkDestroySampler(dev, point_sampler_, nullptr);
  vkDestroySampler(dev, linear_sampler_, nullptr);
  vkDestroyPipelineLayout(dev, layouts_.scene_pipeline, nullptr);
  vkDestroyDescriptorSetLayout(dev, layouts_.material, nullptr);
  vkDestroyDescriptorSetLayout(dev, layouts_.frame, nullptr);
  vkDestroyCommandPool(dev, pool_, nullptr);
}

std::unique_ptr<GpuScene> Renderer::upload(const scene::Scene& scene) {
  UploadContext up{ctx_.get(), pool_, layouts_.material, white_.view(), linear_sampler_};
  return std::make_unique<GpuScene>(up, scene);
}

void Renderer::build_graph(FrameGraph& g, passes::FrameSetup& f, const protocol::RenderParams& params) const {
  passes::GBufferTargets gb = gbuffer_->add(g, f);
  passes::LightTargets light = lighting_->add(g, f, gb);
  ResourceId hdr = combine_->add(g, f, gb, light);
  if (!f.blend_draws.empty()) forward_->add(g, f, gb.depth, hdr);
  ResourceId color = tonemap_->add(g, f, hdr);
  g.add_output(params.format == protocol::ImageFormat::exr ? hdr : color);
}

RenderResult Renderer::render(const GpuScene& gpu, const protocol::RenderParams& params) {
  auto t0 = Clock::now();
  const scene::Scene& scene = gpu.scene();
  uint32_t w = uint32_t(params.width), h = uint32_t(params.height);
  View view = make_view(scene, params);

  gpu::FrameUniforms u = frame_uniforms(view, w, h);
  std::vector<scene::Light> lights = frame_lights(scene);
  if (lights.size() > kMaxLights) lights.resize(kMaxLights);
  // Studio ambient: full strength with the default rig, dimmer when the scene brings its own lights.
  float ambient = scene.lights.empty() ? 1.0f : 0.25f;
  u.ambient_sky = glm::vec4(glm::vec3(0.42f, 0.45f, 0.5f) * ambient, 0.0f);
  u.ambient_ground = glm::vec4(glm::vec3(0.16f, 0.15f, 0.14f) * ambient, 0.0f);
  u.background_top = glm::vec4(0.32f, 0.34f, 0.37f, 1.0f);
  u.background_bottom = glm::vec4(0.07f, 0.07f, 0.08f, 1.0f);
  u.tonemap = glm::vec4(params.exposure, 0, 0, 0);
  int op = params.tonemap == protocol::Tonemap::aces ? SR_TONEMAP_ACES
           : params.tonemap == protocol::Tonemap::pbr_neutral ? SR_TONEMAP_PBR_NEUTRAL : SR_TONEMAP_LINEAR;
  u.counts = glm::ivec4(int(lights.size()), op, 0, 0);
  std::memcpy(frame_ubo_.mapped(), &u, sizeof(u));
  auto* ld = static_cast<gpu::LightData*>(lights_.mapped());
  for (size_t i = 0; i < lights.size(); ++i) {
    const scene::Light& l = lights[i];
    int type = l.type == scene::LightType::directional ? SR_LIGHT_DIRECTIONAL
               : l.type == scene::LightType::point     ? SR_LIGHT_POINT : SR_LIGHT_SPOT;
    float cos_outer = std::cos(l.outer_cone), cos_inner = std::cos(l.inner_cone);
    ld[i].position_range = glm::vec4(l.position, l.range);
    ld[i].direction_type = glm::vec4(l.direction, float(type));
    ld[i].color_intensity = glm::vec4(l.color, l.intensity);
    ld[i].spot = glm::vec4(cos_outer, 1.0f / std::max(cos_inner - cos_outer, 1e-4f), 0, 0);
  }

  passes::FrameSetup f;
  f.gpu = &gpu;
  f.frame_set = frame_set_;
  f.arena = arena_.get();
  f.point_sampler = point_sampler_;
  std::vector<std::pair<float, uint32_t>> blend;
  for (uint32_t i = 0; i < scene.draws.size(); ++i) {
    const scene::Draw& d = scene.draws[i];
    if (scene.materials[d.material].alpha_mode == scene::AlphaMode::blend) {
      glm::vec3 c = (d.bounds_min + d.bounds_max) * 0.5f;
      blend.push_back({(view.view * glm::vec4(c, 1.0f)).z, i});  // more negative is farther
    } else {
      f.opaque_draws.push_back(i);
    }
  }
  std::stable_sort(blend.begin(), blend.end(), [](auto& a, auto& b) { return a.first < b.first; });
  for (auto& [z, i] : blend) f.blend_draws.push_back(i);

  FrameGraph g(w, h);
  build_graph(g, f, params);
  g.compile();
  arena_->reset();

  ResourceId out = g.outputs().front();
  VkFormat out_format = g.resources()[out].format;
  uint32_t bpp = vk::format_bytes_per_pixel(out_format);
  vk::Buffer readback(*ctx_, VkDeviceSize(w) * h * bpp, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  uint32_t pass_count = g.executed_pass_count();
  bool timed = queries_ && pass_count * 2 <= kMaxQueries;
  vk::submit_and_wait(*ctx_, pool_, [&](VkCommandBuffer cmd) {
    if (timed) vkCmdResetQueryPool(cmd, queries_, 0, pass_count * 2);
    g.execute(*ctx_, cmd, *images_, timed ? queries_ : VK_NULL_HANDLE, 0);
    VkBufferImageCopy c{};
    c.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    c.imageExtent = {w, h, 1};
    vkCmdCopyImageToBuffer(cmd, g.image(out)->handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback.handle(), 1, &c);
  });

  RenderResult r;
  r.format = params.format;
  r.width = w;
  r.height = h;
  r.transient_bytes = g.transient_bytes();
  std::vector<uint64_t> stamps(pass_count * 2, 0);
  if (timed)
    VK_CHECK(vkGetQueryPoolResults(ctx_->device(), queries_, 0, pass_count * 2, stamps.size() * 8, stamps.data(), 8,
                                   VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
  auto names = g.executed_pass_names();
  for (uint32_t i = 0; i < pass_count; ++i) {
    double ms = timed ? double(stamps[i * 2 + 1] - stamps[i * 2]) * ctx_->timestamp_period_ns() * 1e-6 : 0.0;
    r.passes.push_back({names[i], ms});
  }
  size_t n = size_t(w) * h;
  if (out_format == passes::kHdrFormat) {
    const uint16_t* src = static_cast<const uint16_t*>(readback.mapped());
    r.rgba32f.resize(n * 4);
    for (size_t i = 0; i < n * 4; ++i) {
      float v = glm::unpackHalf1x16(src[i]);
      r.rgba32f[i] = std::isfinite(v) ? v : 0.0f;  // the graph never writes NaN; this is a last guard
    }
  } else {
    r.rgba8.assign(static_cast<const uint8_t*>(readback.mapped()), static_cast<const uint8_t*>(readback.mapped()) + n * 4);
  }
  r.wall_ms = ms_since(t0);
  return r;
}

}  // namespace showroom
