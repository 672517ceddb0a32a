#version 460
// Half the size: the linear sampler at the centre of each output texel, the corner of four source
// texels, gives their average (a 2x2 box). Reads a one-mip view of the source: mip chains.
layout(set = 1, binding = 0) uniform sampler2D src;
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;
void main() { o_color = textureLod(src, v_uv, 0.0); }
