#pragma once
// The ibl effect's request parameters (core/effect_param.h).
#include "core/effect_param.h"

namespace showroom::effects::params {

inline constexpr EffectParam ibl[] = {
    {"ibl_samples", "ibl", "samples", 2, 65536, 1024, "1024", "samples per pixel of ibl:reference (on the GPU)", true},
    {"ibl_fuse", "ibl", "fuse", 0, 1, 1, "1",
     "1: ibl:prefiltered is looked up inside the lighting pass where no effect reads the environment's light apart (no "
     "floor reflection); 0: always its own pass, ibl.prefiltered",
     true},
};

}  // namespace showroom::effects::params
