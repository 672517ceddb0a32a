#version 460
// The `none` effect's copy as a compute shader (renderer/effects/none.cpp, rung copy-compute):
// beside none.frag, what a compute pass with image loads costs against a fragment pass with
// texelFetch on this device.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0, rgba16f) uniform readonly image2D src;
layout(set = 1, binding = 1, rgba16f) uniform writeonly image2D dst;
layout(push_constant) uniform Push {
  ivec4 extent;  // xy: the image's size
} p;
void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= p.extent.x || px.y >= p.extent.y) return;
  imageStore(dst, px, imageLoad(src, px));
}
