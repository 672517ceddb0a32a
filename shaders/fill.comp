#version 460
// Fills a storage image: a constant colour (push constant), or in variant GRADIENT = 1 the
// texel centres' (u, v) over the extent. A utility of the frame graph's tests and of effects that
// start an image from a known value.
layout(local_size_x = 8, local_size_y = 8) in;
layout(constant_id = 0) const int GRADIENT = 0;
layout(set = 1, binding = 0, rgba16f) uniform writeonly image2D dst;
layout(push_constant) uniform Push {
  vec4 color;
  ivec4 extent;  // xy: the image's size
} p;
void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= p.extent.x || px.y >= p.extent.y) return;
  vec4 c = GRADIENT == 0 ? p.color : vec4((vec2(px) + 0.5) / vec2(p.extent.xy), 0.0, 1.0);
  imageStore(dst, px, c);
}
