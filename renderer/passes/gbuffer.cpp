// The Helix G-buffer: depth, albedo + occlusion, packed normal, material parameters, emission.
#include "passes/passes.h"

namespace showroom::passes {

GBufferPass::GBufferPass(VkDevice device, const SharedLayouts& shared)
    : pass_(device, shared, {.fragment_shader = "gbuffer.frag",
                            .color_formats = {kAlbedoFormat, kNormalFormat, kMaterialFormat, kHdrFormat},
                            .depth_write = true}) {}

GBufferTargets GBufferPass::add(FrameGraph& g, const FrameSetup& f) const {
  GBufferTargets t;
  t.depth = g.create_image("depth", kDepthFormat);
  t.albedo = g.create_image("gbuffer.albedo", kAlbedoFormat);
  t.normal = g.create_image("gbuffer.normal", kNormalFormat);
  t.material = g.create_image("gbuffer.material", kMaterialFormat);
  t.emission = g.create_image("gbuffer.emission", kHdrFormat);
  g.add_pass(
      "gbuffer",
      [&](PassBuilder& b) {
        b.write_depth(t.depth, true, 0.0f);  // reversed-Z: clear to the far plane
        b.write_color(t.albedo, true);
        b.write_color(t.normal, true);
        b.write_color(t.material, true);
        b.write_color(t.emission, true);
      },
      [this, &f](VkCommandBuffer cmd, const PassResources&) { pass_.record(cmd, f, f.opaque_draws); });
  return t;
}

}  // namespace showroom::passes
