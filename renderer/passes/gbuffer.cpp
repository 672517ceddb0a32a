// The Helix G-buffer: depth, albedo + occlusion, packed normal, material parameters, emission.
#include "passes/passes.h"

namespace showroom::passes {

GBufferPass::GBufferPass(VkDevice device, const SharedLayouts& shared)
    : pass_(device, shared, {.fragment_shader = "gbuffer.frag",
                            .color_formats = {kAlbedoFormat, kNormalFormat, kMaterialFormat, kHdrFormat},
                            .depth_write = true}),
      coat_pass_(device, shared, {.fragment_shader = "gbuffer_coat.frag",
                                 .color_formats = {kAlbedoFormat, kNormalFormat, kMaterialFormat, kHdrFormat, kCoatFormat},
                                 .depth_write = true}) {}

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
  g.add_pass(
      prefix + "gbuffer",
      [&](PassBuilder& b) {
        b.write_depth(t.depth, true, 0.0f);  // reversed-Z: clear to the far plane
        b.write_color(t.albedo, true);
        b.write_color(t.normal, true);
        b.write_color(t.material, true);
        b.write_color(t.emission, true);
        if (coat) b.write_color(t.coat, true);
      },
      [this, &f, view, coat](VkCommandBuffer cmd, const PassResources&) {
        (coat ? coat_pass_ : pass_).record(cmd, f, f.opaque_draws, view);
      });
  return t;
}

}  // namespace showroom::passes
