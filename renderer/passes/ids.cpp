// node_id and material_id per pixel: the scene redrawn with an EQUAL depth test against the
// G-buffer's depth. Declared for every frame, it runs only when an id output (or a pick) asks.
#include "passes/passes.h"
#include "vk/pipeline.h"

namespace showroom::passes {

IdsPass::IdsPass(VkDevice device, const SharedLayouts& shared) : device_(device), layout_(shared.scene_pipeline) {
  vk::GraphicsPipelineDesc d;
  d.vertex_shader = "gbuffer.vert";
  d.fragment_shader = "ids.frag";
  d.layout = layout_;
  d.color_formats = {kIdsFormat};
  d.depth_format = kDepthFormat;
  d.scene_vertices = true;
  d.depth_test = true;
  d.depth_write = false;
  d.depth_compare = VK_COMPARE_OP_EQUAL;
  d.dynamic_cull = true;
  pipeline_ = vk::create_graphics_pipeline(device, d);
}

IdsPass::~IdsPass() { vkDestroyPipeline(device_, pipeline_, nullptr); }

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
      [this, &f](VkCommandBuffer cmd, const PassResources&) { draw_scene(cmd, pipeline_, layout_, f, f.opaque_draws); });
  return ids;
}

}  // namespace showroom::passes
