// Deferred lighting: every light and the studio ambient, into diffuse and specular HDR targets,
// or with combine's sum straight into the HDR image.
#include "passes/passes.h"

namespace showroom::passes {

namespace {
constexpr uint32_t kLightingInputs = 13;  // shaders/include/lighting.glsl's bindings
}  // namespace

LightingPass::LightingPass(VkDevice device, const SharedLayouts& shared) : device_(device), shared_(shared) {
  // The default frame's (a floor, the gradient backdrop, a display image), so that the first
  // frame does not wait for it.
  variant(SR_FEATURE_STAGE | SR_FEATURE_DISPLAY, true);
}

const FullscreenPass& LightingPass::variant(uint32_t features, bool combined) const {
  auto& v = variants_[{features, combined}];
  if (!v) {
    VkFormat combined_format = (features & SR_FEATURE_DISPLAY) ? kDisplayFormat : kHdrFormat;
    std::vector<VkFormat> outputs = combined ? std::vector<VkFormat>{combined_format} : std::vector<VkFormat>{kHdrFormat, kHdrFormat};
    v = std::make_unique<FullscreenPass>(device_, shared_, combined ? "lighting_combined.frag" : "lighting.frag",
                                         kLightingInputs + (combined ? 1 : 0), outputs, FullscreenPass::Filter::point,
                                         VK_FORMAT_UNDEFINED,
                                         // the DFG table, and the combined form's backdrop image (as combine.frag), linearly
                                         1u << 10 | (combined ? 1u << kLightingInputs : 0u),
                                         FullscreenPass::Pixels::geometry,  // nothing is lit where nothing was drawn: the clear
                                         vk::SpecConstants{{SR_FEATURES_CONSTANT_ID, features}});
  }
  return *v;
}

uint32_t LightingPass::features(const FrameSetup& f, bool ao_half) {
  const gpu::FrameUniforms& c = f.constants;
  uint32_t b = 0;
  if (c.ambient_ground.w > 0.5f) b |= SR_FEATURE_COAT;
  if (c.shading.y == 1) b |= SR_FEATURE_SHEEN;
  if ((c.counts.w & 3) == SR_STAGE_CATCHER) b |= SR_FEATURE_CATCHER;
  if (c.ambient_sky.w > 0.5f) b |= SR_FEATURE_AMBIENT_MAPS;
  if (c.shading.x == SR_SPECULAR_BLINN_PHONG) b |= SR_FEATURE_BLINN_PHONG;
  for (const scene::Light& l : f.lights)
    if (l.type != scene::LightType::directional) b |= SR_FEATURE_LOCAL_LIGHTS;
  if (ao_half) b |= SR_FEATURE_AO_HALF;
  return b;
}

std::vector<ResourceId> LightingPass::inputs(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb, ResourceId ao,
                                             ShadowTargets shadow, LightTargets ambient) const {
  ResourceId white;
  auto or_white = [&](ResourceId id) {
    if (!id.valid() && !white.valid()) white = g.import_image("white", *f.white, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
    return id.valid() ? id : white;
  };
  return {gb.depth, gb.albedo, gb.normal, gb.material, or_white(ao), or_white(shadow.visibility),
          or_white(ambient.diffuse), or_white(ambient.specular), or_white(gb.coat), or_white(gb.sheen),
          g.import_image("environment.dfg", *f.dfg, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL), or_white(shadow.thickness),
          gb.emission};
}

namespace {
// The pass's declaration and recording, both forms: `writes` are its colour targets; `pipeline`
// gives the variant for the lighting's features (LightingPass::features), which the form adds to.
void add_lighting_pass(FrameGraph& g, const FrameSetup& f, const std::vector<ResourceId>& inputs,
                       const std::vector<ResourceId>& writes, std::function<const FullscreenPass&(uint32_t features)> pipeline) {
  g.add_pass(
      "lighting",
      [&](PassBuilder& b) {
        b.read(inputs[0], Use::depth_test_sampled);
        for (size_t i = 1; i < inputs.size(); ++i) b.read(inputs[i]);
        for (ResourceId w : writes) b.write_color(w, true);
      },
      [&f, inputs, pipeline, w = g.width(), h = g.height()](VkCommandBuffer cmd, const PassResources& res) {
        // The variant is chosen here, once the effects have set the frame's constants.
        const vk::Image& ao = res.image(inputs[4]);
        bool ao_half = !(ao.width() == w && ao.height() == h) && !(ao.width() == 1 && ao.height() == 1);
        pipeline(LightingPass::features(f, ao_half)).record(cmd, res, f, inputs);
      });
}
}  // namespace

LightTargets LightingPass::add(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb, ResourceId ao,
                               ShadowTargets shadow, LightTargets ambient) const {
  LightTargets t;
  t.diffuse = g.create_image("light.diffuse", kHdrFormat);
  t.specular = g.create_image("light.specular", kHdrFormat);
  add_lighting_pass(g, f, inputs(g, f, gb, ao, shadow, ambient), {t.diffuse, t.specular},
                    [this](uint32_t features) -> const FullscreenPass& { return variant(features, false); });
  return t;
}

ResourceId LightingPass::add_combined(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb, ResourceId ao,
                                      ShadowTargets shadow, LightTargets ambient, ResourceId backdrop, bool display) const {
  ResourceId hdr = display ? g.create_image("color", kDisplayFormat) : g.create_image("hdr", kHdrFormat);
  std::vector<ResourceId> in = inputs(g, f, gb, ao, shadow, ambient);
  in.push_back(backdrop);
  add_lighting_pass(g, f, in, {hdr}, [this, &f, display](uint32_t features) -> const FullscreenPass& {
    return variant(features | CombinePass::features(f) | (display ? SR_FEATURE_DISPLAY : 0), true);
  });
  return hdr;
}

}  // namespace showroom::passes

namespace showroom::passes {

namespace {
struct FillPush {
  float value[4];
  int32_t extent[4];
};
}  // namespace

ConstantPass::ConstantPass(VkDevice device, const SharedLayouts& shared)
    : pass_(device, shared, "fill_r32f.comp", {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE}, sizeof(FillPush)) {}

ResourceId ConstantPass::add(FrameGraph& g, const FrameSetup& f, const std::string& name, float value) const {
  ResourceId out = g.create_image(name, VK_FORMAT_R32_SFLOAT);
  FillPush push{{value, 0, 0, 0}, {int32_t(g.width()), int32_t(g.height()), 0, 0}};
  uint32_t gx = (g.width() + 7) / 8, gy = (g.height() + 7) / 8;
  g.add_pass(
      name, [&](PassBuilder& b) { b.write(out, Use::storage_write); },
      [this, &f, out, push, gx, gy](VkCommandBuffer cmd, const PassResources& res) {
        pass_.dispatch(cmd, f, {Binding::storage(res.view(out))}, &push, gx, gy);
      },
      PassKind::compute);
  return out;
}

}  // namespace showroom::passes
