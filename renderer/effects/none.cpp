// `none`: the effect that proves the render path. On only when a request names one of its rungs
// (no quality level picks it), it adds post passes that copy the HDR image into images of their own, and the passes
// after it (tone mapping, the HDR output) read the last copy. The picture does not change.
// Rung `copy` adds one pass; `chain` adds `passes` of them (a long frame for the timers);
// `copy-compute` is `copy` as a compute shader (none_copy.comp), to weigh the two kinds of pass
// on a device (docs/benchmarks.md).
#include <array>

#include "effects/effect.h"

namespace showroom::effects {

namespace {
class NoneEffect : public Effect {
 public:
  explicit NoneEffect(const EffectDevice& d)
      : Effect({"none",
                "copies the HDR image; shows how an effect plugs in",
                Stage::post,
                {{"copy", "one fullscreen copy", {{"passes", 1}}},
                 {"chain", "forty copies in a row", {{"passes", 40}}},
                 {"copy-compute", "one copy as a compute shader (image load and store)", {{"passes", 1}, {"compute", 1}}}},
                {},  // no preset: it runs only when a request names a rung
                std::nullopt}),
        pass_(d.device, d.layouts, "none.frag", 1, {passes::kHdrFormat}),
        compute_(d.device, d.layouts, "none_copy.comp", {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE},
                 sizeof(int32_t) * 4) {}

  bool called_for(const EffectFrame&) const override { return true; }

  void add(EffectFrame& frame, const Rung& rung) const override {
    const passes::FrameSetup& f = frame.setup;
    int n = int(rung.params.at("passes"));
    bool compute = rung.params.count("compute") != 0;
    for (int i = 0; i < n; ++i) {
      ResourceId in = frame.board.at("hdr");
      std::string suffix = n == 1 ? "" : "." + std::to_string(i);
      ResourceId out = frame.graph.create_image("none.hdr" + suffix, passes::kHdrFormat);
      frame.board["hdr"] = out;
      if (compute) {
        std::array<int32_t, 4> extent{int32_t(frame.graph.width()), int32_t(frame.graph.height()), 0, 0};
        uint32_t gx = (frame.graph.width() + 7) / 8, gy = (frame.graph.height() + 7) / 8;
        frame.graph.add_pass(
            "none.copy-compute" + suffix,
            [&](PassBuilder& b) {
              b.read(in, Use::storage_read);
              b.write(out, Use::storage_write);
            },
            [this, &f, in, out, extent, gx, gy](VkCommandBuffer cmd, const PassResources& res) {
              compute_.dispatch(cmd, f, {passes::Binding::storage(res.view(in)), passes::Binding::storage(res.view(out))},
                                extent.data(), gx, gy);
            },
            PassKind::compute);
        continue;
      }
      frame.graph.add_pass(
          "none.copy" + suffix,
          [&](PassBuilder& b) {
            b.read(in);
            b.write_color(out, true);
          },
          [this, &f, in](VkCommandBuffer cmd, const PassResources& res) { pass_.record(cmd, res, f, {in}); });
    }
  }

 private:
  passes::FullscreenPass pass_;
  passes::ComputePass compute_;
};
}  // namespace

std::unique_ptr<Effect> make_none(const EffectDevice& device) {
  auto e = std::make_unique<NoneEffect>(device);
  e->blackboard({"hdr"}, {"hdr"});
  return e;
}

}  // namespace showroom::effects
