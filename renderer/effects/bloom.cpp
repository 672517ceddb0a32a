// `bloom`: light that spreads from bright pixels, from the HDR image before tone mapping, as a
// chain of half-size levels down and back up (shaders/bloom_down.frag, bloom_up.frag; Jimenez,
// "Next Generation Post Processing in Call of Duty: Advanced Warfare", SIGGRAPH 2014). Every
// step keeps the image's mean, so the bloom moves light without adding any; bloom_strength mixes
// it into the frame. No threshold. Rungs by the chain's depth (`on`: five levels). A request that
// names a rung gets it; a quality preset turns it on only for a frame whose emitters are brighter
// than the tone mapper's white. Alpha goes through the chain with the colour (the HDR image is
// premultiplied), so a transparent backdrop gains the glow's coverage with its light.
//
// The reference (shaders/bloom_reference.comp) is the chain's point spread function without its
// decimation: a sum of Gaussians convolved exactly at full resolution. Level k of the chain is the
// frame blurred by every step down to it and back up: a down step from a level of texel size s
// adds a variance of 1.75 s^2 (the 13 taps: a 4x4 box of weight 1/2 and four offset by one
// texel), an up step into it 0.6875 (2s)^2 (the tent's 1/2 and the bilinear taps' 3/16), so
// sigma_k^2 = 1.5 (4^k - 1) pixels^2. The up chain's averaging weighs level k by 2^-k and the
// last by 2^-(L-1). test_bloom checks the sum against the chain's own second moment.
#include <algorithm>
#include <array>
#include <cmath>

#include "effects/bloom_params.h"
#include "effects/effect.h"

namespace showroom::effects {

namespace {
constexpr double kDefaultStrength = declared(params::bloom, "strength").fallback;

class BloomEffect : public Effect {
 public:
  explicit BloomEffect(const EffectDevice& d)
      : Effect({"bloom",
                "light spread from bright pixels: an energy-keeping chain of half-size levels down and up, mixed in by "
                "bloom_strength",
                Stage::post,
                {{"3", "three levels (to 1/8 of the frame)", {{"levels", 3}}},
                 {"4", "four levels (to 1/16)", {{"levels", 4}}},
                 {"on", "five levels (to 1/32): the default", {{"levels", 5}}},
                 {"6", "six levels (to 1/64)", {{"levels", 6}}},
                 {"7", "seven levels (to 1/128)", {{"levels", 7}}},
                 {"reference", "seven levels' Gaussians convolved exactly at full resolution, separably, with no decimation",
                  {{"levels", 7}, {"reference", 1}}}},
                {{Quality::high, "on"}, {Quality::reference, "reference"}},
                Output::color,
                "reference",
                {},
                true}),
        down_(d.device, d.layouts, "bloom_down.frag", 1, {passes::kHdrFormat}, passes::FullscreenPass::Filter::linear),
        up_(d.device, d.layouts, "bloom_up.frag", 2, {passes::kHdrFormat}, passes::FullscreenPass::Filter::linear),
        last_(d.device, d.layouts, "bloom_up.frag", 2, {passes::kHdrFormat}, passes::FullscreenPass::Filter::linear,
              VK_FORMAT_UNDEFINED, 0, passes::FullscreenPass::Pixels::all, vk::SpecConstants{{0, 1}}),
        reference_(d.device, d.layouts, "bloom_reference.comp",
                   {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                    VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE},
                   sizeof(ReferencePush)) {}

  // Level k's variance in pixels^2 and its weight in a chain of `levels` (see the header).
  static double level_variance(int k) { return 1.5 * (std::ldexp(1.0, 2 * k) - 1.0); }
  static double level_weight(int k, int levels) { return std::ldexp(1.0, -(k < levels ? k : levels - 1)); }

  bool called_for(const EffectFrame& frame) const override {
    // Asked for by name (a rung the time budget picked says so in `why`: that is the preset's choice).
    auto it = frame.settings.effects.find("bloom");
    if (it != frame.settings.effects.end() && !it->second.rung.empty() && it->second.why.empty()) return true;
    return brightest_emitter(frame) * frame.setup.constants.tonemap.x > 1.0f;  // the exposure resolved
  }
  std::string why_not(const EffectFrame&) const override {
    return "off: no emitter is brighter than the tone mapper's white (effects=bloom:on asks for it)";
  }

  void add(EffectFrame& frame, const Rung& rung) const override {
    FrameGraph& g = frame.graph;
    passes::FrameSetup& f = frame.setup;
    f.constants.bloom.x = float(effect_param(frame.settings, "bloom", "strength", kDefaultStrength));
    // No level below 1x1: a 64x64 frame has six.
    int most = int(std::floor(std::log2(double(std::max(1u, std::min(g.width(), g.height()))))));
    int levels = std::clamp(int(rung.params.at("levels")), 1, std::max(1, most));
    ResourceId hdr = frame.board.at("hdr");
    if (rung.params.count("reference")) {
      add_reference(frame, hdr, levels);
      return;
    }
    std::vector<ResourceId> down;
    ResourceId src = hdr;
    for (int k = 1; k <= levels; ++k) {
      ResourceId dst = g.create_image("bloom.down." + std::to_string(k),
                                      ImageInfo{passes::kHdrFormat, SizeClass::frame, std::ldexp(1.0f, -k)});
      add_draw(g, f, "bloom.down." + std::to_string(k), down_, {src}, dst);
      down.push_back(dst);
      src = dst;
    }
    // Up: each level averaged with the one below, upsampled; the last step mixes into the frame.
    ResourceId below = down.back();
    for (int k = levels - 1; k >= 1; --k) {
      ResourceId dst = g.create_image("bloom.up." + std::to_string(k),
                                      ImageInfo{passes::kHdrFormat, SizeClass::frame, std::ldexp(1.0f, -k)});
      add_draw(g, f, "bloom.up." + std::to_string(k), up_, {down[size_t(k - 1)], below}, dst);
      below = dst;
    }
    ResourceId out = g.create_image("bloom.hdr", passes::kHdrFormat);
    add_draw(g, f, "bloom.mix", last_, {hdr, below}, out);
    frame.board["hdr"] = out;
    frame.note = std::to_string(levels) + " levels, strength " + std::to_string(f.constants.bloom.x);
  }

 private:
  // The largest emissive component among the frame's drawn materials.
  static float brightest_emitter(const EffectFrame& frame) {
    const passes::FrameSetup& f = frame.setup;
    if (!f.gpu) return 0.0f;
    const auto& materials = f.gpu->scene().materials;
    float most = 0.0f;
    for (uint32_t m : f.draw_material)
      if (m < materials.size()) {
        const glm::vec3& e = materials[m].emissive;
        float v = std::max(e.r, std::max(e.g, e.b));
        if (std::isfinite(v)) most = std::max(most, v);
      }
    return most;
  }

  static void add_draw(FrameGraph& g, const passes::FrameSetup& f, const std::string& name, const passes::FullscreenPass& pass,
                       std::vector<ResourceId> inputs, ResourceId out) {
    g.add_pass(
        name,
        [&](PassBuilder& b) {
          for (ResourceId i : inputs) b.read(i);
          b.write_color(out, true);
        },
        [&pass, &f, inputs](VkCommandBuffer cmd, const PassResources& res) { pass.record(cmd, res, f, inputs); });
  }

  struct ReferencePush {
    int32_t mode, radius, unused, has_sum;
    float sigma, weight, strength, unused2;
  };

  void add_reference(EffectFrame& frame, ResourceId hdr, int levels) const {
    FrameGraph& g = frame.graph;
    passes::FrameSetup& f = frame.setup;
    const uint32_t gx = (g.width() + 7) / 8, gy = (g.height() + 7) / 8;
    ResourceId sum = hdr;  // none yet (has_sum 0)
    int widest = 0;
    for (int k = 1; k <= levels; ++k) {
      const float sigma = float(std::sqrt(level_variance(k)));
      const int radius = int(std::ceil(4.0f * sigma));
      widest = radius;
      const bool last = k == levels;
      ReferencePush h{0, radius, 0, 0, sigma, 0.0f, 0.0f, 0.0f};
      ReferencePush v{last ? 2 : 1, radius, 0, k > 1, sigma, float(level_weight(k, levels)), f.constants.bloom.x, 0.0f};
      const std::string level = std::to_string(k);
      ResourceId across = g.create_image("bloom.reference.h." + level, passes::kHdrFormat);
      ResourceId out = g.create_image(last ? "bloom.hdr" : "bloom.reference.sum." + level, passes::kHdrFormat);
      add_dispatch(g, f, "bloom.reference.h." + level, {hdr, hdr, hdr}, across, h, gx, gy);
      add_dispatch(g, f, "bloom.reference.v." + level, {across, sum, hdr}, out, v, gx, gy);
      sum = out;
    }
    frame.board["hdr"] = sum;
    frame.note = "reference: " + std::to_string(levels) + " Gaussians at full resolution, the widest " + std::to_string(2 * widest + 1) +
                 " taps a pass, strength " + std::to_string(f.constants.bloom.x);
  }

  void add_dispatch(FrameGraph& g, const passes::FrameSetup& f, const std::string& name, std::array<ResourceId, 3> inputs,
                    ResourceId out, ReferencePush push, uint32_t gx, uint32_t gy) const {
    g.add_pass(
        name,
        [&](PassBuilder& b) {
          for (size_t i = 0; i < inputs.size(); ++i)
            if (std::find(inputs.begin(), inputs.begin() + i, inputs[i]) == inputs.begin() + i) b.read(inputs[i]);
          b.write(out, Use::storage_write);
        },
        [this, &f, inputs, out, push, gx, gy](VkCommandBuffer cmd, const PassResources& res) {
          auto sampled = [&](ResourceId id) { return passes::Binding::sampled(res.view(id), f.point_sampler); };
          reference_.dispatch(cmd, f, {sampled(inputs[0]), sampled(inputs[1]), sampled(inputs[2]), passes::Binding::storage(res.view(out))},
                              &push, gx, gy);
        },
        PassKind::compute);
  }

  passes::FullscreenPass down_, up_, last_;
  passes::ComputePass reference_;
};
}  // namespace

std::unique_ptr<Effect> make_bloom(const EffectDevice& device) {
  auto e = std::make_unique<BloomEffect>(device);
  e->blackboard({"hdr"}, {"hdr"});
  return e;
}

}  // namespace showroom::effects
