#pragma once
#include <future>
#include <map>
#include <string>
#include <string_view>
#include <vector>
#include <vulkan/vulkan.h>

#include "camera.h"
#include "frame_graph.h"
#include "gpu_scene.h"
#include "shared_structs.h"
#include "studio.h"
#include "vk/pipeline.h"
#include "vk/unique.h"

namespace showroom::environment {
class GpuEnvironment;
}

namespace showroom::passes {

// Image formats of the deferred path.
constexpr VkFormat kDepthFormat = VK_FORMAT_D32_SFLOAT;
// Albedo in half floats: sRGB8 read 0.4969 for 0.5 (-0.6%: the steps of 8 bits), half floats
// are within 0.05% of any albedo, at 4 bytes a pixel more (docs/usage.md, outputs). a: occlusion.
constexpr VkFormat kAlbedoFormat = VK_FORMAT_R16G16B16A16_SFLOAT;
constexpr VkFormat kNormalFormat = VK_FORMAT_R16G16B16A16_SFLOAT;
constexpr VkFormat kMaterialFormat = VK_FORMAT_R8G8B8A8_UNORM;
constexpr VkFormat kHdrFormat = VK_FORMAT_R16G16B16A16_SFLOAT;
constexpr VkFormat kCoatFormat = VK_FORMAT_R16G16B16A16_SFLOAT;  // coat factor, roughness, octahedral normal
constexpr VkFormat kSheenFormat = VK_FORMAT_R8G8B8A8_SRGB;        // sheen colour (sRGB-encoded), roughness (linear alpha)
constexpr VkFormat kDisplayFormat = VK_FORMAT_R8G8B8A8_SRGB;
constexpr VkFormat kIdsFormat = VK_FORMAT_R32G32_UINT;  // node, material
constexpr VkFormat kAovDepthFormat = VK_FORMAT_R32_SFLOAT;
constexpr VkFormat kAovVectorFormat = VK_FORMAT_R32G32B32A32_SFLOAT;
constexpr uint32_t kNoId = 0xFFFFFFFFu;  // the ids image where nothing was drawn

// Per-frame descriptor sets come from here; reset when the frame is done. A pool of pools: when
// one runs out another is made, so a frame with many passes never fails for descriptors.
class DescriptorArena {
 public:
  explicit DescriptorArena(VkDevice device);
  DescriptorArena(const DescriptorArena&) = delete;
  DescriptorArena& operator=(const DescriptorArena&) = delete;
  VkDescriptorSet allocate(VkDescriptorSetLayout layout);
  void reset();
  size_t pool_count() const { return pools_.size(); }

 private:
  vk::UniqueDescriptorPool make_pool();
  static constexpr uint32_t kSetsPerPool = 64;
  VkDevice device_;
  std::vector<vk::UniqueDescriptorPool> pools_;
  size_t current_ = 0;
  uint32_t sets_in_current_ = 0;
};

// Layouts shared by every pass: set 0 is the frame (uniforms + lights), set 1 the material.
struct SharedLayouts {
  VkDescriptorSetLayout frame = VK_NULL_HANDLE;
  VkDescriptorSetLayout material = VK_NULL_HANDLE;
  VkPipelineLayout scene_pipeline = VK_NULL_HANDLE;  // frame + material + DrawPush
  VkPipelineCache pipeline_cache = VK_NULL_HANDLE;    // every pass's pipelines are created through it
};

// Views of their own for passes that draw the scene from elsewhere (a light, a mirrored camera):
// each call gives a set-0 descriptor set with these constants and the frame's lights, valid
// for the frame.
class ViewSets {
 public:
  virtual ~ViewSets() = default;
  virtual VkDescriptorSet view_set(const gpu::FrameUniforms& constants) = 0;
};

// What one frame's passes share.
struct FrameSetup {
  const GpuScene* gpu = nullptr;
  VkDescriptorSet frame_set = VK_NULL_HANDLE;
  DescriptorArena* arena = nullptr;
  VkSampler point_sampler = VK_NULL_HANDLE;   // nearest, clamped
  VkSampler linear_sampler = VK_NULL_HANDLE;  // linear with mips, clamped
  ViewSets* views = nullptr;
  const vk::Image* white = nullptr;           // 1x1 RGBA8 white, SHADER_READ_ONLY_OPTIMAL
  VkBuffer environment_fallback = VK_NULL_HANDLE;  // a storage buffer to bind where no environment is (never read)
  VkDevice device = VK_NULL_HANDLE;
  std::vector<uint32_t> draw_material;  // per scene draw: its material under the request's variant
  std::vector<uint32_t> opaque_draws;  // OPAQUE and MASK
  std::vector<uint32_t> blend_draws;   // BLEND, sorted back to front
  bool has_coat = false;               // an opaque draw's material has a clear coat (or is car paint)
  bool has_sheen = false;              // an opaque draw's material has a sheen (KHR_materials_sheen)
  std::vector<bool> transmissive;      // per scene draw: its material transmits (glass)
  std::vector<scene::Light> lights;    // what the frame is lit with (studio.h)
  int shadowed_light = -1;             // index into lights (studio.h's shadowed_light)
  StageGeometry stage;                 // the stage under the scene (studio.h's frame_stage)
  View view;                           // the camera's
  // The frame's constants (set 0, binding 0), written to the GPU after the graph is built: an
  // effect may set what its passes and the lighting read.
  gpu::FrameUniforms constants{};
  const environment::GpuEnvironment* environment = nullptr;  // env=none: null
  const vk::Image* dfg = nullptr;  // the split-sum DFG table (environment/dfg.h)
  const vk::Image* black_cube = nullptr;  // 1x1, for a cube binding without an environment
  // Which of the frame's renders this is (an effect's frame_samples, aa's jittered samples):
  // `index` in the order they run (0: the pixel centre), of the `count` the frame resolves with;
  // `jitter`: the pixel offset it samples at.
  struct Sample {
    uint32_t index = 0, count = 1;
    glm::vec2 jitter{0.0f};
    bool resolve = true;  // the frame's last render: it resolves the samples and is read back
    std::string history;  // appended to the names of the sums: a stream session's own (Renderer::Refinement)
  } sample;
};

struct GBufferTargets {
  ResourceId depth, albedo, normal, material, emission;
  ResourceId coat;   // only when FrameSetup::has_coat
  ResourceId sheen;  // only when FrameSetup::has_sheen
};
struct LightTargets {
  ResourceId diffuse, specular;
};
struct AovTargets {
  ResourceId depth, position, normal;
};

// Records draws of scene primitives with the material set bound per draw, seen from `view` (a
// set-0 descriptor set: the frame's, or one of FrameSetup::views).
void draw_scene(VkCommandBuffer cmd, VkPipeline pipeline, VkPipelineLayout layout, const FrameSetup& f,
                const std::vector<uint32_t>& draws, VkDescriptorSet view);

// A fullscreen triangle that samples graph images: lighting, combine, tone mapping.
class FullscreenPass {
 public:
  enum class Filter { point, linear };
  // Which pixels the shader runs for: all, or only those where the G-buffer has a surface or
  // only those where it has none, by a depth test against the G-buffer depth, which must then be
  // input 0 and read as Use::depth_test_sampled. On lavapipe every branch of a shader runs for
  // every pixel; the test rejects whole blocks before the shader does (early tests). The shader
  // sees the choice as sr_pixels (frame.glsl), so that it can drop the other branch.
  enum class Pixels : uint32_t { all = SR_PIXELS_ALL, geometry = SR_PIXELS_GEOMETRY, background = SR_PIXELS_BACKGROUND };
  // `depth`: the pass also tests and writes a depth attachment (the shader writes gl_FragDepth).
  // `linear_inputs`: a bit mask of inputs sampled linearly whatever `filter` says.
  FullscreenPass(VkDevice device, const SharedLayouts& shared, const char* fragment_shader, uint32_t sampled_inputs,
                 std::vector<VkFormat> outputs, Filter filter = Filter::point, VkFormat depth = VK_FORMAT_UNDEFINED,
                 uint32_t linear_inputs = 0, Pixels pixels = Pixels::all, vk::SpecConstants spec = {});
  // Binds `inputs` (whole images, sampled with the pass's filter, in binding order) and draws.
  void record(VkCommandBuffer cmd, const PassResources& res, const FrameSetup& f, const std::vector<ResourceId>& inputs) const;
  // The same with views of the pass's choosing (one mip, one layer).
  void record_views(VkCommandBuffer cmd, const FrameSetup& f, const std::vector<VkImageView>& views) const;
  bool compiled() const { return pipeline_.compiled(); }  // drawn at least once: its pipeline exists
  void compile() const { pipeline_.get(); }  // from any thread (vk::GraphicsPipeline)

 private:
  VkDevice device_;
  vk::UniqueSetLayout inputs_layout_;
  vk::UniquePipelineLayout layout_;
  vk::GraphicsPipeline pipeline_;
  uint32_t input_count_;
  Filter filter_;
  uint32_t linear_inputs_;
  Pixels pixels_;
};

// What a shader pass binds in set 1, in binding order: an image (sampled with a sampler, or as a
// storage image in GENERAL layout) or a buffer.
struct Binding {
  VkImageView view = VK_NULL_HANDLE;
  VkSampler sampler = VK_NULL_HANDLE;  // sampled images
  VkBuffer buffer = VK_NULL_HANDLE;
  static Binding sampled(VkImageView v, VkSampler s) { return {v, s, VK_NULL_HANDLE}; }
  static Binding storage(VkImageView v) { return {v, VK_NULL_HANDLE, VK_NULL_HANDLE}; }
  static Binding of(VkBuffer b) { return {VK_NULL_HANDLE, VK_NULL_HANDLE, b}; }
};

// Writes `binds` into `set` at bindings 0.. with the given descriptor types: buffers whole, storage
// images in GENERAL layout, sampled images SHADER_READ_ONLY_OPTIMAL.
void write_bindings(VkDevice device, VkDescriptorSet set, const std::vector<VkDescriptorType>& types,
                    const std::vector<Binding>& binds);

// A compute shader over graph resources. Its set-1 bindings are declared once (and checked
// against the SPIR-V when the pass is made); small per-dispatch parameters go in push constants;
// each specialization (a shader variant) gets its pipeline on first use, kept after.
class ComputePass {
 public:
  ComputePass(VkDevice device, const SharedLayouts& shared, const char* shader, std::vector<VkDescriptorType> bindings,
              uint32_t push_bytes = 0);
  ComputePass(const ComputePass&) = delete;
  ComputePass& operator=(const ComputePass&) = delete;
  void dispatch(VkCommandBuffer cmd, const FrameSetup& f, const std::vector<Binding>& binds, const void* push,
                uint32_t groups_x, uint32_t groups_y, uint32_t groups_z = 1, const vk::SpecConstants& spec = {}) const;
  size_t pipeline_count() const { return pipelines_.size(); }

 private:
  VkPipeline pipeline(const vk::SpecConstants& spec) const;
  VkDevice device_;
  VkPipelineCache cache_;
  const char* shader_;
  std::vector<VkDescriptorType> bindings_;
  uint32_t push_bytes_;
  vk::UniqueSetLayout set_layout_;
  vk::UniquePipelineLayout layout_;
  mutable std::map<vk::SpecConstants, vk::UniquePipeline> pipelines_;
};

// The scene's draws through gbuffer.vert with the material set bound per draw: the G-buffer,
// forward blend and ids passes. `state` gives the fragment shader, targets and depth/blend state;
// the rest (vertex input, layout, depth format, per-draw culling) is the same for all of them.
class ScenePass {
 public:
  // state.layout: the shared scene layout unless given (a layout whose sets 0 and 1 are it).
  ScenePass(VkDevice device, const SharedLayouts& shared, vk::GraphicsPipelineDesc state);
  // From the frame's camera, or from `view` (FrameSetup::views).
  void record(VkCommandBuffer cmd, const FrameSetup& f, const std::vector<uint32_t>& draws,
              VkDescriptorSet view = VK_NULL_HANDLE) const {
    draw_scene(cmd, pipeline_.get(), layout_, f, draws, view ? view : f.frame_set);
  }

 private:
  VkDevice device_;
  VkPipelineLayout layout_;  // the shared scene layout
  vk::GraphicsPipeline pipeline_;
};

// The stage (studio.h's StageGeometry) into the G-buffer after the scene: a disc on a plane,
// intersected per pixel (no mesh), depth-tested against the scene, so lighting, AO and shadows
// treat it as any receiver; it draws nothing into shadow maps and has no id.
class StagePass {
 public:
  StagePass(VkDevice device, const SharedLayouts& shared);
  void add(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb) const;

 private:
  FullscreenPass pass_;
};

class GBufferPass {
 public:
  GBufferPass(VkDevice device, const SharedLayouts& shared);
  // From the frame's camera, or from `view` (a set of FrameSetup::views) into images named `prefix`...
  GBufferTargets add(FrameGraph& g, const FrameSetup& f, VkDescriptorSet view = VK_NULL_HANDLE,
                     const std::string& prefix = "") const;

 private:
  // By what the G-buffer holds: bit 0 a coat target, bit 1 a sheen target.
  ScenePass passes_[4];
};

// Resources by name: the effects' blackboard (effects::Blackboard), as the passes see it.
using NamedResources = std::map<std::string, ResourceId>;

// The SR_INPUT_* bit of a lighting input's blackboard key (0: none), for FrameUniforms::inputs:
// the effects' stage sets it as an effect writes the key (effects::add_stage), the render path
// for the G-buffer's own.
uint32_t lighting_input_bit(std::string_view key);

class LightingPass {
 public:
  // Reflects shaders/include/lighting.glsl's samplers and checks each has its row in the input
  // table (lighting.cpp) and each row its sampler: a logic_error names the one missing.
  LightingPass(VkDevice device, const SharedLayouts& shared);
  ~LightingPass();  // waits for a variant a worker compiles
  // Every input from `board` by its key (lighting.cpp's table): the G-buffer, the ao, shadows
  // and ibl effects' images, an effect's added ambient; a white texel for an optional input no
  // effect left (without the environment's light, the hemisphere of the frame constants).
  LightTargets add(FrameGraph& g, const FrameSetup& f, const NamedResources& board) const;
  // For a frame that never reads the light apart: the lighting and combine's sum in one pass
  // (shaders/lighting_combined.frag), into a new HDR image at the surface pixels, or with
  // `display` tone-mapped into the display image; the rest stays clear for
  // CombinePass::add_backdrop. `backdrop`: CombinePass::backdrop_source's image. On lavapipe
  // this saves the light targets' and the HDR image's writes and reads and a second read of
  // the G-buffer (docs/benchmarks.md).
  ResourceId add_combined(FrameGraph& g, const FrameSetup& f, const NamedResources& board, ResourceId backdrop,
                          bool display) const;
  // The features (SR_FEATURE_*) a frame's lighting uses, from its constants and lights: its
  // pipeline variant. `ao_half`, `added_half`: the ambient visibility, the added ambient light
  // come at half size.
  static uint32_t features(const FrameSetup& f, bool ao_half, bool added_half = false);
  // Those of them that brdf.glsl's shade_all reads for the lights alone (the specular lobe, local
  // lights): the combine's studio sweep shades with the lights too.
  static uint32_t light_features(const FrameSetup& f);
  // The shader's sampler names in binding order (the apart form, then the combined one's).
  const std::vector<std::string>& samplers(bool combined) const { return samplers_[combined]; }

 private:
  // One pipeline per feature set and form (apart, or combined), made when a frame first needs
  // it (render thread only).
  const FullscreenPass& variant(uint32_t features, bool combined) const;
  // Compiles the variant a frame will most likely record (its features as the board has them
  // when the pass is declared) on a worker thread, while the render thread records and compiles
  // the passes before it: on lavapipe the lighting's is the largest pipeline of a first frame
  // (0.2-0.6 s from a warm shader cache, issue 40's cold start). The record picks the variant
  // again; a different one is compiled there.
  void compile_ahead(const FrameSetup& f, const NamedResources& board, bool combined, uint32_t extra) const;
  std::vector<ResourceId> inputs(FrameGraph& g, const FrameSetup& f, const NamedResources& board, bool combined,
                                 ResourceId backdrop) const;
  VkDevice device_;
  const SharedLayouts& shared_;
  std::vector<std::string> samplers_[2];
  uint32_t linear_[2] = {0, 0};  // the inputs sampled linearly, by binding
  mutable std::map<std::pair<uint32_t, bool>, std::unique_ptr<FullscreenPass>> variants_;
  mutable std::vector<std::future<void>> compiling_;
};

class CombinePass {
 public:
  CombinePass(VkDevice device, const SharedLayouts& shared);
  // The backdrop shows the environment's image when background=env (FrameUniforms::env.w).
  ResourceId add(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb, const LightTargets& light) const;
  // Only the backdrop, into `target` where the G-buffer has no surface: after
  // LightingPass::add_combined, which drew the surfaces (`display`: tone-mapped, as it did).
  void add_backdrop(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb, ResourceId target, bool display) const;
  // What the backdrop samples: the environment's image for background=env, else the white texel.
  ResourceId backdrop_source(FrameGraph& g, const FrameSetup& f) const;
  // The features (SR_FEATURE_*) a frame's combine uses: its pipeline variant.
  static uint32_t features(const FrameSetup& f);

 private:
  // Per feature set, made when a frame first needs it: two draws into one target, the surfaces
  // and the backdrop where there are none.
  struct Variant {
    FullscreenPass surfaces, backdrop;
  };
  const Variant& variant(uint32_t features) const;
  VkDevice device_;
  const SharedLayouts& shared_;
  mutable std::map<uint32_t, std::unique_ptr<Variant>> variants_;
};

// What forward.frag reads of the environment in set 2 (the split sum when the ibl effect runs,
// stand-ins it does not read otherwise): imported into the graph, declared as a pass's reads,
// bound when it records. The forward blend pass and the floor reflection's mirrored render.
struct ForwardEnvironment {
  ResourceId specular, dfg;
  BufferId light;
  static VkDescriptorSetLayout create_layout(VkDevice device);  // set 2's
  static ForwardEnvironment import(FrameGraph& g, const FrameSetup& f);
  void read(PassBuilder& b) const;
  void bind(VkCommandBuffer cmd, VkPipelineLayout layout, VkDescriptorSetLayout set_layout, const FrameSetup& f,
            const PassResources& res) const;
};

// BLEND materials, forward-shaded over the HDR image. Declared only when the scene has any.
// Transmissive materials (KHR_materials_transmission) are drawn here too, each in two steps, as
// the Porsche showcase's glass: first a multiplicative tint of what is behind by the light the
// surface lets through (shaders/forward_tint.frag: transmission, base colour, the volume's
// Beer-Lambert attenuation, 1 - Fresnel), then its reflection added (forward.frag). The
// environment (set 2) lights them with the split sum when the ibl effect runs.
class ForwardBlendPass {
 public:
  ForwardBlendPass(VkDevice device, const SharedLayouts& shared);
  void add(FrameGraph& g, const FrameSetup& f, ResourceId depth, ResourceId hdr) const;

 private:
  vk::UniqueSetLayout env_layout_;
  vk::UniquePipelineLayout layout_;
  ScenePass pass_, tint_;
};

// node and material ids of the visible opaque surfaces.
class IdsPass {
 public:
  IdsPass(VkDevice device, const SharedLayouts& shared);
  ResourceId add(FrameGraph& g, const FrameSetup& f, ResourceId depth) const;

 private:
  ScenePass pass_;
};

// aov.depth, aov.position, aov.normal: one fullscreen pass each.
class AovPasses {
 public:
  AovPasses(VkDevice device, const SharedLayouts& shared);
  AovTargets add(FrameGraph& g, const FrameSetup& f, const GBufferTargets& gb) const;

 private:
  FullscreenPass depth_, position_, normal_;
};

// A frame-sized image filled with one value: the neutral of an output whose
// effect did not run (ao: 1, unoccluded).
class ConstantPass {
 public:
  ConstantPass(VkDevice device, const SharedLayouts& shared);
  // A frame-size image of `value` in every channel: one channel (R32F) or three (kHdrFormat).
  ResourceId add(FrameGraph& g, const FrameSetup& f, const std::string& name, float value, int channels = 1) const;

 private:
  ComputePass scalar_, colour_;
};

class TonemapPass {
 public:
  TonemapPass(VkDevice device, const SharedLayouts& shared);
  ResourceId add(FrameGraph& g, const FrameSetup& f, ResourceId hdr) const;

 private:
  FullscreenPass pass_;
};

// The image `src` brought to width x height by a blit (passes/upscale.cpp): bilinear, or the
// nearest texel.
ResourceId add_upscale(FrameGraph& g, ResourceId src, uint32_t width, uint32_t height, bool bilinear);

}  // namespace showroom::passes
