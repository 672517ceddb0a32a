#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "tonemap.glsl"
// HDR -> display, as its own pass: for the frames whose HDR image is also read (an HDR output, a
// post effect, forward-blended materials); the others tone-map in their last pass.
layout(set = 1, binding = 0) uniform sampler2D hdr;
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;

void main() { o_color = display_from_hdr(texelFetch(hdr, ivec2(gl_FragCoord.xy), 0)); }
