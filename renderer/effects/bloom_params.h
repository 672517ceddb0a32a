#pragma once
// The bloom effect's request parameters (core/effect_param.h).
#include "core/effect_param.h"

namespace showroom::effects::params {

inline constexpr EffectParam bloom[] = {
    {"bloom_strength", "bloom", "strength", 0, 1, 0.05, "0.05", "how much of the bloom is mixed into the frame (1: only the bloom)"},
};

}  // namespace showroom::effects::params
