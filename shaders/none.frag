#version 460
// The `none` effect's copy (renderer/effects/none.cpp).
layout(set = 1, binding = 0) uniform sampler2D hdr;
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_hdr;
void main() { o_hdr = texelFetch(hdr, ivec2(gl_FragCoord.xy), 0); }
