// BLEND materials after the deferred pass: forward-shaded, back to front, depth-tested against
// the G-buffer's depth without writing it.
#include "passes/passes.h"

namespace showroom::passes {

ForwardBlendPass::ForwardBlendPass(VkDevice device, const SharedLayouts& shared)
    : pass_(device, shared, {.fragment_shader = "forward.frag",
                            .color_formats = {kHdrFormat},
                            .depth_write = false,
                            .blend = vk::Blend::premultiplied_over}) {}

void ForwardBlendPass::add(FrameGraph& g, const FrameSetup& f, ResourceId depth, ResourceId hdr) const {
  g.add_pass(
      "forward_blend",
      [&](PassBuilder& b) {
        b.read(depth, Use::depth_read_attachment);
        b.read(hdr, Use::color_attachment);
        b.write_color(hdr, false);
      },
      [this, &f](VkCommandBuffer cmd, const PassResources&) { pass_.record(cmd, f, f.blend_draws); });
}

}  // namespace showroom::passes
