// Set 0 of every pass: per-frame camera constants and the light list.
#include "shared_structs.h"
layout(set = 0, binding = 0, std140) uniform FrameBlock { FrameUniforms frame; };
layout(set = 0, binding = 1, std430) readonly buffer LightBlock { LightData lights[]; };
