#version 460
#extension GL_GOOGLE_include_directive : require
#include "gbuffer_body.glsl"
