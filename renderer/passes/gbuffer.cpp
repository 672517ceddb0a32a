// The Helix G-buffer: depth, albedo + occlusion, packed normal, material parameters, emission.
#include "passes/passes.h"

namespace showroom::passes {

namespace {
vk::GraphicsPipelineDesc gbuffer_state(bool coat, bool sheen) {
  vk::GraphicsPipelineDesc d{.fragment_shader = coat && sheen ? "gbuffer_coat_sheen.frag"
                                                : coat         ? "gbuffer_coat.frag"
                                                : sheen        ? "gbuffer_sheen.frag"
                                                               : "gbuffer.frag",
                             .color_formats = {kAlbedoFormat, kNormalFormat, kMaterialFormat, kHdrFormat},
                             .depth_write = true};
  if (coat) d.color_formats.push_back(kCoatFormat);
  if (sheen) d.color_formats.push_back(kSheenFormat);
  return d;
}
}  // namespace

GBufferPass::GBufferPass(VkDevice device, const SharedLayouts& shared)
    : passes_{{device, shared, gbuffer_state(false, false)},
              {device, shared, gbuffer_state(true, false)},
              {device, shared, gbuffer_state(false, true)},
              {device, shared, gbuffer_state(true, true)}} {}

GBufferTargets GBufferPass::add(FrameGraph& g, const FrameSetup& f, VkDescriptorSet view, const std::string& prefix) const {
  GBufferTargets t;
  t.depth = g.create_image(prefix + "depth", kDepthFormat);
  t.albedo = g.create_image(prefix + "gbuffer.albedo", kAlbedoFormat);
  t.normal = g.create_image(prefix + "gbuffer.normal", kNormalFormat);
  t.material = g.create_image(prefix + "gbuffer.material", kMaterialFormat);
  t.emission = g.create_image(prefix + "gbuffer.emission", kHdrFormat);
  // The clear coat's target only when a drawn material has a coat (shaders/gbuffer_coat.frag).
  bool coat = f.has_coat && prefix.empty();
  if (coat) t.coat = g.create_image(prefix + "gbuffer.coat", kCoatFormat);
  // The sheen's likewise (shaders/gbuffer_sheen.frag).
  bool sheen = f.has_sheen && prefix.empty();
  if (sheen) t.sheen = g.create_image(prefix + "gbuffer.sheen", kSheenFormat);
  g.add_pass(
      prefix + "gbuffer",
      [&](PassBuilder& b) {
        b.write_depth(t.depth, true, 0.0f);  // reversed-Z: clear to the far plane
        b.write_color(t.albedo, true);
        b.write_color(t.normal, true);
        b.write_color(t.material, true);
        b.write_color(t.emission, true);
        if (coat) b.write_color(t.coat, true);
        if (sheen) b.write_color(t.sheen, true);
      },
      [this, &f, view, coat, sheen](VkCommandBuffer cmd, const PassResources&) {
        passes_[int(coat) | int(sheen) << 1].record(cmd, f, f.opaque_draws, view);
      });
  return t;
}

}  // namespace showroom::passes
