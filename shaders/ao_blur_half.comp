#version 460
#extension GL_GOOGLE_include_directive : require
// The depth-aware blur at half size: visibility and the texel's view z, packed for the
// depth-aware upsampling (include/ao_upsample.glsl) in ao_upsample.comp and the lighting.
#define AO_OUT_FORMAT rg32f
#include "ao_blur.glsl"
