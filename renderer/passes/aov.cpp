// The AOVs that need a shader: linear depth and world position rebuilt from the depth buffer
// (no position target in the G-buffer), and the decoded world normal. The others are G-buffer or
// lighting images read back as they are.
#include "passes/passes.h"

namespace showroom::passes {

AovPasses::AovPasses(VkDevice device, const SharedLayouts& shared)
    : depth_(device, shared, "aov_depth.frag", 1, {kAovDepthFormat}),
      position_(device, shared, "aov_position.frag", 1, {kAovVectorFormat}),
      normal_(device, shared, "aov_normal.frag", 2, {kAovVectorFormat}) {}

namespace {
ResourceId add_one(FrameGraph& g, const FrameSetup& f, const FullscreenPass& pass, const char* name, VkFormat format,
                   std::vector<ResourceId> inputs) {
  ResourceId out = g.create_image(name, format);
  g.add_pass(
      name,
      [&](PassBuilder& b) {
        for (ResourceId r : inputs) b.read(r);
        b.write_color(out, true);
      },
      [&pass, &f, inputs](VkCommandBuffer cmd, const PassResources& res) { pass.record(cmd, res, f, inputs); });
  return out;
}
}  // namespace

AovTargets AovPasses::add(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb) const {
  AovTargets t;
  t.depth = add_one(g, f, depth_, "aov.depth", kAovDepthFormat, {gb.depth});
  t.position = add_one(g, f, position_, "aov.position", kAovVectorFormat, {gb.depth});
  t.normal = add_one(g, f, normal_, "aov.normal", kAovVectorFormat, {gb.depth, gb.normal});
  return t;
}

}  // namespace showroom::passes
