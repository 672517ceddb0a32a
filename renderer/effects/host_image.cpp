#include "effects/host_image.h"

#include <algorithm>
#include <cstring>

#include "core/errors.h"
#include "gpu_scene.h"
#include "environment/gpu_environment.h"
#include "pathtrace/path_scene.h"
#include "studio.h"

#include <cmath>

namespace showroom::effects {

HostSamples host_samples(const HostFrame& hf, uint32_t stride) {
  HostSamples s;
  stride = std::max(stride, 1u);
  const uint32_t sw = (hf.width + stride - 1) / stride;
  for (uint32_t y = 0; y < hf.height; y += stride)
    for (uint32_t x = 0; x < hf.width; x += stride) {
      size_t i = size_t(y) * hf.width + x;
      if (i >= hf.depth.size() || !(hf.depth[i] > 0.0f)) continue;
      s.samples.push_back({{hf.position[i * 3], hf.position[i * 3 + 1], hf.position[i * 3 + 2]},
                           {hf.normal[i * 3], hf.normal[i * 3 + 1], hf.normal[i * 3 + 2]}});
      s.pixels.push_back(size_t(y / stride) * sw + x / stride);
    }
  return s;
}

reference::FloorDisc host_floor(const HostFrame& hf) {
  StageGeometry stage = frame_stage(hf.gpu.scene(), hf.settings);
  reference::FloorDisc f;
  f.present = stage.drawn();
  f.centre = stage.centre;
  f.radius = stage.radius;
  return f;
}

std::shared_ptr<const reference::RayScene> host_ray_scene(const HostFrame& hf) {
  const std::string& v = hf.settings.variant;
  return hf.gpu.shared_ray_scene(v.empty() ? -1 : hf.gpu.scene().variant_index(v));
}

std::shared_ptr<const pathtrace::PathScene> host_path_scene(const HostFrame& hf, const std::vector<scene::Light>* only) {
  const scene::Scene& sc = hf.gpu.scene();
  const FrameSettings& fs = hf.settings;
  int variant = fs.variant.empty() ? -1 : sc.variant_index(fs.variant);
  std::vector<scene::Material> materials;
  for (size_t m = 0; m < sc.materials.size(); ++m) materials.push_back(with_overrides(sc.materials[m], uint32_t(m), fs.materials));
  std::vector<scene::Light> lights = only ? *only : frame_lights(sc, fs);
  StageGeometry stage = frame_stage(sc, fs);
  // The backdrop's and the stage's constants as the raster has them (studio.cpp, one source).
  gpu::FrameUniforms u{};
  const environment::GpuEnvironment* env = hf.environment;
  studio_constants(u, sc, fs, lights, stage, env ? &env->lighting() : nullptr);
  glm::vec2 rotation(u.env.y, u.env.z);
  pathtrace::EnvironmentLight light = env ? pathtrace::EnvironmentLight(env->image(), u.env.x, rotation) : pathtrace::EnvironmentLight();
  pathtrace::Backdrop backdrop;
  backdrop.clear = (u.counts.w & SR_STAGE_ALPHA) && int(u.env.w) == SR_BACKGROUND_TRANSPARENT;
  if (env && int(u.env.w) == SR_BACKGROUND_ENV) backdrop.environment = pathtrace::EnvironmentLight(env->image(), u.backdrop.x, rotation, false);
  backdrop.top = glm::vec3(u.background_top), backdrop.bottom = glm::vec3(u.background_bottom);
  const glm::vec3 stage_albedo = glm::clamp(glm::vec3(u.stage_surface.y, u.stage_surface.z, u.stage_surface.w), 0.0f, 1.0f);
  if (int(u.env.w) == SR_BACKGROUND_STUDIO) {
    // The sweep as one colour by direction (shared_structs.h's SR_BACKGROUND_STUDIO): the stage's
    // albedo under the environment's E / pi up and the lights' on its rim, with a dielectric's 4%
    // of the environment, below the horizon; the same paper in backdrop_color above it. The
    // raster shades the plane at each point instead.
    const glm::vec3 ambient(u.background_bottom), rim(u.backdrop.y, u.backdrop.z, u.backdrop.w);
    backdrop.bottom = stage_albedo * (ambient + rim) * 0.96f + ambient * 0.04f;
    backdrop.top = backdrop.bottom * glm::vec3(u.background_top) / glm::max(stage_albedo, glm::vec3(1e-4f));
  }
  pathtrace::StageDisc disc;
  // The shadow catcher is traced as the floor (its compositing over the page is not yet done).
  disc.present = stage.drawn();
  disc.centre = stage.centre;
  disc.radius = stage.radius;
  disc.material.albedo = stage_albedo;
  disc.material.roughness = std::clamp(u.stage_surface.x, 0.0f, 1.0f);
  disc.material.metallic = 0.0f;
  disc.material.f0 = 0.04f;  // stage.frag's reflectivity 0.5
  auto scene_ref = hf.gpu.shared_scene();
  struct Held {  // the scene's data, held with the path scene that points into it
    std::shared_ptr<const scene::Scene> scene;
    pathtrace::PathScene path;
  };
  auto held = std::make_shared<Held>(Held{scene_ref, pathtrace::PathScene(*scene_ref, hf.gpu.shared_ray_scene(variant, true), std::move(materials),
                                                                            variant, std::move(lights), std::move(light), disc, std::move(backdrop))});
  return std::shared_ptr<const pathtrace::PathScene>(held, &held->path);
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
                                 bool last_use, float scale) const {
  ImageInfo info;
  info.format = format_;
  info.scale = scale;
  ResourceId out = g.create_image(image, info);
  auto scaled = [scale](uint32_t v) { return std::max(1u, uint32_t(std::ceil(double(v) * scale))); };  // as the graph sizes it
  const bool staged = this->staged(scaled(g.width()), scaled(g.height()));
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
