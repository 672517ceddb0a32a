// `aa`: anti-aliasing by jittered samples of the whole frame. samples-N renders the frame N times,
// each with its projection shifted by a sub-pixel offset, and accumulates the HDR images with a
// Blackman-Harris pixel filter of radius 1.5 px (blackman_harris below; shaders/aa_accumulate.comp)
// in a history image;
// the last render resolves them (shaders/aa_resolve.comp) into the HDR image that tone mapping
// and the colour output read. Offsets: the Halton (2, 3) sequence rotated by half a pixel
// (Cranley-Patterson), so sample 0 is the pixel centre; it runs first, and the AOVs come from it
// (depth and ids at the pixel centre: the nearest sample, never an average). A stream session
// whose view rests adds samples one job at a time into sums of its own (Renderer::refine).
#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "effects/effect.h"

namespace showroom::effects {

namespace {

struct AccumulatePush {
  float wx[4];  // the filter's taps at -1, 0, 1 pixels (+ the jitter); w: 1 for the first sample
  float wy[4];
  int32_t extent[4];
};

// The pixel filter: Blackman-Harris (Harris 1978, "On the use of windows for harmonic analysis
// with the discrete Fourier transform"), 4 terms, radius 1.5 px, separable. Non-negative, so a
// 1e4 highlight next to black does not ring.
constexpr float kFilterRadius = 1.5f;
float blackman_harris(float x) {
  if (std::abs(x) >= kFilterRadius) return 0.0f;
  const float t = 2.0f * 3.14159265f * (x + kFilterRadius) / (2.0f * kFilterRadius);
  return std::max(0.0f, 0.35875f - 0.48829f * std::cos(t) + 0.14128f * std::cos(2.0f * t) - 0.01168f * std::cos(3.0f * t));
}
struct ResolvePush {
  int32_t extent[4];
};

constexpr VkDescriptorType kSampled = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
constexpr VkDescriptorType kStorage = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;

float halton(uint32_t i, uint32_t base) {
  float f = 1.0f, r = 0.0f;
  for (; i > 0; i /= base) {
    f /= float(base);
    r += f * float(i % base);
  }
  return r;
}

EffectInfo aa_info() {
  EffectInfo i{"aa",
               "anti-aliasing: N jittered renders of the whole frame, filtered (Blackman-Harris, radius 1.5 px) in linear HDR",
               Stage::post,
               {{"none", "one sample at the pixel centre (no anti-aliasing)", {{"samples", 1}}},
                {"fxaa", "FXAA on the tone-mapped image (Lottes 2011): one sample, edges blended along their direction",
                 {{"samples", 1}}, Stage::display},
                {"samples-4", "4 jittered renders", {{"samples", 4}}},
                {"samples-16", "16 jittered renders", {{"samples", 16}}},
                {"samples-64", "64 jittered renders", {{"samples", 64}}},
                {"reference", "256 jittered renders", {{"samples", 256}}}},
               // FXAA at every raster level (issue 39; docs/aa.md has the ladder that chose it): a
               // jittered sample costs a whole frame, and high's traced rungs would trace again
               // for each. quality=reference is the path tracer's, whose samples are jittered
               // across each pixel already. A request names more (effects=aa:samples-16, samples=16).
               {{Quality::draft, "fxaa"}, {Quality::balanced, "fxaa"}, {Quality::high, "fxaa"}},
               Output::color};
  i.measured_passes = {"*"};  // its cost is every pass, once per sample
  i.display_output = true;    // measured as seen: fxaa acts on the display image
  return i;
}

class AaEffect : public Effect {
 public:
  explicit AaEffect(const EffectDevice& d)
      : Effect(aa_info()),
        accumulate_(d.device, d.layouts, "aa_accumulate.comp", {kSampled, kSampled, kSampled, kStorage, kStorage},
                    sizeof(AccumulatePush)),
        resolve_(d.device, d.layouts, "aa_resolve.comp", {kSampled, kSampled, kStorage}, sizeof(ResolvePush)),
        fxaa_(d.device, d.layouts, "aa_fxaa.frag", 1, {passes::kDisplayFormat}, passes::FullscreenPass::Filter::linear) {}

  bool called_for(const EffectFrame&) const override { return true; }
  // aa:none has nothing to do: not a post effect, so the lighting may still tone-map in place.
  bool called_for_at(const EffectFrame&, const Rung& rung) const override { return rung.name != "none"; }
  std::string why_not_at(const EffectFrame&, const Rung&) const override { return "off: aa:none, one sample at the pixel centre"; }

  uint32_t frame_samples(const Rung& rung, const FrameSettings& settings) const override {
    double n = rung.params.at("samples");
    // Every sample is a whole frame on the one render thread: at most 2^28 pixel samples a
    // request (256 samples at 1024x768 is 2^27.6).
    if (n * double(settings.width) * settings.height > 268435456.0)
      throw too_large("aa would render " + std::to_string(uint64_t(n) * settings.width * settings.height) +
                      " pixel samples (samples x pixels); the limit is 2^28: lower samples or the size");
    return uint32_t(n);
  }

  // The offset of sample i in pixels, in [-0.5, 0.5): sample 0 is the centre.
  glm::vec2 sample_jitter(uint32_t i) const override {
    return {std::fmod(halton(i, 2) + 0.5f, 1.0f) - 0.5f, std::fmod(halton(i, 3) + 0.5f, 1.0f) - 0.5f};
  }

  void add(EffectFrame& frame, const Rung& rung) const override {
    const passes::FrameSetup& f = frame.setup;
    if (rung.name == "fxaa") return add_fxaa(frame);
    if (f.sample.count <= 1) return;
    FrameGraph& g = frame.graph;
    ResourceId hdr = frame.board.at("hdr");
    ResourceId sum = g.create_history("aa.sum" + f.sample.history, {VK_FORMAT_R32G32B32A32_SFLOAT});
    ResourceId weight = g.create_history("aa.weight" + f.sample.history, {VK_FORMAT_R32_SFLOAT});
    ResourceId prev_sum = g.history_of(sum), prev_weight = g.history_of(weight);
    bool first = f.sample.index == 0, last = f.sample.resolve;
    // Jitter in [-0.5, 0.5) and radius 1.5: only the neighbours at -1, 0, 1 reach a pixel.
    AccumulatePush push{};
    for (int d = -1; d <= 1; ++d) {
      push.wx[d + 1] = blackman_harris(float(d) + f.sample.jitter.x);
      push.wy[d + 1] = blackman_harris(float(d) + f.sample.jitter.y);
    }
    push.wx[3] = first ? 1.0f : 0.0f;
    push.extent[0] = int32_t(g.width());
    push.extent[1] = int32_t(g.height());
    uint32_t gx = (g.width() + 7) / 8, gy = (g.height() + 7) / 8;
    g.add_pass(
        "aa.accumulate",
        [&](PassBuilder& b) {
          b.read(hdr);
          b.read(prev_sum);
          b.read(prev_weight);
          b.write(sum, Use::storage_write);
          b.write(weight, Use::storage_write);
        },
        [=, this, &f](VkCommandBuffer cmd, const PassResources& res) {
          accumulate_.dispatch(cmd, f,
                               {passes::Binding::sampled(res.view(hdr), f.point_sampler),
                                passes::Binding::sampled(res.view(prev_sum), f.point_sampler),
                                passes::Binding::sampled(res.view(prev_weight), f.point_sampler),
                                passes::Binding::storage(res.view(sum)), passes::Binding::storage(res.view(weight))},
                               &push, gx, gy);
        },
        PassKind::compute);
    frame.note = "sample " + std::to_string(f.sample.index + 1) + " of " + std::to_string(f.sample.count);
    if (!last) return;
    ResourceId out = g.create_image("aa.hdr", passes::kHdrFormat);
    ResolvePush rp{{int32_t(g.width()), int32_t(g.height()), 0, 0}};
    g.add_pass(
        "aa.resolve",
        [&](PassBuilder& b) {
          b.read(sum);
          b.read(weight);
          b.write(out, Use::storage_write);
        },
        [=, this, &f](VkCommandBuffer cmd, const PassResources& res) {
          resolve_.dispatch(cmd, f,
                            {passes::Binding::sampled(res.view(sum), f.point_sampler),
                             passes::Binding::sampled(res.view(weight), f.point_sampler), passes::Binding::storage(res.view(out))},
                            &rp, gx, gy);
        },
        PassKind::compute);
    frame.board["hdr"] = out;
  }

 private:
  void add_fxaa(EffectFrame& frame) const {
    const passes::FrameSetup& f = frame.setup;
    ResourceId in = frame.board.at("display");
    ResourceId out = frame.graph.create_image("aa.display", passes::kDisplayFormat);
    frame.graph.add_pass(
        "aa.fxaa",
        [&](PassBuilder& b) {
          b.read(in);
          b.write_color(out, true);
        },
        [this, &f, in](VkCommandBuffer cmd, const PassResources& res) { fxaa_.record(cmd, res, f, {in}); });
    frame.board["display"] = out;
  }

  passes::ComputePass accumulate_, resolve_;
  passes::FullscreenPass fxaa_;
};

}  // namespace

std::unique_ptr<Effect> make_aa(const EffectDevice& device) {
  auto e = std::make_unique<AaEffect>(device);
  e->blackboard({"hdr"}, {"hdr", "display"}, {"display"});  // display: the FXAA rung, at Stage::display
  return e;
}

}  // namespace showroom::effects
