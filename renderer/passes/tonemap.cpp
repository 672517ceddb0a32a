// Exposure and tone mapping (ACES fit, Khronos PBR Neutral, or linear clamp) to sRGB.
#include "passes/passes.h"

namespace showroom::passes {

TonemapPass::TonemapPass(VkDevice device, const SharedLayouts& shared)
    : pass_(device, shared, "tonemap.frag", 1, {kDisplayFormat}) {}

ResourceId TonemapPass::add(FrameGraph& g, const FrameSetup& f, ResourceId hdr) const {
  ResourceId ldr = g.create_image("color", kDisplayFormat);
  g.add_pass(
      "tonemap",
      [&](PassBuilder& b) {
        b.read(hdr);
        b.write_color(ldr, true);
      },
      [this, &f, hdr](VkCommandBuffer cmd, const PassResources& res) { pass_.record(cmd, res, f, {hdr}); });
  return ldr;
}

}  // namespace showroom::passes
