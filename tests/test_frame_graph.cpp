// Culling decisions of the frame graph, without a device.
#include <gtest/gtest.h>

#include <algorithm>

#include "frame_graph.h"

using namespace showroom;

namespace {
// The deferred path's shape: gbuffer -> lighting -> combine -> [forward] -> tonemap.
struct Deferred {
  FrameGraph g{64, 64};
  ResourceId depth, albedo, diffuse, hdr, color;
  explicit Deferred(bool blend) {
    depth = g.create_image("depth", VK_FORMAT_D32_SFLOAT);
    albedo = g.create_image("albedo", VK_FORMAT_R8G8B8A8_SRGB);
    diffuse = g.create_image("diffuse", VK_FORMAT_R16G16B16A16_SFLOAT);
    hdr = g.create_image("hdr", VK_FORMAT_R16G16B16A16_SFLOAT);
    color = g.create_image("color", VK_FORMAT_R8G8B8A8_SRGB);
    auto none = [](VkCommandBuffer, const PassResources&) {};
    g.add_pass("gbuffer", [&](PassBuilder& b) { b.write_depth(depth, true, 0.0f), b.write_color(albedo, true); }, none);
    g.add_pass("lighting", [&](PassBuilder& b) { b.read(depth), b.read(albedo), b.write_color(diffuse, true); }, none);
    g.add_pass("combine", [&](PassBuilder& b) { b.read(albedo), b.read(diffuse), b.write_color(hdr, true); }, none);
    if (blend)
      g.add_pass("forward_blend", [&](PassBuilder& b) {
        b.read(depth, Use::depth_read_attachment), b.read(hdr, Use::color_attachment), b.write_color(hdr, false);
      }, none);
    g.add_pass("tonemap", [&](PassBuilder& b) { b.read(hdr), b.write_color(color, true); }, none);
  }
  std::vector<std::string> run(std::vector<ResourceId> outputs) {
    for (auto o : outputs) g.add_output(o);
    g.compile();
    return g.executed_pass_names();
  }
};
using Names = std::vector<std::string>;
}  // namespace

TEST(FrameGraph, ColorRunsEverything) {
  Deferred d(false);
  EXPECT_EQ(d.run({d.color}), (Names{"gbuffer", "lighting", "combine", "tonemap"}));
}

TEST(FrameGraph, BlendPassRunsOnlyWhenDeclared) {
  Deferred d(true);
  EXPECT_EQ(d.run({d.color}), (Names{"gbuffer", "lighting", "combine", "forward_blend", "tonemap"}));
}

TEST(FrameGraph, HdrOutputCullsTonemap) {
  Deferred d(true);
  EXPECT_EQ(d.run({d.hdr}), (Names{"gbuffer", "lighting", "combine", "forward_blend"}));
  auto& passes = d.g.passes();
  auto tm = std::find_if(passes.begin(), passes.end(), [](auto& p) { return p.name == "tonemap"; });
  ASSERT_NE(tm, passes.end());
  EXPECT_TRUE(tm->culled);
  EXPECT_NE(tm->why.find("color"), std::string::npos);
  EXPECT_FALSE(d.g.resource_live(d.color));
}

TEST(FrameGraph, DepthAloneNeedsOnlyTheGBuffer) {
  Deferred d(true);
  EXPECT_EQ(d.run({d.depth}), (Names{"gbuffer"}));
  EXPECT_FALSE(d.g.resource_live(d.hdr));
  EXPECT_FALSE(d.g.resource_live(d.diffuse));
}

TEST(FrameGraph, LightingOutputCullsCombine) {
  Deferred d(false);
  EXPECT_EQ(d.run({d.diffuse}), (Names{"gbuffer", "lighting"}));
}

TEST(FrameGraph, SeveralOutputs) {
  Deferred d(false);
  EXPECT_EQ(d.run({d.depth, d.color}), (Names{"gbuffer", "lighting", "combine", "tonemap"}));
}

TEST(FrameGraph, ReadingAnUnwrittenImageIsADeclarationError) {
  FrameGraph g(8, 8);
  ResourceId a = g.create_image("a", VK_FORMAT_R8G8B8A8_UNORM);
  ResourceId b = g.create_image("b", VK_FORMAT_R8G8B8A8_UNORM);
  g.add_pass("reads a", [&](PassBuilder& p) { p.read(a), p.write_color(b, true); }, [](VkCommandBuffer, const PassResources&) {});
  g.add_output(b);
  EXPECT_THROW(g.compile(), std::logic_error);
}
