// BLEND materials after the deferred pass: forward-shaded, back to front, depth-tested against
// the G-buffer's depth without writing it.
#include "passes/passes.h"
#include "vk/pipeline.h"

namespace showroom::passes {

ForwardBlendPass::ForwardBlendPass(VkDevice device, const SharedLayouts& shared)
    : device_(device), layout_(shared.scene_pipeline) {
  vk::GraphicsPipelineDesc d;
  d.vertex_shader = "gbuffer.vert";
  d.fragment_shader = "forward.frag";
  d.layout = layout_;
  d.color_formats = {kHdrFormat};
  d.depth_format = kDepthFormat;
  d.scene_vertices = true;
  d.depth_test = true;
  d.depth_write = false;
  d.blend = vk::Blend::premultiplied_over;
  d.dynamic_cull = true;
  pipeline_ = vk::create_graphics_pipeline(device, d);
}

ForwardBlendPass::~ForwardBlendPass() { vkDestroyPipeline(device_, pipeline_, nullptr); }

void ForwardBlendPass::add(FrameGraph& g, const FrameSetup& f, ResourceId depth, ResourceId hdr) const {
  g.add_pass(
      "forward_blend",
      [&](PassBuilder& b) {
        b.read(depth, Use::depth_read_attachment);
        b.read(hdr, Use::color_attachment);
        b.write_color(hdr, false);
      },
      [this, &f](VkCommandBuffer cmd, const PassResources&) { draw_scene(cmd, pipeline_, layout_, f, f.blend_draws); });
}

}  // namespace showroom::passes
