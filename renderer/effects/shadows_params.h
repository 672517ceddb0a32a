#pragma once
// The shadows effect's request parameters and its output (core/effect_param.h).
#include "core/effect_param.h"

namespace showroom::effects::params {

inline constexpr EffectParam shadows[] = {
    {"shadow_rays", "shadows", "rays", 1, 4096, 128, "128", "rays per pixel of shadows:reference (Embree, on the CPU)", true},
    {"shadow_cache", "shadows", "cache", 0, 1, 1, "1",
     "1: a map fitted to the scene is drawn once and kept while the scene, what casts and the light stay (a close-up still gets "
     "its own fit); 0: every map fitted to the view and drawn every frame",
     true},
};

}  // namespace showroom::effects::params

namespace showroom::effects::outputs {

inline constexpr EffectOutput shadows[] = {
    {"shadow", "shadows", "shadow", 1, 1.0, "shadow.lit", true,
     "the shadowed light's visibility, 0 (shadowed) to 1 (lit); background 1"},
};

}  // namespace showroom::effects::outputs
