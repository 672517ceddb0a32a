// Deferred lighting: every light and the studio ambient, into diffuse and specular HDR targets.
#include "passes/passes.h"

namespace showroom::passes {

LightingPass::LightingPass(VkDevice device, const SharedLayouts& shared)
    : pass_(device, shared, "lighting.frag", 4, {kHdrFormat, kHdrFormat}) {}

LightTargets LightingPass::add(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb) const {
  LightTargets t;
  t.diffuse = g.create_image("light.diffuse", kHdrFormat);
  t.specular = g.create_image("light.specular", kHdrFormat);
  std::vector<ResourceId> inputs{gb.depth, gb.albedo, gb.normal, gb.material};
  g.add_pass(
      "lighting",
      [&](PassBuilder& b) {
        for (ResourceId r : inputs) b.read(r);
        b.write_color(t.diffuse, true);
        b.write_color(t.specular, true);
      },
      [this, &f, inputs](VkCommandBuffer cmd, const PassResources& res) { pass_.record(cmd, res, f, inputs); });
  return t;
}

}  // namespace showroom::passes
