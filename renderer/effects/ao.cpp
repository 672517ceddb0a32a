// `ao`: screen-space ambient occlusion over the G-buffer, before lighting. The lighting reads the
// visibility it leaves on the blackboard as "ao" and darkens ambient light only, never direct
// light. Rungs: `ssao` (the hemisphere baseline), Helix's normal-relative HBAO
// (shaders/ao_hbao.comp) and GTAO (shaders/ao_gtao.comp, Jimenez et al. 2016) with directions x
// steps per rung at the frame's resolution or half of it,
// each over linear view z and followed by the depth-aware 4x4 blur. At half resolution the blur
// packs view z beside visibility ("ao.half") and the lighting upsamples it, depth-aware, itself;
// the full-size upsampling pass runs only for the `ao` output. The traced rungs take the
// estimate from Embree rays on the CPU instead (the reference's, at half resolution, few rays):
// they see what no depth buffer holds (the floor under an object, an object's underside), and
// their blur weighs normals too.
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
// The radius when the request gives none, a fraction of the scene bounds' diagonal (the stage's
// floor lies at their lowest y, so it is within every reach below). The screen-space rungs see
// only what the depth buffer holds near a pixel: a tenth, where their steps still find the fine
// occluders. Rays see everything: the whole diagonal, so every part of the scene and the floor
// under it occlude every other, as in the path-traced truth (2CylinderEngine at balanced with
// traced-16-half, against the path tracer's direct light: +8.5% at a tenth, +0.8% at the whole).
constexpr float kDefaultRadiusFraction = 0.1f;
constexpr float kTracedRadiusFraction = 1.0f;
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
                 {"gtao-2x4-half",
                  "GTAO (Jimenez et al. 2016) at half resolution: 2 slices of 4 steps either way, cosine-weighted, the thickness "
                  "heuristic, depth-aware blur and upsampling",
                  {{"directions", 2}, {"steps", 4}, {"half", 1}, {"gtao", 1}}},
                 {"gtao-2x8-half", "as gtao-2x4-half with 8 steps either way", {{"directions", 2}, {"steps", 8}, {"half", 1}, {"gtao", 1}}},
                 {"hbao-4x8-half", "normal-relative HBAO at half resolution, 4 directions x 8 steps, depth-aware blur and upsampling",
                  {{"directions", 4}, {"steps", 8}, {"half", 1}}},
                 {"hbao-4", "normal-relative HBAO, 4 directions x 8 steps, depth-aware 4x4 blur", {{"directions", 4}, {"steps", 8}}},
                 {"hbao-8", "normal-relative HBAO, 8 directions x 8 steps, depth-aware 4x4 blur", {{"directions", 8}, {"steps", 8}}},
                 {"traced-4-half", "ray traced on the CPU with Embree at half resolution, 4 cosine-weighted rays, depth-aware blur and upsampling",
                  {{"traced", 4}, {"half", 1}}},
                 {"traced-16-half", "ray traced on the CPU with Embree at half resolution, 16 cosine-weighted rays, depth-aware blur and upsampling",
                  {{"traced", 16}, {"half", 1}}},
                 {"reference", "ray traced on the CPU with Embree from the frame's G-buffer: ao_rays cosine-weighted rays per pixel",
                  {{"rays", kDefaultRays}}}},
                {{Quality::draft, "hbao-2x4-half"},
                 {Quality::balanced, "gtao-2x4-half"},
                 {Quality::high, "gtao-2x4-half"},
                 {Quality::reference, "reference"}},
                output_named("ao")}),
        reference_(d.context),
        traced_(d.context),
        hbao_(d.device, d.layouts, "ao_hbao.comp", {kStorage, kSampled, kStorage}, sizeof(AoPush)),
        gtao_(d.device, d.layouts, "ao_gtao.comp", {kStorage, kSampled, kStorage}, sizeof(AoPush)),
        ssao_(d.device, d.layouts, "ao_ssao.comp", {kSampled, kSampled, kStorage}, sizeof(AoPush)),
        blur_(d.device, d.layouts, "ao_blur.comp", {kSampled, kSampled, kStorage, kSampled}, sizeof(AoPush)),
        blur_half_(d.device, d.layouts, "ao_blur_half.comp", {kSampled, kSampled, kStorage, kSampled}, sizeof(AoPush)),
        linearize_(d.device, d.layouts, "ao_linearize.comp", {kSampled, kStorage}, sizeof(AoPush)),
        upsample_(d.device, d.layouts, "ao_upsample.comp", {kSampled, kSampled, kStorage}, sizeof(AoPush)) {}

  // Anything opaque to occlude or be occluded.
  bool called_for(const EffectFrame& frame) const override { return !frame.setup.opaque_draws.empty(); }

  static bool traced(const Rung& rung) { return rung.params.count("traced") > 0; }
  bool has_host_stage(const Rung& rung) const override { return rung.name == "reference" || traced(rung); }
  std::string host_pass(const Rung& rung) const override { return traced(rung) ? "ao.traced" : "ao.reference"; }

  // Embree rays from the G-buffer, with the falloff of the other rungs, seeing the stage's floor
  // too: the reference at every pixel, a traced rung at the top-left pixel of each 2x2 block.
  HostTrace host(const HostFrame& hf, const Rung& rung) const override {
    const uint32_t stride = traced(rung) ? 2 : 1;
    auto from = std::make_shared<const HostSamples>(host_samples(hf, stride));
    reference::AoReferenceOptions o;
    o.radius = radius(hf.settings, hf.gpu.scene(), rung);
    o.rays = traced(rung) ? uint32_t(rung.params.at("traced")) : uint32_t(param(hf.settings, "rays"));
    o.floor = host_floor(hf);
    check_reference_rays("ao:" + rung.name, "ao_rays", o.rays, from->samples.size());
    HostImage& image = traced(rung) ? traced_ : reference_;
    uint32_t w = (hf.width + stride - 1) / stride, h = (hf.height + stride - 1) / stride;
    return [&image, from, o, rays = host_ray_scene(hf), w, h]() -> HostStaging {
      auto values = std::make_shared<const std::vector<float>>(reference::trace_ao(*rays, from->samples, o));
      return [&image, from, values, w, h] { image.stage(w, h, *from, *values, 1.0f); };  // background: unoccluded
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
    AoPush push{{radius(frame.settings, frame.setup.gpu->scene(), rung), param(frame.settings, "strength"), kSinBias, float(stride)},
                {int32_t(w), int32_t(h), int32_t(g.width()), int32_t(g.height())}};
    ResourceId depth = frame.board.at("gbuffer.depth"), normal = frame.board.at("gbuffer.normal");
    ImageInfo info;
    info.format = kAoFormat;
    info.scale = 1.0f / float(stride);
    ResourceId view_z = g.create_image("ao.view_z", info);
    // A traced rung's rays are its raw estimate, uploaded at the AO's size.
    ResourceId raw = traced(rung) ? traced_.add_upload(g, "ao.traced", "ao.raw", 1.0f, f.sample.resolve, info.scale)
                                  : g.create_image("ao.raw", info);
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
    if (!traced(rung)) {  // the screen-space estimate; a traced rung uploaded its rays above
      vk::SpecConstants spec = ssao ? vk::SpecConstants{{0, uint32_t(rung.params.at("samples"))}}
                                    : vk::SpecConstants{{0, uint32_t(rung.params.at("directions"))},
                                                        {1, uint32_t(rung.params.at("steps"))}, {2, stride}};
      const bool gtao = rung.params.count("gtao") > 0;
      const passes::ComputePass* estimate = ssao ? &ssao_ : gtao ? &gtao_ : &hbao_;
      g.add_pass(
          ssao ? "ao.ssao" : gtao ? "ao.gtao" : "ao.hbao",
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
    }
    const passes::ComputePass* blur = half ? &blur_half_ : &blur_;
    vk::SpecConstants blur_spec{{0, traced(rung) ? 1u : 0u}, {1, stride}};
    pass("ao.blur", {view_z, raw, normal}, blurred, [=, &f](VkCommandBuffer cmd, const PassResources& res) {
      blur->dispatch(cmd, f, {sampled(res, view_z), sampled(res, raw), storage(res, blurred), sampled(res, normal)}, &push, gx, gy,
                     1, blur_spec);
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
  static float radius(const FrameSettings& settings, const scene::Scene& scene, const Rung& rung) {
    const scene::Bounds& b = scene.bounds;
    float diagonal = b.empty() ? 1.0f : glm::length(b.max - b.min);
    if (!(diagonal > 0.0f) || !std::isfinite(diagonal)) diagonal = 1.0f;
    bool rays = traced(rung) || rung.name == "reference";
    return param(settings, "radius", (rays ? kTracedRadiusFraction : kDefaultRadiusFraction) * diagonal);
  }

  mutable HostImage reference_, traced_;  // the host stages' results

  passes::ComputePass hbao_, gtao_, ssao_, blur_, blur_half_, linearize_, upsample_;
};

}  // namespace

std::unique_ptr<Effect> make_ao(const EffectDevice& device) {
  auto e = std::make_unique<AoEffect>(device);
  e->light_transport().blackboard({"gbuffer.depth", "gbuffer.normal"}, {"ao", "ao.half"});
  return e;
}

}  // namespace showroom::effects
