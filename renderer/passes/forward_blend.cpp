// BLEND and transmissive materials after the deferred pass: forward-shaded, back to front,
// depth-tested against the G-buffer's depth without writing it (passes.h says how glass is drawn).
#include "environment/gpu_environment.h"
#include "passes/passes.h"
#include "vk/pipeline.h"
#include "vk/spirv_reflect.h"

namespace showroom::passes {

namespace {
constexpr VkShaderStageFlags kFragment = VK_SHADER_STAGE_FRAGMENT_BIT;
}

VkDescriptorSetLayout ForwardEnvironment::create_layout(VkDevice device) {
  return vk::create_set_layout(device, {{0, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, kFragment, nullptr},
                                        {1, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, kFragment, nullptr},
                                        {2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, kFragment, nullptr}});
}

ForwardEnvironment ForwardEnvironment::import(FrameGraph& g, const FrameSetup& f) {
  ForwardEnvironment e;
  constexpr VkImageLayout kRead = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
  if (f.environment) {
    e.specular = g.import_image("environment.specular", f.environment->specular(), kRead);
    e.light = g.import_buffer("environment.light", f.environment->light_buffer(), sizeof(gpu::EnvironmentLight));
  } else {
    e.specular = g.import_image("environment.none", *f.black_cube, kRead);
  }
  e.dfg = g.import_image("environment.dfg", *f.dfg, kRead);
  return e;
}

void ForwardEnvironment::read(PassBuilder& b) const {
  b.read(specular);
  b.read(dfg);
  if (light.valid()) b.read(light, Use::storage_read);
}

void ForwardEnvironment::bind(VkCommandBuffer cmd, VkPipelineLayout layout, VkDescriptorSetLayout set_layout, const FrameSetup& f,
                              const PassResources& res) const {
  // Set 2: the environment, or stand-ins the shader does not read (frame.env.x is 0 then).
  VkDescriptorSet set = f.arena->allocate(set_layout);
  write_bindings(f.device, set,
                 {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                 {Binding::sampled(res.view(specular), f.linear_sampler), Binding::sampled(res.view(dfg), f.linear_sampler),
                  Binding::of(light.valid() ? res.buffer(light) : f.environment_fallback)});
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, layout, 2, 1, &set, 0, nullptr);
}

ForwardBlendPass::ForwardBlendPass(VkDevice device, const SharedLayouts& shared)
    : env_layout_(device, ForwardEnvironment::create_layout(device)),
      layout_(device, vk::create_pipeline_layout(device, {shared.frame, shared.material, env_layout_}, 8)),
      pass_(device, shared, {.fragment_shader = "forward.frag",
                            .layout = layout_,
                            .color_formats = {kHdrFormat},
                            .depth_write = false,
                            .blend = vk::Blend::premultiplied_over}),
      tint_(device, shared, {.fragment_shader = "forward_tint.frag",
                            .layout = layout_,
                            .color_formats = {kHdrFormat},
                            .depth_write = false,
                            .blend = vk::Blend::multiply}) {
  vk::check_bindings("forward.frag", 2, {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                                         VK_DESCRIPTOR_TYPE_STORAGE_BUFFER});
}

void ForwardBlendPass::add(FrameGraph& g, const FrameSetup& f, ResourceId depth, ResourceId hdr) const {
  ForwardEnvironment env = ForwardEnvironment::import(g, f);
  g.add_pass(
      "forward_blend",
      [&](PassBuilder& b) {
        b.read(depth, Use::depth_read_attachment);
        b.read(hdr, Use::color_attachment);
        env.read(b);
        b.write_color(hdr, false);
      },
      [this, &f, env](VkCommandBuffer cmd, const PassResources& res) {
        env.bind(cmd, layout_, env_layout_, f, res);
        // Back to front, draw by draw: a glass surface tints what is behind it, then reflects.
        for (uint32_t i : f.blend_draws) {
          if (f.transmissive[i]) tint_.record(cmd, f, {i});
          pass_.record(cmd, f, {i});
        }
      });
}

}  // namespace showroom::passes
