// `none`: the effect that proves the render path. On only when a request names one of its rungs
// (no quality level picks it), it adds post passes that copy the HDR image into images of their own, and the passes
// after it (tone mapping, the HDR output) read the last copy. The picture does not change.
// Rung `copy` adds one pass; `chain` adds `passes` of them (a long frame for the timers).
#include "effects/effect.h"

namespace showroom::effects {

namespace {
class NoneEffect : public Effect {
 public:
  explicit NoneEffect(const EffectDevice& d)
      : Effect({"none",
                "copies the HDR image; shows how an effect plugs in",
                Stage::post,
                {{"copy", "one fullscreen copy", {{"passes", 1}}}, {"chain", "forty copies in a row", {{"passes", 40}}}},
                {},  // no preset: it runs only when a request names a rung
                std::nullopt}),
        pass_(d.device, d.layouts, "none.frag", 1, {passes::kHdrFormat}) {}

  bool called_for(const EffectFrame&) const override { return true; }

  void add(EffectFrame& frame, const Rung& rung) const override {
    const passes::FrameSetup& f = frame.setup;
    int n = int(rung.params.at("passes"));
    for (int i = 0; i < n; ++i) {
      ResourceId in = frame.board.at("hdr");
      std::string suffix = n == 1 ? "" : "." + std::to_string(i);
      ResourceId out = frame.graph.create_image("none.hdr" + suffix, passes::kHdrFormat);
      frame.graph.add_pass(
          "none.copy" + suffix,
          [&](PassBuilder& b) {
            b.read(in);
            b.write_color(out, true);
          },
          [this, &f, in](VkCommandBuffer cmd, const PassResources& res) { pass_.record(cmd, res, f, {in}); });
      frame.board["hdr"] = out;
    }
  }

 private:
  passes::FullscreenPass pass_;
};
}  // namespace

std::unique_ptr<Effect> make_none(const EffectDevice& device) { return std::make_unique<NoneEffect>(device); }

}  // namespace showroom::effects
