#version 460
#extension GL_GOOGLE_include_directive : require
#include "environment.glsl"
// An environment's equirectangular image into mip 0 of its source cube (gpu_environment.cpp):
// 2x2 bilinear samples per cube texel, so no texel of the image is skipped where the cube is
// coarser than it (near the poles).
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0) uniform sampler2D equirect;
layout(set = 1, binding = 1, rgba32f) uniform writeonly image2DArray cube;
layout(push_constant) uniform Push { ivec4 size; } push;  // x face size

void main() {
  ivec3 p = ivec3(gl_GlobalInvocationID);
  int n = push.size.x;
  if (p.x >= n || p.y >= n) return;
  vec3 sum = vec3(0.0);
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      // Sub-texel positions at a quarter and three quarters: the cube texel's 2x2 grid.
      vec2 st = (vec2(p.xy) + vec2(0.25 + 0.5 * i, 0.25 + 0.5 * j)) / float(n) * 2.0 - 1.0;
      int f = p.z;
      vec3 d = f == 0 ? vec3(1.0, -st.y, -st.x) : f == 1 ? vec3(-1.0, -st.y, st.x) : f == 2 ? vec3(st.x, 1.0, st.y)
             : f == 3 ? vec3(st.x, -1.0, -st.y) : f == 4 ? vec3(st.x, -st.y, 1.0) : vec3(-st.x, -st.y, -1.0);
      sum += textureLod(equirect, equirect_uv(normalize(d)), 0.0).rgb;
    }
  imageStore(cube, p, vec4(sum * 0.25, 1.0));
}
