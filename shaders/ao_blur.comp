#version 460
#extension GL_GOOGLE_include_directive : require
// The depth-aware blur at the frame's size: visibility alone (include/ao_blur.glsl).
#define AO_OUT_FORMAT r32f
#include "ao_blur.glsl"
