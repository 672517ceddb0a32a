#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"
// The floor reflection's reference (floor_reflection_lobe.frag) gathers from a pyramid of the
// mirrored render, square and a power of two so that every mip's texel is the mean of 2^k x 2^k
// texels of mip 0: per texel its radiance times coverage and whether it lies on the image, and
// the world position of its mirror image times coverage, and coverage. LEVEL 0 makes mip 0 from
// the render and its depth (past the image's edge: nothing, not on the image); LEVEL 1 each
// further mip from the one above, as 2x2 means.
layout(set = 1, binding = 0) uniform sampler2D src;    // 0: the mirrored render (alpha below 0: nothing); 1: the colour mip above
layout(set = 1, binding = 1) uniform sampler2D src2;   // 0: the mirrored render's depth; 1: the position mip above
layout(constant_id = 0) const int LEVEL = 0;
layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;     // rgb radiance x coverage, a on the image
layout(location = 1) out vec4 o_position;  // xyz the mirror image's world position x coverage, w coverage

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  if (LEVEL == 0) {
    ivec2 size = textureSize(src, 0);
    o_color = vec4(0.0);
    o_position = vec4(0.0);
    if (any(greaterThanEqual(p, size))) return;
    o_color.a = 1.0;
    vec4 c = texelFetch(src, p, 0);
    float d = texelFetch(src2, p, 0).r;
    if (!(c.a >= 0.0) || !(d > 0.0)) return;
    // The mirrored render is the camera's view of the mirror images, flipped in x, at the same
    // depth (its clip position is the flip of the camera's of the mirror image).
    vec2 uv = vec2(1.0 - (float(p.x) + 0.5) / float(size.x), (float(p.y) + 0.5) / float(size.y));
    vec3 x = world_position(uv, d);
    if (!all(lessThan(abs(x), vec3(1e30)))) return;
    o_color = vec4(min(finite_or_zero(c.rgb), vec3(SR_HDR_MAX)), 1.0);
    o_position = vec4(x, 1.0);
    return;
  }
  ivec2 q = 2 * p;
  vec4 c = vec4(0.0), x = vec4(0.0);
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      c += texelFetch(src, q + ivec2(i, j), 0);
      x += texelFetch(src2, q + ivec2(i, j), 0);
    }
  o_color = c * 0.25;
  o_position = x * 0.25;
}
