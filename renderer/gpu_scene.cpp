#include "gpu_scene.h"

#include <mutex>
#include <set>

#include <glm/gtc/type_ptr.hpp>

#include <atomic>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "shared_structs.h"

namespace showroom {

namespace {
// The scene's profiles as the sss passes read them (shared_structs.h), id 0 left empty: each
// variance in world units^2 (from mm^2), its Gaussian's exponent -1 / (2 v) (in double, kept
// finite), the unblurred share and the widest sigma.
gpu::SubsurfaceProfiles subsurface_block(const std::vector<scene::SubsurfaceProfile>& profiles) {
  gpu::SubsurfaceProfiles block{};
  for (size_t i = 0; i < profiles.size() && i + 1 < SR_MAX_SSS_PROFILES; ++i) {
    const scene::SubsurfaceProfile& p = profiles[i];
    gpu::SubsurfaceProfile& out = block.profile[i + 1];
    const double unit2 = double(p.mm_per_unit) * double(p.mm_per_unit);
    glm::vec3 total(0.0f);
    double widest = 0.0;
    for (size_t g = 0; g < p.variances.size() && g < SR_MAX_SSS_GAUSSIANS; ++g) {
      const double v = double(p.variances[g]) / unit2;
      out.exponents[int(g)] = float(std::clamp(-0.5 / std::max(v, 1e-300), -1e30, -1e-30));
      out.blends[g] = glm::vec4(p.weights[g], 0.0f);
      total += p.weights[g];
      widest = std::max(widest, v);
    }
    out.original = glm::vec4(glm::max(glm::vec3(1.0f) - total, glm::vec3(0.0f)), float(std::sqrt(widest)));
    block.count.x = std::max(block.count.x, int(p.variances.size()));
  }
  return block;
}
void upload_buffer(const UploadContext& up, vk::Buffer& dst, const void* data, VkDeviceSize size, VkBufferUsageFlags usage) {
  vk::Buffer staging(*up.ctx, size, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true);
  std::memcpy(staging.mapped(), data, size);
  dst = vk::Buffer(*up.ctx, size, usage | VK_BUFFER_USAGE_TRANSFER_DST_BIT, false);
  vk::submit_and_wait(*up.ctx, up.pool, [&](VkCommandBuffer cmd) {
    VkBufferCopy c{0, 0, size};
    vkCmdCopyBuffer(cmd, staging.handle(), dst.handle(), 1, &c);
  });
}

VkFilter filter(int gl) { return (gl == 9728 || gl == 9984 || gl == 9986) ? VK_FILTER_NEAREST : VK_FILTER_LINEAR; }
VkSamplerMipmapMode mip_mode(int gl) {
  return (gl == 9984 || gl == 9985) ? VK_SAMPLER_MIPMAP_MODE_NEAREST : VK_SAMPLER_MIPMAP_MODE_LINEAR;
}
bool uses_mips(int gl) { return gl >= 9984 && gl <= 9987; }
VkSamplerAddressMode wrap(int gl) {
  if (gl == 33071) return VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
  if (gl == 33648) return VK_SAMPLER_ADDRESS_MODE_MIRRORED_REPEAT;
  return VK_SAMPLER_ADDRESS_MODE_REPEAT;
}
}  // namespace

GpuScene::GpuScene(const UploadContext& up, std::shared_ptr<const scene::Scene> scene) : GpuScene(up, *scene) {
  keep_ = std::move(scene);
}

namespace {
// The uploads alive now (made and dropped on the render thread, and on test threads: locked).
std::mutex live_mutex;
std::set<uint64_t> live_uids;
}  // namespace

bool GpuScene::live(uint64_t uid) {
  std::lock_guard lock(live_mutex);
  return live_uids.count(uid) != 0;
}

GpuScene::GpuScene(const UploadContext& up, const scene::Scene& scene) : ctx_(*up.ctx), scene_(scene), up_(up) {
  static std::atomic<uint64_t> uploads{0};
  uid_ = ++uploads;
  {
    std::lock_guard lock(live_mutex);
    live_uids.insert(uid_);
  }
  VkDevice dev = ctx_.device();
  upload_buffer(up, vertices_, scene.vertices.data(), scene.vertices.size() * sizeof(scene::Vertex),
                VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
  upload_buffer(up, indices_, scene.indices.data(), scene.indices.size() * sizeof(uint32_t), VK_BUFFER_USAGE_INDEX_BUFFER_BIT);
  bytes_ += vertices_.size() + indices_.size();

  for (const auto& s : scene.samplers) {
    VkSamplerCreateInfo ci{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
    ci.magFilter = filter(s.mag_filter);
    ci.minFilter = filter(s.min_filter);
    ci.mipmapMode = mip_mode(s.min_filter);
    ci.addressModeU = wrap(s.wrap_s);
    ci.addressModeV = wrap(s.wrap_t);
    ci.addressModeW = VK_SAMPLER_ADDRESS_MODE_REPEAT;
    ci.maxLod = uses_mips(s.min_filter) ? VK_LOD_CLAMP_NONE : 0.0f;
    VkSampler smp;
    VK_CHECK(vkCreateSampler(dev, &ci, nullptr, &smp));
    samplers_.emplace_back(dev, smp);
  }

  // One uniform slot per material, aligned for dynamic-free binding.
  VkDeviceSize align = std::max<VkDeviceSize>(ctx_.properties().limits.minStorageBufferOffsetAlignment, 16);
  VkDeviceSize slot = (sizeof(gpu::MaterialUniforms) + align - 1) / align * align;
  material_slot_ = slot;
  size_t mcount = scene.materials.size();
  {
    gpu::SubsurfaceProfiles block = subsurface_block(scene.subsurface_profiles);
    profiles_ = vk::Buffer(ctx_, sizeof(block), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true);
    std::memcpy(profiles_.mapped(), &block, sizeof(block));
    bytes_ += sizeof(block);
  }
  materials_ = vk::Buffer(ctx_, slot * std::max<size_t>(mcount, 1), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true);

  VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, uint32_t(std::max<size_t>(mcount, 1))},
                                  {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, uint32_t(std::max<size_t>(mcount, 1) * scene::slot_count)}};
  VkDescriptorPoolCreateInfo pci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  pci.maxSets = uint32_t(std::max<size_t>(mcount, 1));
  pci.poolSizeCount = 2;
  pci.pPoolSizes = sizes;
  VkDescriptorPool pool;
  VK_CHECK(vkCreateDescriptorPool(dev, &pci, nullptr, &pool));
  pool_ = vk::UniqueDescriptorPool(dev, pool);

  for (size_t m = 0; m < mcount; ++m) {
    const scene::Material& mat = scene.materials[m];
    gpu::MaterialUniforms u{};
    u.base_color_factor = mat.base_color;
    u.emissive = glm::vec4(mat.emissive, mat.specular);
    u.params = glm::vec4(mat.metallic, mat.roughness, mat.alpha_cutoff, mat.normal_scale);
    u.params2 = glm::vec4(mat.occlusion_strength, float(int(mat.alpha_mode)), mat.double_sided ? 1.0f : 0.0f, mat.reflectivity);
    int mask = 0;
    for (int s = 0; s < scene::slot_count; ++s) {
      const scene::TextureRef& t = mat.textures[s];
      if (t.image >= 0) mask |= 1 << s;
      glm::mat3 x = t.transform;  // column-major: x[col][row]
      u.uv_xform[s * 2] = glm::vec4(x[0][0], x[1][0], x[2][0], 0.0f);
      u.uv_xform[s * 2 + 1] = glm::vec4(x[0][1], x[1][1], x[2][1], 0.0f);
    }
    u.uv_set_a = glm::ivec4(mat.textures[0].texcoord, mat.textures[1].texcoord, mat.textures[2].texcoord, mat.textures[3].texcoord);
    u.uv_set_b = glm::ivec4(mat.textures[4].texcoord, mask, int(m), 0);
    u.uv_set_c = glm::ivec4(mat.textures[5].texcoord, mat.textures[6].texcoord, mat.textures[7].texcoord, 0);
    u.coat = glm::vec4(mat.clearcoat, mat.clearcoat_roughness, mat.clearcoat_normal_scale, mat.carpaint.enabled ? 1.0f : 0.0f);
    const scene::CarPaint& cp = mat.carpaint;
    u.flakes = glm::vec4(cp.flake_density, 1.0f / cp.flake_size, cp.flake_roughness, cp.flip_strength);
    u.flake_color = glm::vec4(cp.flake_color, 0.0f);
    u.flip_color = glm::vec4(cp.flip_color, 0.0f);
    u.transmission = glm::vec4(mat.transmission, mat.thickness, mat.attenuation_distance, mat.glow_power);
    u.attenuation = glm::vec4(mat.attenuation_color, 0.0f);
    u.uv_set_d = glm::ivec4(mat.textures[scene::sheen_color].texcoord, mat.textures[scene::sheen_roughness].texcoord, 0, 0);
    u.sheen = glm::vec4(mat.sheen_color, mat.sheen_roughness);
    u.subsurface = glm::vec4(float(mat.subsurface_id), mat.translucency, 0.0f, 0.0f);
    std::memcpy(static_cast<char*>(materials_.mapped()) + m * slot, &u, sizeof(u));
    material_uniforms_.push_back(u);

    VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    ai.descriptorPool = pool_;
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &up.material_layout;
    VkDescriptorSet set;
    VK_CHECK(vkAllocateDescriptorSets(dev, &ai, &set));
    material_sets_.push_back(set);

    VkDescriptorBufferInfo bi{materials_.handle(), m * slot, sizeof(gpu::MaterialUniforms)};
    VkDescriptorImageInfo ii[scene::slot_count];
    VkWriteDescriptorSet w[scene::slot_count + 1];
    w[0] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    w[0].dstSet = set;
    w[0].dstBinding = 0;
    w[0].descriptorCount = 1;
    w[0].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    w[0].pBufferInfo = &bi;
    for (int s = 0; s < scene::slot_count; ++s) {
      const scene::TextureRef& t = mat.textures[s];
      bool srgb = s == scene::base_color || s == scene::emissive || s == scene::sheen_color;
      ii[s].imageView = t.image >= 0 ? texture(uint32_t(t.image), srgb).view() : up.white_view;
      ii[s].sampler = sampler(t.sampler);
      ii[s].imageLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
      w[s + 1] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
      w[s + 1].dstSet = set;
      w[s + 1].dstBinding = uint32_t(s + 1);
      w[s + 1].descriptorCount = 1;
      w[s + 1].descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
      w[s + 1].pImageInfo = &ii[s];
    }
    vkUpdateDescriptorSets(dev, scene::slot_count + 1, w, 0, nullptr);
  }
}

scene::Material with_overrides(scene::Material mat, uint32_t index, const std::vector<MaterialOverride>& overrides) {
  for (const auto& o : overrides) {
    if (o.material != index) continue;
    if (o.base_color) mat.base_color = glm::make_vec4(o.base_color->data());
    if (o.emissive) mat.emissive = glm::make_vec3(o.emissive->data());
    if (o.metallic) mat.metallic = *o.metallic;
    if (o.roughness) mat.roughness = *o.roughness;
    if (o.clearcoat) mat.clearcoat = *o.clearcoat;
    if (o.clearcoat_roughness) mat.clearcoat_roughness = *o.clearcoat_roughness;
    if (o.sheen_color) mat.sheen_color = glm::make_vec3(o.sheen_color->data());
    if (o.sheen_roughness) mat.sheen_roughness = *o.sheen_roughness;
    scene::CarPaint& cp = mat.carpaint;
    bool paint = false;
    if (o.flake_density) cp.flake_density = *o.flake_density, paint = true;
    if (o.flake_size) cp.flake_size = *o.flake_size, paint = true;
    if (o.flake_roughness) cp.flake_roughness = *o.flake_roughness, paint = true;
    if (o.flip_strength) cp.flip_strength = *o.flip_strength, paint = true;
    if (o.flake_color) cp.flake_color = glm::make_vec3(o.flake_color->data()), paint = true;
    if (o.flip_color) cp.flip_color = glm::make_vec3(o.flip_color->data()), paint = true;
    if (paint) cp.enabled = true;
  }
  return mat;
}

void GpuScene::apply_material_overrides(const std::vector<MaterialOverride>& overrides) const {
  for (size_t m = 0; m < material_uniforms_.size(); ++m) {
    // From the glTF's values, then each override in order.
    const scene::Material mat = with_overrides(scene_.materials[m], uint32_t(m), overrides);
    gpu::MaterialUniforms u = material_uniforms_[m];
    u.base_color_factor = mat.base_color;
    u.emissive = glm::vec4(mat.emissive, mat.specular);
    u.params.x = mat.metallic;
    u.params.y = mat.roughness;
    const scene::CarPaint& cp = mat.carpaint;
    u.coat = glm::vec4(mat.clearcoat, mat.clearcoat_roughness, mat.clearcoat_normal_scale, cp.enabled ? 1.0f : 0.0f);
    u.flakes = glm::vec4(cp.flake_density, 1.0f / cp.flake_size, cp.flake_roughness, cp.flip_strength);
    u.flake_color = glm::vec4(cp.flake_color, 0.0f);
    u.flip_color = glm::vec4(cp.flip_color, 0.0f);
    u.sheen = glm::vec4(mat.sheen_color, mat.sheen_roughness);
    if (std::memcmp(&u, &material_uniforms_[m], sizeof(u)) == 0) continue;
    material_uniforms_[m] = u;
    std::memcpy(static_cast<char*>(materials_.mapped()) + m * material_slot_, &u, sizeof(u));
  }
}

bool GpuScene::coated(uint32_t material) const {
  const gpu::MaterialUniforms& u = material_uniforms_.at(material);
  return u.coat.x > 0.0f || u.coat.w > 0.5f;
}

bool GpuScene::scatters(uint32_t material) const {
  if (material >= scene_.materials.size()) return false;
  const scene::Material& m = scene_.materials[material];
  return m.subsurface_id > 0 && m.subsurface && !m.subsurface->variances.empty();
}

bool GpuScene::back_lit(uint32_t material) const {
  if (material >= scene_.materials.size()) return false;
  const scene::Material& m = scene_.materials[material];
  return m.subsurface_id > 0 && m.subsurface_id < SR_MAX_SSS_PROFILES && m.translucency > 0.0f;
}

bool GpuScene::sheened(uint32_t material) const {
  const gpu::MaterialUniforms& u = material_uniforms_.at(material);
  return u.sheen.r > 0.0f || u.sheen.g > 0.0f || u.sheen.b > 0.0f;
}

GpuScene::~GpuScene() {
  std::lock_guard lock(live_mutex);
  live_uids.erase(uid_);
}

std::shared_ptr<const reference::RayScene> GpuScene::shared_ray_scene(int variant, bool with_blend) const {
  if (with_blend) {  // without a BLEND draw under this variant, the BVH is the same one
    bool blend = false;
    for (const scene::Draw& d : scene_.draws) {
      uint32_t m = scene_.material_of(d, variant);
      blend = blend || (m < scene_.materials.size() && scene_.materials[m].alpha_mode == scene::AlphaMode::blend);
    }
    if (!blend) with_blend = false;
  }
  auto& r = rays_[{variant, with_blend}];
  if (!r) r = std::make_shared<const reference::RayScene>(scene_, variant, with_blend);
  return r;
}

VkSampler GpuScene::sampler(int index) const {
  return index >= 0 && size_t(index) < samplers_.size() ? samplers_[index] : up_.default_sampler;
}

// Uploads an image (once per colour space) and builds its mip chain with linear blits.
const vk::Image& GpuScene::texture(uint32_t index, bool srgb) {
  auto key = std::make_pair(index, srgb);
  auto it = textures_.find(key);
  if (it != textures_.end()) return it->second;
  const scene::ImageData& img = scene_.images[index];
  uint32_t w = std::max(img.width, 1u), h = std::max(img.height, 1u);
  std::vector<uint8_t> fallback;
  const std::vector<uint8_t>* px = &img.rgba8;
  if (img.rgba8.size() != size_t(w) * h * 4) {  // undecoded image: a visible magenta texel
    w = h = 1;
    fallback = {255, 0, 255, 255};
    px = &fallback;
  }
  uint32_t mips = 1 + uint32_t(std::floor(std::log2(double(std::max(w, h)))));
  vk::ImageDesc d;
  d.width = w;
  d.height = h;
  d.mip_levels = mips;
  d.format = srgb ? VK_FORMAT_R8G8B8A8_SRGB : VK_FORMAT_R8G8B8A8_UNORM;
  d.usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  vk::Image image(ctx_, d);
  vk::Buffer staging(ctx_, px->size(), VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true);
  std::memcpy(staging.mapped(), px->data(), px->size());
  vk::submit_and_wait(ctx_, up_.pool, [&](VkCommandBuffer cmd) {
    VkImage im = image.handle();
    vk::image_barrier(cmd, im, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                      VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE, VK_PIPELINE_STAGE_2_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    VkBufferImageCopy c{};
    c.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    c.imageExtent = {w, h, 1};
    vkCmdCopyBufferToImage(cmd, staging.handle(), im, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &c);
    int32_t mw = int32_t(w), mh = int32_t(h);
    for (uint32_t m = 1; m < mips; ++m) {
      vk::image_barrier(cmd, im, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                        VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_PIPELINE_STAGE_2_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                        VK_PIPELINE_STAGE_2_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_READ_BIT, m - 1, 1);
      VkImageBlit b{};
      b.srcSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, m - 1, 0, 1};
      b.srcOffsets[1] = {mw, mh, 1};
      mw = std::max(mw / 2, 1);
      mh = std::max(mh / 2, 1);
      b.dstSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, m, 0, 1};
      b.dstOffsets[1] = {mw, mh, 1};
      vkCmdBlitImage(cmd, im, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, im, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &b,
                     VK_FILTER_LINEAR);
      vk::image_barrier(cmd, im, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                        VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_PIPELINE_STAGE_2_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_READ_BIT,
                        VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT, m - 1, 1);
    }
    vk::image_barrier(cmd, im, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                      VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_PIPELINE_STAGE_2_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                      VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT, mips - 1, 1);
  });
  bytes_ += image.memory_size();
  return textures_.emplace(key, std::move(image)).first->second;
}

}  // namespace showroom
