// The stage floor under the scene, drawn into the G-buffer (shaders/stage.frag).
#include "passes/passes.h"

namespace showroom::passes {

StagePass::StagePass(VkDevice device, const SharedLayouts& shared)
    : pass_(device, shared, "stage.frag", 0, {kAlbedoFormat, kNormalFormat, kMaterialFormat, kHdrFormat},
            FullscreenPass::Filter::point, kDepthFormat) {}

void StagePass::add(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb) const {
  g.add_pass(
      "stage",
      [&](PassBuilder& b) {
        // Drawn over the scene's G-buffer where the disc is nearer: what is there is kept.
        for (ResourceId r : {gb.albedo, gb.normal, gb.material, gb.emission}) {
          b.read(r, Use::color_attachment);
          b.write_color(r, false);
        }
        b.read(gb.depth, Use::depth_attachment);
        b.write_depth(gb.depth, false, 0.0f);
      },
      [this, &f](VkCommandBuffer cmd, const PassResources&) { pass_.record_views(cmd, f, {}); });
}

}  // namespace showroom::passes
