// The frame graph on a real device (lavapipe, validation on): images relative to the frame and
// absolute, mip chains with per-mip barriers, array layers, compute and transfer passes, buffers,
// history across frames, imported images and a render area per pass. Each case reads its result
// back and checks the values.
#include <gtest/gtest.h>

#include <cmath>
#include <glm/gtc/packing.hpp>

#include "camera.h"
#include "frame_graph.h"
#include "gltf_builder.h"
#include "graph_pool.h"
#include "passes/passes.h"
#include "scene/gltf_import.h"
#include "validated_renderer.h"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>

using namespace showroom;

namespace {
constexpr VkFormat kHdr = VK_FORMAT_R16G16B16A16_SFLOAT;

struct Harness {
  DeviceResources& dev = test::renderer().device();
  passes::FrameSetup f = dev.frame_setup();
  GraphPool pool{dev.context()};
  passes::ComputePass fill{dev.device(), dev.layouts(), "fill.comp", {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE}, 32};
  passes::FullscreenPass resample{dev.device(), dev.layouts(), "downsample.frag", 1, {kHdr}, passes::FullscreenPass::Filter::linear};
  struct Push {
    float color[4];
    int32_t extent[4];
  };
  // A compute pass that fills `id` (mip `mip`) with a colour, or with the gradient variant.
  void add_fill(FrameGraph& g, ResourceId id, std::array<float, 4> c, bool gradient = false, uint32_t mip = 0) {
    g.add_pass(
        "fill", [&](PassBuilder& b) { b.write(id, Use::storage_write, {mip, 1, 0, 1}); },
        [this, id, c, gradient, mip](VkCommandBuffer cmd, const PassResources& res) {
          const vk::Image& img = res.image(id);
          Push p{{c[0], c[1], c[2], c[3]}, {int(img.width(mip)), int(img.height(mip)), 0, 0}};
          fill.dispatch(cmd, f, {passes::Binding::storage(res.view(id, {mip, 1, 0, 1}))}, &p, (img.width(mip) + 7) / 8,
                        (img.height(mip) + 7) / 8, 1, gradient ? vk::SpecConstants{{0, 1}} : vk::SpecConstants{});
        },
        PassKind::compute);
  }
  // A graphics pass that resamples `src` (one mip and layer) into `dst`.
  void add_resample(FrameGraph& g, const std::string& name, ResourceId src, vk::Subresource from, ResourceId dst,
                    vk::Subresource to = {0, 1, 0, 1}) {
    g.add_pass(
        name,
        [&](PassBuilder& b) {
          b.read(src, Use::sampled, from);
          b.write_color(dst, true, {}, to);
        },
        [this, src, from](VkCommandBuffer cmd, const PassResources& res) {
          resample.record_views(cmd, f, {res.view(src, from, VK_IMAGE_VIEW_TYPE_2D)});
        });
  }
  // Compiles, plans and runs `g`; then `after` records copies of its outputs (TRANSFER_SRC).
  void run(FrameGraph& g, const std::function<void(VkCommandBuffer)>& after = {}) {
    g.compile();
    MemoryPlan plan = g.plan_memory(dev.context());
    dev.arena().reset();
    vk::submit_and_wait(dev.context(), dev.command_pool(), [&](VkCommandBuffer cmd) {
      g.execute(plan, cmd, pool, VK_NULL_HANDLE, 0);
      if (after) after(cmd);
    });
  }
  // RGBA of every texel of one mip and layer of an HDR output, as floats.
  std::vector<glm::vec4> read(FrameGraph& g, ResourceId id, uint32_t mip = 0, uint32_t layer = 0) {
    const vk::Image& img = *g.image(id);
    uint32_t w = img.width(mip), h = img.height(mip);
    vk::Buffer host(dev.context(), VkDeviceSize(w) * h * 8, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
    vk::submit_and_wait(dev.context(), dev.command_pool(), [&](VkCommandBuffer cmd) {
      VkBufferImageCopy c{};
      c.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, mip, layer, 1};
      c.imageExtent = {w, h, 1};
      vkCmdCopyImageToBuffer(cmd, img.handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, host.handle(), 1, &c);
    });
    std::vector<glm::vec4> out(size_t(w) * h);
    const uint16_t* s = static_cast<const uint16_t*>(host.mapped());
    for (size_t i = 0; i < out.size(); ++i)
      out[i] = {glm::unpackHalf1x16(s[i * 4]), glm::unpackHalf1x16(s[i * 4 + 1]), glm::unpackHalf1x16(s[i * 4 + 2]),
                glm::unpackHalf1x16(s[i * 4 + 3])};
    return out;
  }
};

void expect_near(glm::vec4 a, glm::vec4 b, float tol, const std::string& what) {
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(a[k], b[k], tol) << what << " channel " << k;
}
}  // namespace

TEST(GraphGpu, SizesAreRelativeToTheFrameOrAbsolute) {
  FrameGraph g(5, 3);
  auto quarter = g.create_image("quarter", ImageInfo{kHdr, SizeClass::frame, 0.25f});
  auto half = g.create_image("half", ImageInfo{kHdr, SizeClass::frame, 0.5f});
  auto fixed = g.create_image("fixed", ImageInfo{kHdr, SizeClass::absolute, 1.0f, 7, 9});
  auto chain = g.create_image("chain", ImageInfo{kHdr, SizeClass::absolute, 1.0f, 16, 4, 0});
  EXPECT_EQ(g.extent(quarter).width, 2u);  // ceil(1.25)
  EXPECT_EQ(g.extent(quarter).height, 1u);
  EXPECT_EQ(g.extent(half).width, 3u);
  EXPECT_EQ(g.extent(half).height, 2u);
  EXPECT_EQ(g.extent(fixed).width, 7u);
  EXPECT_EQ(g.extent(fixed).height, 9u);
  EXPECT_EQ(g.image_desc(chain).mip_levels, 5u);  // 16, 8, 4, 2, 1
}

// A compute pass stores into a half-size image; a graphics pass samples it.
TEST(GraphGpu, ComputeWritesWhatAGraphicsPassReads) {
  Harness h;
  FrameGraph g(64, 48);
  auto stored = g.create_image("stored", ImageInfo{kHdr, SizeClass::frame, 0.5f});
  auto out = g.create_image("out", ImageInfo{kHdr, SizeClass::frame, 0.5f});
  h.add_fill(g, stored, {0.25f, 0.5f, 0.75f, 1.0f});
  h.add_resample(g, "read", stored, {0, 1, 0, 1}, out);
  g.add_output(out);
  h.run(g);
  auto px = h.read(g, out);
  ASSERT_EQ(px.size(), 32u * 24u);
  for (auto& p : px) expect_near(p, {0.25f, 0.5f, 0.75f, 1.0f}, 1e-3f, "texel");
  EXPECT_EQ(h.dev.context().validation_messages(), 0u);
}

// A mip chain: each pass reads mip i-1 and renders mip i, with a barrier per mip; every texel of
// mip i is the average of its 2^i x 2^i source block of the gradient.
TEST(GraphGpu, MipChainHasPerMipBarriersAndBoxAverages) {
  Harness h;
  FrameGraph g(8, 8);
  auto chain = g.create_image("chain", ImageInfo{kHdr, SizeClass::absolute, 1.0f, 16, 16, 0});
  h.add_fill(g, chain, {}, true, 0);
  for (uint32_t m = 1; m < 5; ++m) h.add_resample(g, "down." + std::to_string(m), chain, {m - 1, 1, 0, 1}, chain, {m, 1, 0, 1});
  g.add_output(chain);
  h.run(g);
  EXPECT_EQ(g.executed_pass_count(), 5u);
  for (uint32_t m = 0; m < 5; ++m) {
    auto px = h.read(g, chain, m);
    uint32_t w = 16 >> m;
    for (uint32_t y = 0; y < w; ++y)
      for (uint32_t x = 0; x < w; ++x)
        expect_near(px[y * w + x], {(x + 0.5f) / w, (y + 0.5f) / w, 0.0f, 1.0f}, 2e-3f, "mip " + std::to_string(m));
  }
  EXPECT_EQ(h.fill.pipeline_count(), 1u);
  EXPECT_EQ(h.dev.context().validation_messages(), 0u);
}

// Each layer of an array image is rendered on its own: clears of three colours.
TEST(GraphGpu, ArrayLayersAreTargetedOneAtATime) {
  Harness h;
  FrameGraph g(8, 8);
  auto arr = g.create_image("layers", ImageInfo{kHdr, SizeClass::absolute, 1.0f, 8, 8, 1, 3});
  const float c[3][4] = {{1, 0, 0, 1}, {0, 1, 0, 1}, {0, 0, 1, 1}};
  for (uint32_t l = 0; l < 3; ++l)
    g.add_pass(
        "clear." + std::to_string(l),
        [&](PassBuilder& b) { b.write_color(arr, true, VkClearColorValue{{c[l][0], c[l][1], c[l][2], c[l][3]}}, {0, 1, l, 1}); },
        [](VkCommandBuffer, const PassResources&) {});
  g.add_output(arr);
  h.run(g);
  EXPECT_EQ(g.executed_pass_count(), 3u);
  for (uint32_t l = 0; l < 3; ++l)
    for (auto& p : h.read(g, arr, 0, l)) expect_near(p, {c[l][0], c[l][1], c[l][2], c[l][3]}, 1e-3f, "layer " + std::to_string(l));
  EXPECT_EQ(h.dev.context().validation_messages(), 0u);
}

// A transfer pass copies an image into a buffer the graph made; the buffer is an output.
TEST(GraphGpu, TransferPassIntoABuffer) {
  Harness h;
  FrameGraph g(4, 4);
  auto img = g.create_image("img", ImageInfo{kHdr, SizeClass::frame});
  auto buf = g.create_buffer("buf", 4 * 4 * 8);
  h.add_fill(g, img, {0.5f, 0.25f, 0.125f, 1.0f});
  g.add_pass(
      "copy",
      [&](PassBuilder& b) {
        b.read(img, Use::transfer_src);
        b.write(buf, Use::transfer_dst);
      },
      [img, buf](VkCommandBuffer cmd, const PassResources& res) {
        VkBufferImageCopy c{};
        c.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        c.imageExtent = {4, 4, 1};
        vkCmdCopyImageToBuffer(cmd, res.image(img).handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, res.buffer(buf), 1, &c);
      },
      PassKind::transfer);
  g.add_output(buf);
  vk::Buffer host(h.dev.context(), 128, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  h.run(g, [&](VkCommandBuffer cmd) {
    VkBufferCopy c{0, 0, 128};
    vkCmdCopyBuffer(cmd, g.buffer(buf), host.handle(), 1, &c);
  });
  EXPECT_EQ(g.executed_pass_count(), 2u);
  const uint16_t* s = static_cast<const uint16_t*>(host.mapped());
  for (int i = 0; i < 16; ++i) {
    EXPECT_NEAR(glm::unpackHalf1x16(s[i * 4]), 0.5f, 1e-3f);
    EXPECT_NEAR(glm::unpackHalf1x16(s[i * 4 + 2]), 0.125f, 1e-3f);
  }
  EXPECT_EQ(h.dev.context().validation_messages(), 0u);
}

// History: what a frame writes, the next reads; the first frame's previous image is cleared
// and marked not valid.
TEST(GraphGpu, HistoryCarriesTheLastFrame) {
  Harness h;
  for (int frame = 0; frame < 3; ++frame) {
    FrameGraph g(8, 8);
    auto now = g.create_history("accum", ImageInfo{kHdr, SizeClass::frame});
    auto prev = g.history_of(now);
    auto out = g.create_image("out", ImageInfo{kHdr, SizeClass::frame});
    float v = 0.1f * float(frame + 1);
    h.add_fill(g, now, {v, v, v, 1.0f});
    bool valid = true;
    g.add_pass(
        "read.previous",
        [&](PassBuilder& b) {
          b.read(prev);
          b.write_color(out, true);
        },
        [&h, prev, &valid](VkCommandBuffer cmd, const PassResources& res) {
          valid = res.history_valid(prev);
          h.resample.record_views(cmd, h.f, {res.view(prev)});
        });
    g.add_output(out);
    // The NaN and Inf check sees the history image too (its last use is the next frame's).
    std::vector<ResourceId> inspected;
    g.set_inspection([&](VkCommandBuffer, ResourceId id, const vk::Image&) { inspected.push_back(id); });
    h.run(g);
    EXPECT_NE(std::find(inspected.begin(), inspected.end(), now), inspected.end()) << frame;
    EXPECT_NE(std::find(inspected.begin(), inspected.end(), out), inspected.end()) << frame;
    EXPECT_EQ(g.executed_pass_count(), 2u) << "the history write is a root";
    EXPECT_EQ(valid, frame > 0) << frame;
    float expected = frame == 0 ? 0.0f : 0.1f * float(frame);
    for (auto& p : h.read(g, out)) expect_near(p, {expected, expected, expected, frame == 0 ? 0.0f : 1.0f}, 1e-3f, "frame " + std::to_string(frame));
  }
  EXPECT_EQ(h.dev.context().validation_messages(), 0u);
}

// An imported image is read in the layout it comes in and left in it (the second frame would
// raise a validation message otherwise).
TEST(GraphGpu, ImportedImageIsReadAndLeftAsItCame) {
  Harness h;
  vk::ImageDesc d;
  d.width = d.height = 4;
  d.format = kHdr;
  d.usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  vk::Image env(h.dev.context(), d);
  vk::submit_and_wait(h.dev.context(), h.dev.command_pool(), [&](VkCommandBuffer cmd) {
    vk::image_barrier(cmd, env.handle(), VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                      VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE, VK_PIPELINE_STAGE_2_CLEAR_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    VkClearColorValue blue{{0.0f, 0.0f, 2.0f, 1.0f}};
    VkImageSubresourceRange all{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCmdClearColorImage(cmd, env.handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &blue, 1, &all);
    vk::image_barrier(cmd, env.handle(), VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                      VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_PIPELINE_STAGE_2_CLEAR_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                      VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
  });
  for (int frame = 0; frame < 2; ++frame) {
    FrameGraph g(4, 4);
    auto imp = g.import_image("environment", env, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
    auto out = g.create_image("out", ImageInfo{kHdr, SizeClass::frame});
    h.add_resample(g, "read", imp, {0, 1, 0, 1}, out);
    g.add_output(out);
    h.run(g);
    for (auto& p : h.read(g, out)) expect_near(p, {0, 0, 2, 1}, 1e-3f, "frame " + std::to_string(frame));
  }
  EXPECT_EQ(h.dev.context().validation_messages(), 0u);
}

// A pass with a render area of its own renders only there; what lies outside is kept.
TEST(GraphGpu, RenderAreaPerPass) {
  Harness h;
  FrameGraph g(16, 16);
  auto img = g.create_image("img", ImageInfo{kHdr, SizeClass::frame});
  g.add_pass("red", [&](PassBuilder& b) { b.write_color(img, true, VkClearColorValue{{1, 0, 0, 1}}); },
             [](VkCommandBuffer, const PassResources&) {});
  g.add_pass(
      "green corner",
      [&](PassBuilder& b) {
        b.write_color(img, true, VkClearColorValue{{0, 1, 0, 1}});
        b.render_area({{0, 0}, {8, 8}});
      },
      [](VkCommandBuffer, const PassResources&) {});
  g.add_output(img);
  h.run(g);
  EXPECT_EQ(g.executed_pass_count(), 2u) << "the red pass is needed: the corner pass keeps the rest";
  auto px = h.read(g, img);
  for (uint32_t y = 0; y < 16; ++y)
    for (uint32_t x = 0; x < 16; ++x) {
      bool corner = x < 8 && y < 8;
      expect_near(px[y * 16 + x], corner ? glm::vec4(0, 1, 0, 1) : glm::vec4(1, 0, 0, 1), 1e-3f, "texel");
    }
  EXPECT_EQ(h.dev.context().validation_messages(), 0u);
}

// Shader variants: one pipeline per specialization, made on first use.
TEST(GraphGpu, SpecializationsArePipelinesMadeOnFirstUse) {
  Harness h;
  EXPECT_EQ(h.fill.pipeline_count(), 0u);
  for (int i = 0; i < 2; ++i) {
    FrameGraph g(8, 8);
    auto a = g.create_image("a", ImageInfo{kHdr, SizeClass::frame});
    auto b = g.create_image("b", ImageInfo{kHdr, SizeClass::frame});
    h.add_fill(g, a, {1, 1, 1, 1});
    h.add_fill(g, b, {}, true);
    g.add_output(a);
    g.add_output(b);
    h.run(g);
  }
  EXPECT_EQ(h.fill.pipeline_count(), 2u);
  EXPECT_EQ(h.dev.context().validation_messages(), 0u);
}

// A graphics pipeline is compiled when a pass first draws, not when the pass is made: a process
// pays for the passes its frames run.
TEST(GraphGpu, GraphicsPipelinesAreCompiledOnFirstDraw) {
  Harness h;
  EXPECT_FALSE(h.resample.compiled());
  FrameGraph g(8, 8);
  auto a = g.create_image("a", ImageInfo{kHdr, SizeClass::frame});
  auto b = g.create_image("b", ImageInfo{kHdr, SizeClass::frame});
  h.add_fill(g, a, {0.5f, 0.25f, 1, 1});
  h.add_resample(g, "read", a, {0, 1, 0, 1}, b);
  g.add_output(b);
  h.run(g);
  EXPECT_TRUE(h.resample.compiled());
  EXPECT_EQ(h.dev.context().validation_messages(), 0u);
}

// The pipeline cache a file carries from one process to the next: written whole at the end, with
// a header naming this device; read back by the next Context; a file of another device or of
// nothing at all is ignored, not handed to the driver.
TEST(GraphGpu, PipelineCacheFileIsWrittenAndReadBack) {
  std::string path = ::testing::TempDir() + "pipeline-cache-test.bin";
  std::remove(path.c_str());
  vk::ContextOptions o;
  o.validation = true;
  o.pipeline_cache = path;
  VkPhysicalDeviceProperties props{};
  {
    vk::Context c(o);
    props = c.properties();
    EXPECT_EQ(c.pipeline_cache_loaded_bytes(), 0u);  // no file yet
    EXPECT_NE(c.pipeline_cache(), VK_NULL_HANDLE);
  }
  std::ifstream in(path, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  VkPipelineCacheHeaderVersionOne header{};
  ASSERT_GE(bytes.size(), sizeof header);
  std::memcpy(&header, bytes.data(), sizeof header);
  EXPECT_EQ(header.vendorID, props.vendorID);
  EXPECT_EQ(header.deviceID, props.deviceID);
  EXPECT_EQ(std::memcmp(header.pipelineCacheUUID, props.pipelineCacheUUID, VK_UUID_SIZE), 0);
  {
    vk::Context c(o);
    EXPECT_EQ(c.pipeline_cache_loaded_bytes(), bytes.size());
    EXPECT_EQ(c.validation_messages(), 0u);
  }
  header.pipelineCacheUUID[0] ^= 0xff;  // another driver's
  std::memcpy(bytes.data(), &header, sizeof header);
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
  {
    vk::Context c(o);
    EXPECT_EQ(c.pipeline_cache_loaded_bytes(), 0u);
  }
  std::ofstream(path, std::ios::binary | std::ios::trunc) << "not a cache";
  {
    vk::Context c(o);
    EXPECT_EQ(c.pipeline_cache_loaded_bytes(), 0u);
    EXPECT_EQ(c.validation_messages(), 0u);
  }
  std::remove(path.c_str());
}

// Views: a pass draws the scene from a view of its own, with its own constants. The same quad
// seen from 3 m and from 6 m covers about four times fewer pixels from 6 m.
TEST(GraphGpu, ScenePassesDrawFromViewsOfTheirOwn) {
  Harness h;
  auto scene = scene::import_gltf(test::quad_scene().glb(), scene::Bundle{}, {});
  auto gpu = test::renderer().upload(scene);
  h.f.gpu = gpu.get();
  h.f.draw_material = {scene.draws[0].material};
  h.f.opaque_draws = {0};
  auto view_from = [&](float distance) {
    FrameSettings s;
    s.width = s.height = 64;
    s.view.eye = std::array<float, 3>{0, 0, distance};
    s.view.target = std::array<float, 3>{0, 0, 0};
    return frame_uniforms(make_view(scene, s), 64, 64);
  };
  auto near = view_from(3.0f), far = view_from(6.0f);
  std::memcpy(h.dev.frame_buffer().mapped(), &near, sizeof(near));  // the frame's own view
  passes::GBufferPass gbuffer(h.dev.device(), h.dev.layouts());
  FrameGraph g(64, 64);
  auto a = gbuffer.add(g, h.f);
  auto b = gbuffer.add(g, h.f, h.f.views->view_set(far), "far.");
  g.add_output(a.depth);
  g.add_output(b.depth);
  h.run(g);
  auto covered = [&](ResourceId depth) {
    const vk::Image& img = *g.image(depth);
    vk::Buffer host(h.dev.context(), 64 * 64 * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
    vk::submit_and_wait(h.dev.context(), h.dev.command_pool(), [&](VkCommandBuffer cmd) {
      VkBufferImageCopy c{};
      c.imageSubresource = {VK_IMAGE_ASPECT_DEPTH_BIT, 0, 0, 1};
      c.imageExtent = {64, 64, 1};
      vkCmdCopyImageToBuffer(cmd, img.handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, host.handle(), 1, &c);
    });
    const float* d = static_cast<const float*>(host.mapped());
    int n = 0;
    for (int i = 0; i < 64 * 64; ++i) n += d[i] > 0.0f;  // reversed-Z: 0 is the far plane
    return n;
  };
  int n_near = covered(a.depth), n_far = covered(b.depth);
  ASSERT_GT(n_near, 100);
  EXPECT_NEAR(double(n_near) / n_far, 4.0, 0.6) << n_near << " vs " << n_far;
  EXPECT_EQ(h.dev.context().validation_messages(), 0u);
}
