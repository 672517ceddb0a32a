// diffuse * albedo + specular + emission, and the studio backdrop behind the scene.
#include "environment/gpu_environment.h"
#include "passes/passes.h"

namespace showroom::passes {

CombinePass::CombinePass(VkDevice device, const SharedLayouts& shared) : device_(device), shared_(shared) {
  variant(SR_FEATURE_STAGE | SR_FEATURE_DISPLAY);  // the default frame's (a floor, the gradient backdrop, a display image)
}

const CombinePass::Variant& CombinePass::variant(uint32_t features) const {
  auto& v = variants_[features];
  if (!v) {
    auto make = [&](FullscreenPass::Pixels pixels) {
      VkFormat format = (features & SR_FEATURE_DISPLAY) ? kDisplayFormat : kHdrFormat;
      return FullscreenPass(device_, shared_, "combine.frag", 7, {format}, FullscreenPass::Filter::point, VK_FORMAT_UNDEFINED,
                            1u << 6, pixels, vk::SpecConstants{{SR_FEATURES_CONSTANT_ID, features}});
    };
    v = std::make_unique<Variant>(Variant{make(FullscreenPass::Pixels::geometry), make(FullscreenPass::Pixels::background)});
  }
  return *v;
}

uint32_t CombinePass::features(const FrameSetup& f) {
  const gpu::FrameUniforms& c = f.constants;
  uint32_t b = 0;
  if ((c.counts.w & 3) != SR_STAGE_NONE) b |= SR_FEATURE_STAGE;
  if ((c.counts.w & 3) == SR_STAGE_CATCHER) b |= SR_FEATURE_CATCHER;
  if ((c.counts.w & SR_STAGE_ALPHA) != 0) b |= SR_FEATURE_ALPHA;
  if (int(c.env.w) == SR_BACKGROUND_ENV) b |= SR_FEATURE_ENV_BACKDROP;
  // The studio sweep shades the stage's plane with the lights (brdf.glsl's unshadowed_stage).
  return b | LightingPass::light_features(f);
}

ResourceId CombinePass::backdrop_source(FrameGraph& g, const FrameSetup& f) const {
  bool env_backdrop = f.environment && int(f.constants.env.w) == SR_BACKGROUND_ENV;
  return env_backdrop ? g.import_image("environment.source", f.environment->source(), VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL)
                      : g.import_image("white", *f.white, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
}

ResourceId CombinePass::add(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb, const LightTargets& light) const {
  ResourceId hdr = g.create_image("hdr", kHdrFormat);
  std::vector<ResourceId> inputs{gb.depth, gb.albedo, gb.material, gb.emission, light.diffuse, light.specular, backdrop_source(g, f)};
  g.add_pass(
      "combine",
      [&](PassBuilder& b) {
        b.read(gb.depth, Use::depth_test_sampled);
        for (size_t i = 1; i < inputs.size(); ++i) b.read(inputs[i]);
        b.write_color(hdr, true);
      },
      [this, &f, inputs](VkCommandBuffer cmd, const PassResources& res) {
        const Variant& v = variant(features(f));  // once the effects have set the frame's constants
        v.surfaces.record(cmd, res, f, inputs);
        v.backdrop.record(cmd, res, f, inputs);
      });
  return hdr;
}

void CombinePass::add_backdrop(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb, ResourceId target, bool display) const {
  // The backdrop reads only the depth (its test) and its source; the surface inputs it never
  // reads are bound to the white texel.
  ResourceId white = g.import_image("white", *f.white, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
  std::vector<ResourceId> inputs{gb.depth, white, white, white, white, white, backdrop_source(g, f)};
  g.add_pass(
      "combine",
      [&](PassBuilder& b) {
        b.read(gb.depth, Use::depth_test_sampled);
        b.read(white);
        b.read(inputs.back());
        b.read(target, Use::color_attachment);
        b.write_color(target, false);
      },
      [this, &f, inputs, display](VkCommandBuffer cmd, const PassResources& res) {
        variant(features(f) | (display ? SR_FEATURE_DISPLAY : 0)).backdrop.record(cmd, res, f, inputs);
      });
}

}  // namespace showroom::passes
