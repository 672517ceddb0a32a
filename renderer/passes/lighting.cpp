// Deferred lighting: every light and the studio ambient, into diffuse and specular HDR targets.
#include "passes/passes.h"

namespace showroom::passes {

LightingPass::LightingPass(VkDevice device, const SharedLayouts& shared)
    : pass_(device, shared, "lighting.frag", 11, {kHdrFormat, kHdrFormat}, FullscreenPass::Filter::point, VK_FORMAT_UNDEFINED,
            1u << 10) {}  // the DFG table, linearly

LightTargets LightingPass::add(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb, ResourceId ao,
                               ResourceId shadow, LightTargets ambient) const {
  LightTargets t;
  t.diffuse = g.create_image("light.diffuse", kHdrFormat);
  t.specular = g.create_image("light.specular", kHdrFormat);
  ResourceId white = 0;
  auto or_white = [&](ResourceId id) {
    if (!id && !white) white = g.import_image("white", *f.white, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
    return id ? id : white;
  };
  std::vector<ResourceId> inputs{gb.depth, gb.albedo, gb.normal, gb.material, or_white(ao), or_white(shadow),
                                 or_white(ambient.diffuse), or_white(ambient.specular), or_white(gb.coat), or_white(gb.sheen),
                                 g.import_image("environment.dfg", *f.dfg, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL)};
  g.add_pass(
      "lighting",
      [&](PassBuilder& b) {
        for (ResourceId r : inputs) b.read(r);
        b.write_color(t.diffuse, true);
        b.write_color(t.specular, true);
      },
      [this, &f, inputs](VkCommandBuffer cmd, const PassResources& res) { pass_.record(cmd, res, f, inputs); });
  return t;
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
