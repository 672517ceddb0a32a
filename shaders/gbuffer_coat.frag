#version 460
#extension GL_GOOGLE_include_directive : require
#define SR_GBUFFER_COAT
#include "gbuffer_body.glsl"
