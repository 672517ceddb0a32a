// diffuse * albedo + specular + emission, and the studio backdrop behind the scene.
#include "environment/gpu_environment.h"
#include "passes/passes.h"

namespace showroom::passes {

CombinePass::CombinePass(VkDevice device, const SharedLayouts& shared)
    : pass_(device, shared, "combine.frag", 7, {kHdrFormat}, FullscreenPass::Filter::point, VK_FORMAT_UNDEFINED, 1u << 6) {}

ResourceId CombinePass::add(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb, const LightTargets& light) const {
  ResourceId hdr = g.create_image("hdr", kHdrFormat);
  bool env_backdrop = f.environment && int(f.constants.env.w) == SR_BACKGROUND_ENV;
  ResourceId env = env_backdrop ? g.import_image("environment.source", f.environment->source(), VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL)
                                : g.import_image("white", *f.white, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
  std::vector<ResourceId> inputs{gb.depth, gb.albedo, gb.material, gb.emission, light.diffuse, light.specular, env};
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
