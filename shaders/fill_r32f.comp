#version 460
// Fills a single-channel float storage image with one value (passes::ConstantPass).
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0, r32f) uniform writeonly image2D dst;
layout(push_constant) uniform Push {
  vec4 value;
  ivec4 extent;
} p;
void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= p.extent.x || px.y >= p.extent.y) return;
  imageStore(dst, px, vec4(p.value.x));
}
