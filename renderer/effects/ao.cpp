// `ao`: screen-space ambient occlusion over the G-buffer, before lighting. The lighting reads the
// visibility it leaves on the blackboard as "ao" and darkens ambient light only, never direct
// light. Rungs: `ssao` (the hemisphere baseline), and Helix's normal-relative HBAO
// (shaders/ao_hbao.comp) with directions x steps per rung at the frame's resolution or half of it,
// each over linear view z and followed by the depth-aware 4x4 blur. At half resolution the blur
// packs view z beside visibility ("ao.half") and the lighting upsamples it, depth-aware, itself;
// the full-size upsampling pass runs only for the `ao` output.
#include <functional>
#include <glm/glm.hpp>

#include "core/errors.h"
#include "effects/ao_params.h"
#include "effects/effect.h"
#include "effects/host_image.h"
#include "reference/ao_reference.h"

namespace showroom::effects {

namespace {

// shaders/include/ao.glsl's AoPush.
struct AoPush {
  float params[4];  // radius, strength, sin(bias), stride (AO texel to frame texel)
  int32_t extent[4];
};

constexpr VkFormat kAoFormat = VK_FORMAT_R32_SFLOAT;
constexpr VkFormat kAoPackedFormat = VK_FORMAT_R32G32_SFLOAT;  // visibility, view z
constexpr VkDescriptorType kSampled = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
constexpr VkDescriptorType kStorage = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
// The radius when the request gives none: this fraction of the scene bounds' diagonal.
constexpr float kDefaultRadiusFraction = 0.1f;
constexpr double kDefaultRays = declared(params::ao, "rays").fallback;
// HBAO's bias angle (Helix: it hides the artefacts of per-pixel normals): 10 degrees.
constexpr float kSinBias = 0.17364818f;

class AoEffect : public Effect {
 public:
  explicit AoEffect(const EffectDevice& d)
      : Effect({"ao",
                "ambient occlusion from the G-buffer: darkens ambient light where geometry is near",
                Stage::before_lighting,
                {{"ssao", "hemisphere SSAO, 16 samples, depth-aware 4x4 blur", {{"samples", 16}}},
                 {"hbao-2x4-half", "normal-relative HBAO at half resolution, 2 directions x 4 steps, depth-aware blur and upsampling",
                  {{"directions", 2}, {"steps", 4}, {"half", 1}}},
                 {"hbao-2x8-half", "normal-relative HBAO at half resolution, 2 directions x 8 steps, depth-aware blur and upsampling",
                  {{"directions", 2}, {"steps", 8}, {"half", 1}}},
                 {"hbao-4x8-half", "normal-relative HBAO at half resolution, 4 directions x 8 steps, depth-aware blur and upsampling",
                  {{"directions", 4}, {"steps", 8}, {"half", 1}}},
                 {"hbao-4", "normal-relative HBAO, 4 directions x 8 steps, depth-aware 4x4 blur", {{"directions", 4}, {"steps", 8}}},
                 {"hbao-8", "normal-relative HBAO, 8 directions x 8 steps, depth-aware 4x4 blur", {{"directions", 8}, {"steps", 8}}},
                 {"reference", "ray traced on the CPU with Embree from the frame's G-buffer: ao_rays cosine-weighted rays per pixel",
                  {{"rays", kDefaultRays}}}},
                {{Quality::draft, "hbao-2x4-half"},
                 {Quality::balanced, "hbao-2x8-half"},
                 {Quality::high, "hbao-8"},
                 {Quality::reference, "reference"}},
                output_named("ao")}),
        reference_(d.context),
        hbao_(d.device, d.layouts, "ao_hbao.comp", {kStorage, kSampled, kStorage}, sizeof(AoPush)),
        ssao_(d.device, d.layouts, "ao_ssao.comp", {kSampled, kSampled, kStorage}, sizeof(AoPush)),
        blur_(d.device, d.layouts, "ao_blur.comp", {kSampled, kSampled, kStorage}, sizeof(AoPush)),
        blur_half_(d.device, d.layouts, "ao_blur_half.comp", {kSampled, kSampled, kStorage}, sizeof(AoPush)),
        linearize_(d.device, d.layouts, "ao_linearize.comp", {kSampled, kStorage}, sizeof(AoPush)),
        upsample_(d.device, d.layouts, "ao_upsample.comp", {kSampled, kSampled, kStorage}, sizeof(AoPush)) {}

  // Anything opaque to occlude or be occluded.
  bool called_for(const EffectFrame& frame) const override { return !frame.setup.opaque_draws.empty(); }

  bool has_host_stage(const Rung& rung) const override { return rung.name == "reference"; }
  std::string host_pass() const override { return "ao.reference"; }

  // The reference: Embree rays from the G-buffer, with the radius and falloff of the other rungs.
  HostTrace host(const HostFrame& hf, const Rung&) const override {
    auto from = std::make_shared<const HostSamples>(host_samples(hf));
    reference::AoReferenceOptions o;
    o.radius = radius(hf.settings, hf.gpu.scene());
    o.rays = uint32_t(param(hf.settings, "rays"));
    check_reference_rays("ao:reference", "ao_rays", o.rays, from->samples.size());
    return [this, from, o, rays = host_ray_scene(hf), w = hf.width, h = hf.height]() -> HostStaging {
      auto values = std::make_shared<const std::vector<float>>(reference::trace_ao(*rays, from->samples, o));
      return [this, from, values, w, h] { reference_.stage(w, h, *from, *values, 1.0f); };  // background: unoccluded
    };
  }

  void add(EffectFrame& frame, const Rung& rung) const override {
    if (rung.name == "reference") {
      frame.board["ao"] = reference_.add_upload(frame.graph, "ao.reference", "ao", 1.0f,
                                                frame.setup.sample.resolve);
      return;
    }
    FrameGraph& g = frame.graph;
    const passes::FrameSetup& f = frame.setup;
    bool half = rung.params.count("half") && rung.params.at("half") > 0;
    uint32_t stride = half ? 2 : 1;
    uint32_t w = (g.width() + stride - 1) / stride, h = (g.height() + stride - 1) / stride;
    AoPush push{{radius(frame.settings, frame.setup.gpu->scene()), param(frame.settings, "strength"), kSinBias, float(stride)},
                {int32_t(w), int32_t(h), int32_t(g.width()), int32_t(g.height())}};
    ResourceId depth = frame.board.at("gbuffer.depth"), normal = frame.board.at("gbuffer.normal");
    ImageInfo info;
    info.format = kAoFormat;
    info.scale = 1.0f / float(stride);
    ResourceId view_z = g.create_image("ao.view_z", info), raw = g.create_image("ao.raw", info);
    // At half size the blur packs each texel's view z beside its visibility (ao_blur_half.comp).
    ImageInfo blurred_info = info;
    if (half) blurred_info.format = kAoPackedFormat;
    ResourceId blurred = g.create_image(half ? "ao.half" : "ao", blurred_info);
    auto sampled = [&f](const PassResources& res, ResourceId id) { return passes::Binding::sampled(res.view(id), f.point_sampler); };
    auto storage = [](const PassResources& res, ResourceId id) { return passes::Binding::storage(res.view(id)); };
    uint32_t gx = (w + 7) / 8, gy = (h + 7) / 8;
    // A compute pass of this effect: reads, one storage write, its dispatch.
    auto pass = [&](const std::string& name, std::vector<ResourceId> reads, ResourceId out,
                    std::function<void(VkCommandBuffer, const PassResources&)> run) {
      g.add_pass(
          name,
          [&](PassBuilder& b) {
            for (ResourceId r : reads) b.read(r);
            b.write(out, Use::storage_write);
          },
          std::move(run), PassKind::compute);
    };
    pass("ao.linearize", {depth}, view_z, [=, this, &f](VkCommandBuffer cmd, const PassResources& res) {
      linearize_.dispatch(cmd, f, {sampled(res, depth), storage(res, view_z)}, &push, gx, gy, 1, {{0, stride}});
    });
    bool ssao = rung.name == "ssao";
    vk::SpecConstants spec = ssao ? vk::SpecConstants{{0, uint32_t(rung.params.at("samples"))}}
                                  : vk::SpecConstants{{0, uint32_t(rung.params.at("directions"))},
                                                      {1, uint32_t(rung.params.at("steps"))}, {2, stride}};
    const passes::ComputePass* estimate = ssao ? &ssao_ : &hbao_;
    g.add_pass(
        ssao ? "ao.ssao" : "ao.hbao",
        [&](PassBuilder& b) {
          b.read(view_z, ssao ? Use::sampled : Use::storage_read);
          b.read(normal);
          b.write(raw, Use::storage_write);
        },
        [=, &f](VkCommandBuffer cmd, const PassResources& res) {
          estimate->dispatch(cmd, f, {ssao ? sampled(res, view_z) : storage(res, view_z), sampled(res, normal), storage(res, raw)},
                             &push, gx, gy, 1, spec);
        },
        PassKind::compute);
    const passes::ComputePass* blur = half ? &blur_half_ : &blur_;
    pass("ao.blur", {view_z, raw}, blurred, [=, &f](VkCommandBuffer cmd, const PassResources& res) {
      blur->dispatch(cmd, f, {sampled(res, view_z), sampled(res, raw), storage(res, blurred)}, &push, gx, gy);
    });
    ResourceId out = blurred;
    if (half) {
      out = g.create_image("ao", kAoFormat);
      uint32_t fx = (g.width() + 7) / 8, fy = (g.height() + 7) / 8;
      pass("ao.upsample", {depth, blurred}, out, [=, this, &f](VkCommandBuffer cmd, const PassResources& res) {
        upsample_.dispatch(cmd, f, {sampled(res, depth), sampled(res, blurred), storage(res, out)}, &push, fx, fy);
      });
      // The lighting upsamples this itself (shaders/include/ao_upsample.glsl): the pass above
      // runs only for the `ao` output.
      frame.board["ao.half"] = blurred;
    }
    frame.board["ao"] = out;
  }

 private:
  static float param(const FrameSettings& settings, const char* key, double computed = kComputed) {
    return float(effect_param(settings, declared(params::ao, key), computed));
  }
  static float radius(const FrameSettings& settings, const scene::Scene& scene) {
    const scene::Bounds& b = scene.bounds;
    float diagonal = b.empty() ? 1.0f : glm::length(b.max - b.min);
    if (!(diagonal > 0.0f) || !std::isfinite(diagonal)) diagonal = 1.0f;
    return param(settings, "radius", kDefaultRadiusFraction * diagonal);
  }

  mutable HostImage reference_;  // the host stage's result

  passes::ComputePass hbao_, ssao_, blur_, blur_half_, linearize_, upsample_;
};

}  // namespace

std::unique_ptr<Effect> make_ao(const EffectDevice& device) {
  auto e = std::make_unique<AoEffect>(device);
  e->light_transport().blackboard({"gbuffer.depth", "gbuffer.normal"}, {"ao", "ao.half"});
  return e;
}

}  // namespace showroom::effects
