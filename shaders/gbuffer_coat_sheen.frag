#version 460
#extension GL_GOOGLE_include_directive : require
#define SR_GBUFFER_COAT
#define SR_GBUFFER_SHEEN
#include "gbuffer_body.glsl"
