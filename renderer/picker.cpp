// The pickers: the surface under one pixel, from a one-pixel render area of the ids pass and the
// depth buffer, unprojected (David Lenaerts, "Unprojections Explained", Der Schmale); or by a
// camera ray traced against the scene's BVH (traced_pick.h), which needs no render.
#include <cmath>
#include <cstring>
#include <limits>

#include "camera.h"
#include "render_frame.h"
#include "traced_pick.h"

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

namespace showroom {

int pick_variant(const scene::Scene& scene, const FrameSettings& settings) {
  int variant = -1;
  if (!settings.variant.empty() && (variant = scene.variant_index(settings.variant)) < 0)
    throw invalid_input("the scene has no variant " + quote(settings.variant));
  return variant;
}

TracedPick trace_pick(const GpuScene& gpu, const FrameSettings& settings, uint32_t x, uint32_t y) {
  return trace_pick(gpu.scene(), gpu.ray_scene(pick_variant(gpu.scene(), settings)), settings, x, y);
}

TracedPick trace_pick(const scene::Scene& scene, const reference::RayScene& rays, const FrameSettings& settings, uint32_t x,
                      uint32_t y) {
  if (x >= uint32_t(settings.width) || y >= uint32_t(settings.height))
    throw invalid_input("pick at " + std::to_string(x) + "," + std::to_string(y) + " is outside the " +
                        std::to_string(settings.width) + "x" + std::to_string(settings.height) + " frame");
  const int variant = pick_variant(scene, settings);
  View v = make_view(scene, settings);
  // The pixel centre's ray, from the near plane (reversed-Z depth 1) towards depth 0.5, in double
  // precision: the same NDC the GPU picker unprojects.
  glm::dmat4 inv = glm::inverse(glm::dmat4(v.proj) * glm::dmat4(v.view));
  glm::dvec2 ndc((x + 0.5) / double(settings.width) * 2.0 - 1.0, (y + 0.5) / double(settings.height) * 2.0 - 1.0);
  auto at_depth = [&](double z) {
    glm::dvec4 p = inv * glm::dvec4(ndc, z, 1.0);
    return glm::dvec3(p) / p.w;
  };
  glm::dvec3 origin = at_depth(1.0), mid = at_depth(0.5);
  glm::dvec3 dir = mid - origin;
  double len = glm::length(dir);
  TracedPick out;
  if (!(len > 0.0) || !std::isfinite(len)) return out;
  dir /= len;
  // Only what lies before the far plane is drawn (an infinite far plane: everything).
  double tfar = std::numeric_limits<double>::infinity();
  if (v.zfar > 0.0f) {
    glm::dvec3 far = at_depth(0.0);
    if (std::isfinite(far.x + far.y + far.z)) tfar = glm::length(far - origin);
  }
  auto hit = rays.intersect(glm::vec3(origin), glm::vec3(dir), 0.0f, float(std::min(tfar, 3.0e38)));
  if (!hit) return out;
  out.hit = true;
  if (hit->draw < scene.draws.size()) {
    out.node = scene.draws[hit->draw].node;
    out.material = scene.material_of(scene.draws[hit->draw], variant);
  }
  out.position = glm::vec3(origin + dir * double(hit->t));
  out.normal = hit->normal;
  return out;
}

}  // namespace showroom
