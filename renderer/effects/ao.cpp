// `ao`: screen-space ambient occlusion over the G-buffer, before lighting. The lighting reads the
// visibility it leaves on the blackboard as "ao" and darkens ambient light only, never direct
// light. Rungs: `ssao` (the hemisphere baseline), `hbao-4` and `hbao-8` (Helix's normal-relative
// HBAO, shaders/ao_hbao.comp), each followed by the depth-aware 4x4 blur.
#include <glm/glm.hpp>

#include "effects/effect.h"

namespace showroom::effects {

namespace {

// shaders/include/ao.glsl's AoPush.
struct AoPush {
  float params[4];  // radius, strength, sin(bias), unused
  int32_t extent[4];
};

constexpr VkFormat kAoFormat = VK_FORMAT_R32_SFLOAT;
constexpr VkDescriptorType kSampled = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
constexpr VkDescriptorType kStorage = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
// The radius when the request gives none: this fraction of the scene bounds' diagonal.
constexpr float kDefaultRadiusFraction = 0.1f;
// HBAO's bias angle (Helix: it hides the artefacts of per-pixel normals): 10 degrees.
constexpr float kSinBias = 0.17364818f;

class AoEffect : public Effect {
 public:
  explicit AoEffect(const EffectDevice& d)
      : Effect({"ao",
                "ambient occlusion from the G-buffer: darkens ambient light where geometry is near",
                Stage::before_lighting,
                {{"ssao", "hemisphere SSAO, 16 samples, depth-aware 4x4 blur", {{"samples", 16}}},
                 {"hbao-4", "normal-relative HBAO, 4 directions x 4 steps, depth-aware 4x4 blur", {{"directions", 4}, {"steps", 4}}},
                 {"hbao-8", "normal-relative HBAO, 8 directions x 6 steps, depth-aware 4x4 blur", {{"directions", 8}, {"steps", 6}}}},
                {{Quality::draft, "hbao-4"}, {Quality::balanced, "hbao-8"}, {Quality::high, "hbao-8"}, {Quality::reference, "hbao-8"}}}),
        hbao_(d.device, d.layouts, "ao_hbao.comp", {kSampled, kSampled, kStorage}, sizeof(AoPush)),
        ssao_(d.device, d.layouts, "ao_ssao.comp", {kSampled, kSampled, kStorage}, sizeof(AoPush)),
        blur_(d.device, d.layouts, "ao_blur.comp", {kSampled, kSampled, kStorage}, sizeof(AoPush)) {}

  // Anything opaque to occlude or be occluded.
  bool called_for(const EffectFrame& frame) const override { return !frame.setup.opaque_draws.empty(); }

  void add(EffectFrame& frame, const Rung& rung) const override {
    FrameGraph& g = frame.graph;
    const passes::FrameSetup& f = frame.setup;
    AoPush push{{radius(frame), param(frame, "strength", 1.0f), kSinBias, 0.0f},
                {int32_t(g.width()), int32_t(g.height()), 0, 0}};
    ResourceId depth = frame.board.at("gbuffer.depth"), normal = frame.board.at("gbuffer.normal");
    ResourceId raw = g.create_image("ao.raw", kAoFormat), out = g.create_image("ao", kAoFormat);
    bool ssao = rung.name == "ssao";
    vk::SpecConstants spec = ssao ? vk::SpecConstants{{0, uint32_t(rung.params.at("samples"))}}
                                  : vk::SpecConstants{{0, uint32_t(rung.params.at("directions"))},
                                                      {1, uint32_t(rung.params.at("steps"))}};
    const passes::ComputePass& estimate = ssao ? ssao_ : hbao_;
    uint32_t gx = (g.width() + 7) / 8, gy = (g.height() + 7) / 8;
    g.add_pass(
        ssao ? "ao.ssao" : "ao.hbao",
        [&](PassBuilder& b) {
          b.read(depth);
          b.read(normal);
          b.write(raw, Use::storage_write);
        },
        [&estimate, &f, push, spec, depth, normal, raw, gx, gy](VkCommandBuffer cmd, const PassResources& res) {
          estimate.dispatch(cmd, f,
                            {passes::Binding::sampled(res.view(depth), f.point_sampler),
                             passes::Binding::sampled(res.view(normal), f.point_sampler), passes::Binding::storage(res.view(raw))},
                            &push, gx, gy, 1, spec);
        },
        PassKind::compute);
    g.add_pass(
        "ao.blur",
        [&](PassBuilder& b) {
          b.read(depth);
          b.read(raw);
          b.write(out, Use::storage_write);
        },
        [this, &f, push, depth, raw, out, gx, gy](VkCommandBuffer cmd, const PassResources& res) {
          blur_.dispatch(cmd, f,
                         {passes::Binding::sampled(res.view(depth), f.point_sampler),
                          passes::Binding::sampled(res.view(raw), f.point_sampler), passes::Binding::storage(res.view(out))},
                         &push, gx, gy);
        },
        PassKind::compute);
    frame.board["ao"] = out;
  }

 private:
  static float param(const EffectFrame& frame, const char* name, float fallback) {
    auto it = frame.settings.effects.find("ao");
    if (it == frame.settings.effects.end()) return fallback;
    auto p = it->second.params.find(name);
    return p == it->second.params.end() ? fallback : float(p->second);
  }
  static float radius(const EffectFrame& frame) {
    const scene::Bounds& b = frame.setup.gpu->scene().bounds;
    float diagonal = b.empty() ? 1.0f : glm::length(b.max - b.min);
    if (!(diagonal > 0.0f) || !std::isfinite(diagonal)) diagonal = 1.0f;
    return param(frame, "radius", kDefaultRadiusFraction * diagonal);
  }

  passes::ComputePass hbao_, ssao_, blur_;
};

}  // namespace

std::unique_ptr<Effect> make_ao(const EffectDevice& device) { return std::make_unique<AoEffect>(device); }

}  // namespace showroom::effects
