#include "effects/host_image.h"

#include <algorithm>
#include <cstring>

#include "core/errors.h"
#include "gpu_scene.h"

namespace showroom::effects {

HostSamples host_samples(const HostFrame& hf) {
  HostSamples s;
  for (size_t i = 0; i < hf.depth.size(); ++i)
    if (hf.depth[i] > 0.0f) {
      s.samples.push_back({{hf.position[i * 3], hf.position[i * 3 + 1], hf.position[i * 3 + 2]},
                           {hf.normal[i * 3], hf.normal[i * 3 + 1], hf.normal[i * 3 + 2]}});
      s.pixels.push_back(i);
    }
  return s;
}

std::shared_ptr<const reference::RayScene> host_ray_scene(const HostFrame& hf) {
  const std::string& v = hf.settings.variant;
  return hf.gpu.shared_ray_scene(v.empty() ? -1 : hf.gpu.scene().variant_index(v));
}

void check_reference_rays(const std::string& what, const std::string& option, uint64_t rays_per_pixel, size_t pixels) {
  // About 10 s on 2 cores of this project's CI machine: 1024x1024 at 256 rays.
  constexpr uint64_t kMaxReferenceRays = uint64_t(1) << 28;
  if (rays_per_pixel * pixels > kMaxReferenceRays)
    throw too_large(what + " would trace " + std::to_string(rays_per_pixel * pixels) + " rays (" + std::to_string(rays_per_pixel) +
                    " per pixel over " + std::to_string(pixels) + " pixels); the limit is " + std::to_string(kMaxReferenceRays) +
                    ": lower " + option + " or the size");
}

void HostImage::reserve(size_t bytes) {
  if (staging_.size() < bytes) staging_ = vk::Buffer(context_, bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true);
}

void HostImage::stage_frame(uint32_t width, uint32_t height, const void* texels) {
  size_t bytes = size_t(width) * height * texel_bytes_;
  reserve(bytes);
  std::memcpy(staging_.mapped(), texels, bytes);
  staged_ = {width, height};
}

void HostImage::stage(uint32_t width, uint32_t height, const HostSamples& from, const std::vector<float>& values, float fill) {
  size_t n = size_t(width) * height;
  reserve(n * 4);
  float* dst = static_cast<float*>(staging_.mapped());
  std::fill(dst, dst + n, fill);
  for (size_t k = 0; k < from.pixels.size(); ++k) dst[from.pixels[k]] = values[k];
  staged_ = {width, height};
}

ResourceId HostImage::add_upload(FrameGraph& g, const std::string& pass, const std::string& image, float fill,
                                 bool last_use) const {
  ResourceId out = g.create_image(image, format_);
  const bool staged = this->staged(g.width(), g.height());
  g.add_pass(
      pass, [&](PassBuilder& b) { b.write(out, Use::transfer_dst); },
      [this, out, staged, fill](VkCommandBuffer cmd, const PassResources& res) {
        const vk::Image& img = res.image(out);
        if (!staged) {
          VkClearColorValue value{{fill, fill, fill, fill}};
          VkImageSubresourceRange range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
          vkCmdClearColorImage(cmd, img.handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &value, 1, &range);
          return;
        }
        VkBufferImageCopy c{};
        c.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        c.imageExtent = {img.width(), img.height(), 1};
        vkCmdCopyBufferToImage(cmd, staging_.handle(), img.handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &c);
      },
      PassKind::transfer);
  if (last_use) staged_ = {0, 0};  // the request's last render used it: the next request stages its own
  return out;
}

}  // namespace showroom::effects
