#include "effects/scene_state.h"

#include "environment/gpu_environment.h"
#include "gpu_scene.h"

namespace showroom::effects {

std::string scene_state_key(const EffectFrame& frame) {
  const passes::FrameSetup& f = frame.setup;
  std::string k;
  append_key(k, f.gpu->uid());
  append_key(k, f.draw_material.size());
  for (uint32_t m : f.draw_material) append_key(k, m);
  append_key(k, f.environment ? f.environment->uid() : uint64_t(0));
  append_key(k, glm::vec3(f.constants.env));  // intensity and rotation (w is the background, not light)
  for (const scene::Light& l : f.lights) {
    append_key(k, l.type), append_key(k, l.color), append_key(k, l.intensity), append_key(k, l.range), append_key(k, l.inner_cone);
    append_key(k, l.outer_cone), append_key(k, l.position), append_key(k, l.direction);
  }
  // The stage: the probes capture it, the bounce's grid stands on it and sees it.
  append_key(k, f.stage.kind), append_key(k, f.stage.centre), append_key(k, f.stage.radius);
  append_key(k, f.constants.stage_surface);
  for (const MaterialOverride& o : frame.settings.materials) {
    append_key(k, o.material), append_key(k, o.base_color), append_key(k, o.metallic), append_key(k, o.roughness), append_key(k, o.emissive);
    append_key(k, o.clearcoat), append_key(k, o.clearcoat_roughness), append_key(k, o.flake_density), append_key(k, o.flake_size);
    append_key(k, o.flake_roughness), append_key(k, o.flip_strength), append_key(k, o.flake_color), append_key(k, o.flip_color);
    append_key(k, o.sheen_color), append_key(k, o.sheen_roughness);
  }
  return k;
}

}  // namespace showroom::effects
