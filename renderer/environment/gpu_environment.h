#pragma once
// An environment on the GPU, prefiltered once and kept (environment.h is the CPU side):
//  - `source`: the equirectangular image as given (RGBA32F): the reference integrates it and the
//    backdrop shows it;
//  - `specular`: a cube whose mips are the environment convolved with the GGX lobe, perceptual
//    roughness mip / (mips - 1), from a source cube with a full mip chain sampled at the mip
//    each sample's PDF asks for (shaders/env_prefilter.comp);
//  - `maps`: the Porsche showcase's three pre-convolved cubes of one mip each (its ibl rung);
//  - the irradiance as 9 SH coefficients and the hemispheres' means (EnvironmentLight).
// Float32 throughout, so a sun of 1e6 stays finite; every value it holds is checked finite.
#include <array>
#include <memory>
#include <string>

#include "environment/environment.h"
#include "passes/passes.h"
#include "shared_structs.h"
#include "vk/resources.h"

namespace showroom::environment {

constexpr VkFormat kEnvironmentFormat = VK_FORMAT_R32G32B32A32_SFLOAT;
constexpr uint32_t kSpecularSize = 256;   // mip 0's face
constexpr uint32_t kSpecularMips = 6;     // 256 .. 8: roughness 0, 0.2, .. 1
constexpr uint32_t kPrefilterSamples = 64;
constexpr uint32_t kTracedWidth = 2048;  // GpuEnvironment::image()
constexpr std::array<float, 3> kMapRoughness{0.0f, 0.45f, 0.9f};
constexpr std::array<uint32_t, 3> kMapSize{128, 32, 16};

class GpuEnvironment {
 public:
  const vk::Image& source() const { return source_; }
  const vk::Image& specular() const { return specular_; }
  const vk::Image& map(int i) const { return maps_[i]; }
  VkBuffer light_buffer() const { return light_buffer_.handle(); }
  const Lighting& lighting() const { return lighting_; }
  // The image on the CPU at most kTracedWidth wide (2x2 box averages keep a sun's energy): what
  // the path tracer's environment light samples. Immutable; a trace may hold it past a replace.
  std::shared_ptr<const EnvironmentImage> image() const { return image_; }
  uint32_t width() const { return width_; }
  uint32_t height() const { return height_; }
  double prefilter_ms() const { return prefilter_ms_; }  // upload and prefilter, wall time
  // Unique per bake in this process (an address may be reused after an environment is replaced).
  uint64_t uid() const { return uid_; }

 private:
  friend class EnvironmentBaker;
  vk::Image source_, specular_;
  std::array<vk::Image, 3> maps_;
  vk::Buffer light_buffer_;
  Lighting lighting_;
  std::shared_ptr<const EnvironmentImage> image_;
  uint32_t width_ = 0, height_ = 0;
  double prefilter_ms_ = 0;
  uint64_t uid_ = 0;
};

// A cube of kEnvironmentFormat with `mips` mips, sampled and stored to (the prefilter's output;
// the probes effect's cubes).
vk::ImageDesc cube_desc(uint32_t size, uint32_t mips);

// Makes GpuEnvironments on one device, and holds the device-wide DFG table.
class EnvironmentBaker {
 public:
  EnvironmentBaker(const vk::Context& ctx, VkCommandPool pool, const passes::SharedLayouts& layouts, VkDescriptorSet frame_set,
                   VkSampler linear);
  std::unique_ptr<GpuEnvironment> bake(const EnvironmentImage& image);
  const vk::Image& dfg() const { return dfg_; }  // RGBA32F, kDfgSize square (dfg.h: x, y the split sum, z the sheen's albedo)
  // A 1x1 black cube (SHADER_READ_ONLY_OPTIMAL), bound where a cube is declared and no environment is.
  const vk::Image& black_cube() const { return black_cube_; }

 private:
  const vk::Context& ctx_;
  VkCommandPool pool_;
  VkDescriptorSet frame_set_;
  VkSampler linear_;
  passes::DescriptorArena arena_;
  passes::ComputePass to_cube_, mips_, prefilter_;
  vk::Image dfg_, black_cube_;
};

}  // namespace showroom::environment
