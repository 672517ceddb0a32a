#pragma once
// The ibl effect's request parameters (core/effect_param.h).
#include "core/effect_param.h"

namespace showroom::effects::params {

inline constexpr EffectParam ibl[] = {
    {"ibl_samples", "ibl", "samples", 2, 65536, 1024, "1024", "samples per pixel of ibl:reference (on the GPU)", true},
};

}  // namespace showroom::effects::params
