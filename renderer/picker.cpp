// The picker: the surface under one pixel, from a one-pixel render area of the ids pass and the
// depth buffer, unprojected ("Unprojections explained", ../shared/seed/techniques.md).
#include <cstring>

#include "render_frame.h"

namespace showroom {

PickHit Renderer::pick(const GpuScene& gpu, const FrameSettings& params, uint32_t x, uint32_t y) {
  if (x >= uint32_t(params.width) || y >= uint32_t(params.height))
    throw invalid_input("pick at " + std::to_string(x) + "," + std::to_string(y) + " is outside the " +
                                std::to_string(params.width) + "x" + std::to_string(params.height) + " frame");
  FrameSettings p = params;
  p.outputs = {Output::node_id};
  p.color = ColorEncoding::linear_hdr;
  p.format = ImageFormat::exr;
  Frame fr;
  prepare_frame(fr, gpu, p, true);
  FrameGraph& g = *fr.graph;
  g.set_render_area({{int32_t(x), int32_t(y)}, {1, 1}});  // one pixel of work
  if (readback_.size() < 16) readback_ = vk::Buffer(dev_->context(), 16, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  PickHit hit;
  hit.passes = run_frame(fr, [&](VkCommandBuffer cmd) {
    // One texel of each: the depth, then the ids.
    VkBufferImageCopy c{};
    c.imageSubresource = {VK_IMAGE_ASPECT_DEPTH_BIT, 0, 0, 1};
    c.imageOffset = {int32_t(x), int32_t(y), 0};
    c.imageExtent = {1, 1, 1};
    vkCmdCopyImageToBuffer(cmd, g.image(fr.depth)->handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback_.handle(), 1, &c);
    c.bufferOffset = 8;
    c.imageSubresource.aspectMask = VK_IMAGE_ASPECT_COLOR_BIT;
    vkCmdCopyImageToBuffer(cmd, g.image(fr.sources[0])->handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                           readback_.handle(), 1, &c);
  });
  const uint8_t* b = static_cast<const uint8_t*>(readback_.mapped());
  float depth;
  uint32_t ids[2];
  std::memcpy(&depth, b, 4);
  std::memcpy(ids, b + 8, 8);
  if (!(depth > 0.0f) || ids[0] == passes::kNoId) return hit;  // reversed-Z: 0 is the background
  // Unproject the pixel centre through the depth buffer: NDC -> clip -> world, divide by w.
  glm::vec4 ndc((x + 0.5f) / float(params.width) * 2.0f - 1.0f, (y + 0.5f) / float(params.height) * 2.0f - 1.0f, depth, 1.0f);
  glm::dvec4 world = glm::inverse(glm::dmat4(fr.view.proj) * glm::dmat4(fr.view.view)) * glm::dvec4(ndc);
  if (!(std::abs(world.w) > 0.0)) return hit;
  hit.hit = true;
  hit.node = ids[0];
  hit.material = ids[1];
  hit.position = glm::vec3(glm::dvec3(world) / world.w);
  return hit;
}

}  // namespace showroom
