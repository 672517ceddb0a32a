// node_id and material_id per pixel: the scene redrawn with an EQUAL depth test against the
// G-buffer's depth. Declared for every frame, it runs only when an id output (or a pick) asks.
#include "passes/passes.h"

namespace showroom::passes {

IdsPass::IdsPass(VkDevice device, const SharedLayouts& shared)
    : pass_(device, shared, {.fragment_shader = "ids.frag",
                            .color_formats = {kIdsFormat},
                            .depth_write = false,
                            .depth_compare = VK_COMPARE_OP_EQUAL}) {}

ResourceId IdsPass::add(FrameGraph& g, const FrameSetup& f, ResourceId depth) const {
  ResourceId ids = g.create_image("ids", kIdsFormat);
  g.add_pass(
      "ids",
      [&](PassBuilder& b) {
        b.read(depth, Use::depth_read_attachment);
        VkClearColorValue none{};
        none.uint32[0] = none.uint32[1] = kNoId;  // background
        b.write_color(ids, true, none);
      },
      [this, &f](VkCommandBuffer cmd, const PassResources&) { pass_.record(cmd, f, f.opaque_draws); });
  return ids;
}

}  // namespace showroom::passes
