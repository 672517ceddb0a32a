#pragma once
// The shadows effect's request parameters (core/effect_param.h).
#include "core/effect_param.h"

namespace showroom::effects::params {

inline constexpr EffectParam shadows[] = {
    {"shadow_rays", "shadows", "rays", 1, 4096, 128, "128", "rays per pixel of shadows:reference (Embree, on the CPU)"},
};

}  // namespace showroom::effects::params
