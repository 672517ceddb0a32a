// diffuse * albedo + specular + emission, and the studio backdrop behind the scene.
#include "passes/passes.h"

namespace showroom::passes {

CombinePass::CombinePass(VkDevice device, const SharedLayouts& shared)
    : pass_(device, shared, "combine.frag", 6, {kHdrFormat}) {}

ResourceId CombinePass::add(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb, const LightTargets& light) const {
  ResourceId hdr = g.create_image("hdr", kHdrFormat);
  std::vector<ResourceId> inputs{gb.depth, gb.albedo, gb.material, gb.emission, light.diffuse, light.specular};
  g.add_pass(
      "combine",
      [&](PassBuilder& b) {
        for (ResourceId r : inputs) b.read(r);
        b.write_color(hdr, true);
      },
      [this, &f, inputs](VkCommandBuffer cmd, const PassResources& res) { pass_.record(cmd, res, f, inputs); });
  return hdr;
}

}  // namespace showroom::passes
