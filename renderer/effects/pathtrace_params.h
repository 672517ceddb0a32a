#pragma once
// The pathtrace effect's request parameters (core/effect_param.h).
#include "core/effect_param.h"

namespace showroom::effects::params {

inline constexpr EffectParam pathtrace[] = {
    {"bounces", "pathtrace", "bounces", 0, 64, kComputed, "8 (pathtrace:direct: 0)",
     "the path tracer's bounces (quality=reference): 0 is direct light only, the rasterizer's light model", true},
    {"trace_samples", "pathtrace", "samples", 1, 65536, kComputed, "64, fewer where they do not fit",
     "paths per pixel of the path tracer; a request's pixels x samples x (bounces + 1) must stay within 2^27 (413)", true},
    {"clamp", "pathtrace", "clamp", 0, 1e9, 0, "0 (none)",
     "the path tracer clamps each indirect contribution's largest channel at this (biased, less noise); 0: no clamping"},
    {"trace_seed", "pathtrace", "seed", 0, 16777216, 0, "0",
     "the path tracer's random seed, 0 to 2^24 (exact in the float it is parsed to)", true},
};

}  // namespace showroom::effects::params
