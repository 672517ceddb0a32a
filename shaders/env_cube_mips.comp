#version 460
// One mip of an environment's source cube from the one above it: 2x2 averages per face.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0) uniform sampler2DArray src;  // the mip above, all six faces
layout(set = 1, binding = 1, rgba32f) uniform writeonly image2DArray dst;

void main() {
  ivec3 p = ivec3(gl_GlobalInvocationID);
  ivec2 size = imageSize(dst).xy;
  if (p.x >= size.x || p.y >= size.y) return;
  ivec2 q = 2 * p.xy;
  vec4 s = texelFetch(src, ivec3(q, p.z), 0) + texelFetch(src, ivec3(q + ivec2(1, 0), p.z), 0) +
           texelFetch(src, ivec3(q + ivec2(0, 1), p.z), 0) + texelFetch(src, ivec3(q + ivec2(1, 1), p.z), 0);
  imageStore(dst, p, vec4(s.rgb * 0.25, 1.0));
}
