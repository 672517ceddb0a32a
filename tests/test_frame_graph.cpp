// Culling decisions of the frame graph, without a device.
#include <gtest/gtest.h>

#include <algorithm>
#include <stdexcept>
#include <type_traits>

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

// Aliasing placement: blocks alive at the same time never overlap in memory; blocks whose
// lifetimes are disjoint share it.
TEST(FrameGraph, AliasedPlacementSharesOnlyDisjointLifetimes) {
  VkDeviceSize heap = 0;
  // a [0,1] and b [2,3] are disjoint: same offset. c [1,2] overlaps both: placed after them.
  std::vector<MemoryBlock> blocks = {{1000, 256, 0, 1}, {1000, 256, 2, 3}, {500, 256, 1, 2}};
  auto off = place_aliased(blocks, heap);
  EXPECT_EQ(off[0], off[1]);
  EXPECT_GE(off[2], 1000u);
  EXPECT_EQ(off[2] % 256, 0u);
  EXPECT_EQ(heap, off[2] + 500);

  // Random lifetimes and sizes: check the invariant and that aliasing never costs memory.
  uint32_t seed = 12345;
  auto next = [&] { return seed = seed * 1664525u + 1013904223u; };
  for (int round = 0; round < 50; ++round) {
    std::vector<MemoryBlock> bs;
    VkDeviceSize sum = 0;
    for (int i = 0; i < 12; ++i) {
      MemoryBlock b;
      b.size = 64 + next() % 4096;
      b.alignment = VkDeviceSize(1) << (next() % 9);
      b.first = next() % 8;
      b.last = b.first + next() % 4;
      sum += b.size + b.alignment;
      bs.push_back(b);
    }
    auto o = place_aliased(bs, heap);
    EXPECT_LE(heap, sum);
    for (size_t a = 0; a < bs.size(); ++a) {
      EXPECT_EQ(o[a] % bs[a].alignment, 0u);
      EXPECT_LE(o[a] + bs[a].size, heap);
      for (size_t b = a + 1; b < bs.size(); ++b) {
        bool time = bs[a].first <= bs[b].last && bs[b].first <= bs[a].last;
        bool mem = o[a] < o[b] + bs[b].size && o[b] < o[a] + bs[a].size;
        EXPECT_FALSE(time && mem) << "round " << round << ": " << a << " and " << b;
      }
    }
  }
}

// A buffer is a kind of its own: an image's id does not bind as one (a compile error), and a
// blackboard entry becomes one only if it is one.
TEST(FrameGraph, BuffersAreTheirOwnKindOfHandle) {
  static_assert(!std::is_convertible_v<ResourceId, BufferId>);
  static_assert(std::is_convertible_v<BufferId, ResourceId>);  // reads, writes and the blackboard take either
  FrameGraph g(64, 64);
  ResourceId image = g.create_image("image", VK_FORMAT_R8G8B8A8_UNORM);
  BufferId buffer = g.create_buffer("buffer", 64);
  ResourceId on_board = buffer;
  EXPECT_EQ(g.as_buffer(on_board), buffer);
  EXPECT_THROW(g.as_buffer(image), std::logic_error);
  EXPECT_THROW(g.as_buffer(ResourceId{}), std::logic_error);
}
