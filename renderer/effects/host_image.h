#pragma once
// A host stage's result (a CPU reference: one float per frame pixel) and the transfer pass that
// brings it into the frame: what the ao and shadows references share.
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "effects/effect.h"
#include "reference/ao_reference.h"

namespace showroom::pathtrace {
class PathScene;
}
#include "vk/resources.h"

namespace showroom::effects {

// The G-buffer samples of a host frame: every pixel with geometry, and where each one is.
struct HostSamples {
  std::vector<reference::AoSample> samples;
  std::vector<size_t> pixels;
};
// `stride` 2: the top-left pixel of each 2x2 block (as ao_linearize.comp reads the depth), its
// index in an image of half the frame's size, rounded up.
HostSamples host_samples(const HostFrame& hf, uint32_t stride = 1);
// The studio stage's floor of the frame, which the scene's triangles do not hold.
reference::FloorDisc host_floor(const HostFrame& hf);

// The scene's triangles for the request's variant, as the references trace them (built here, on the
// render thread, once per resident scene and variant; kept alive by the trace that holds them).
std::shared_ptr<const reference::RayScene> host_ray_scene(const HostFrame& hf);

// What the path tracer traces for the request (materials with its overrides, its lights, stage,
// environment and backdrop as the raster has them), holding the scene data it points into.
// `lights`: these instead of the request's (the probe grid's: those the frame shades).
std::shared_ptr<const pathtrace::PathScene> host_path_scene(const HostFrame& hf, const std::vector<scene::Light>* lights = nullptr);

// One render thread serves every client: a reference traces at most 2^28 rays per frame. Throws
// a too-large RenderError naming `what` (shadows:reference) and `option` (shadow_rays) beyond it.
void check_reference_rays(const std::string& what, const std::string& option, uint64_t rays_per_pixel, size_t pixels);

class HostImage {
 public:
  // `format`: R32F (stage()), or any other whose texels stage_frame() is given.
  explicit HostImage(const vk::Context& context, VkFormat format = VK_FORMAT_R32_SFLOAT, size_t texel_bytes = 4)
      : context_(context), format_(format), texel_bytes_(texel_bytes) {}
  // Keeps `values` (one per sample of `from`) for the next frame of this size; `fill` elsewhere.
  // On the render thread.
  void stage(uint32_t width, uint32_t height, const HostSamples& from, const std::vector<float>& values, float fill);
  // Keeps a whole frame of texels (width x height, rows from the top) in the image's format.
  void stage_frame(uint32_t width, uint32_t height, const void* texels);
  // Declares pass `pass` writing a new frame-sized image `image` of the format: what was staged for this
  // size, kept until `last_use` (the request's last render: aa renders a frame several times);
  // without it (the host stage culled), all `fill`.
  // `scale`: the image's size over the frame's (ImageInfo::scale), what was staged for it.
  ResourceId add_upload(FrameGraph& g, const std::string& pass, const std::string& image, float fill,
                        bool last_use = true, float scale = 1.0f) const;
  // Whether a frame of this size is staged (the next add_upload uploads it).
  bool staged(uint32_t width, uint32_t height) const { return staged_ == std::pair<uint32_t, uint32_t>{width, height}; }

 private:
  void reserve(size_t bytes);
  const vk::Context& context_;
  VkFormat format_;
  size_t texel_bytes_;
  mutable vk::Buffer staging_;
  mutable std::pair<uint32_t, uint32_t> staged_{0, 0};
};

}  // namespace showroom::effects
