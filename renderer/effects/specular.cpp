// `specular`: the lobe of direct specular (every punctual light, in the lighting and forward
// passes; the environment's specular is the ibl effect's). Off is GGX, as the rung `ggx`;
// `blinn-phong` is the Porsche showcase's normalized Blinn-Phong (shaders/include/brdf.glsl's
// dv_blinn_phong), meant as the cheaper lobe; on lavapipe it is not cheaper (docs/materials.md). It adds no pass: it picks the lobe through the frame constants, so its cost is
// the lighting pass's (EffectInfo::measured_passes) and the ladder measures it against `ggx`.
#include "effects/effect.h"

namespace showroom::effects {

namespace {
EffectInfo specular_info() {
  EffectInfo i{"specular",
               "the lobe of direct specular from punctual lights: GGX, or the Porsche showcase's normalized Blinn-Phong",
               Stage::before_lighting,
               {{"blinn-phong", "normalized Blinn-Phong (Hoffman 2010), power 2/alpha^2 - 2 from the roughness",
                 {{"lobe", SR_SPECULAR_BLINN_PHONG}}},
                {"ggx", "GGX with the height-correlated Smith visibility: the default", {{"lobe", SR_SPECULAR_GGX}}}},
               {},  // no preset: GGX unless a request names blinn-phong (specular= or effects=)
               Output::specular};
  i.reference = "ggx";
  i.measured_passes = {"lighting"};
  return i;
}

class SpecularEffect : public Effect {
 public:
  SpecularEffect() : Effect(specular_info()) {}

  bool called_for(const EffectFrame& frame) const override {
    return frame.setup.constants.counts.x > 0 && (!frame.setup.opaque_draws.empty() || !frame.setup.blend_draws.empty());
  }
  std::string why_not(const EffectFrame& frame) const override {
    return frame.setup.constants.counts.x > 0 ? "off: nothing drawn to light" : "off: no punctual light in this frame";
  }

  void add(EffectFrame& frame, const Rung& rung) const override {
    frame.setup.constants.shading.x = int32_t(rung.params.at("lobe"));
  }
};
}  // namespace

std::unique_ptr<Effect> make_specular(const EffectDevice&) {
  auto e = std::make_unique<SpecularEffect>();
  e->light_transport();
  return e;
}

}  // namespace showroom::effects
