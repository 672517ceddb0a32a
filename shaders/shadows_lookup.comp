#version 460
#extension GL_GOOGLE_include_directive : require
// The shadowed light's visibility per frame pixel from its shadow map: `hard` one comparison,
// `pcf` a rotated Poisson disk of TAPS comparisons within a fixed radius. The receiver moves
// along its normal by a texel-sized offset and its depth gets a slope-scaled bias, so a lit
// plane does not shadow itself (acne); a receiver outside the map is lit.
#include "shadows.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(constant_id = 0) const int TAPS = 1;
layout(set = 1, binding = 0) uniform sampler2D g_depth;
layout(set = 1, binding = 1) uniform sampler2D g_normal;
layout(set = 1, binding = 2) uniform sampler2D shadow_map;
layout(set = 1, binding = 3, r32f) uniform writeonly image2D shadow_out;

// 16 points of a Poisson disk in the unit circle.
const vec2 kPoisson[16] = vec2[16](
    vec2(-0.9420, -0.3991), vec2(0.9456, -0.7689), vec2(-0.0942, -0.9294), vec2(0.3450, 0.2939),
    vec2(-0.9159, 0.4577), vec2(-0.8154, -0.8791), vec2(-0.3828, 0.2768), vec2(0.9748, 0.7565),
    vec2(0.4432, -0.9751), vec2(0.5374, -0.4737), vec2(-0.2650, -0.4189), vec2(0.7920, 0.1909),
    vec2(-0.2419, 0.9971), vec2(-0.8141, 0.9144), vec2(0.1998, 0.7864), vec2(0.1438, -0.1410));

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= sh.extent.x || px.y >= sh.extent.y) return;
  float depth = texelFetch(g_depth, px, 0).r;
  if (!(depth > 0.0)) {  // background: nothing to shadow
    imageStore(shadow_out, px, vec4(1.0));
    return;
  }
  vec3 P = world_position((vec2(px) + 0.5) * frame.viewport.zw, depth);
  vec3 N = decode_normal(texelFetch(g_normal, px, 0).xy);
  vec3 L = sh.to_light.xyz;
  float n_l = clamp(dot(N, L), -1.0, 1.0);
  // Normal offset grows as the light grazes the surface; the depth bias follows the slope
  // (tan of the angle to the light), capped so a grazing receiver is not pushed through walls.
  float texel = sh.params.w;
  float slope = min(sqrt(max(1.0 - n_l * n_l, 0.0)) / max(abs(n_l), 1e-3), 8.0);
  vec3 Q = P + N * (sh.params.x * texel * (1.0 + (1.0 - abs(n_l))));
  vec4 clip = sh.light * vec4(Q, 1.0);
  vec3 lp = clip.xyz / clip.w;
  if (!(all(lessThan(abs(lp.xy), vec2(1.0))) && lp.z >= 0.0 && lp.z <= 1.0)) {  // outside the map (or NaN): lit
    imageStore(shadow_out, px, vec4(1.0));
    return;
  }
  float z = lp.z + sh.params.y * texel * (1.0 + slope) / max(sh.to_light.w, 1e-30);
  vec2 at = (lp.xy * 0.5 + 0.5) * vec2(sh.extent.zw);
  float visibility;
  if (TAPS <= 1) {
    visibility = shadow_test(shadow_map, ivec2(floor(at)), z);
  } else {
    // Rotated per pixel (interleaved gradient noise) so the taps' pattern becomes fine noise.
    float a = 6.2831853 * fract(52.9829189 * fract(dot(vec2(px), vec2(0.06711056, 0.00583715))));
    mat2 rot = mat2(cos(a), sin(a), -sin(a), cos(a));
    float sum = 0.0;
    for (int i = 0; i < TAPS; ++i) sum += shadow_test(shadow_map, ivec2(floor(at + rot * kPoisson[i & 15] * sh.params.z)), z);
    visibility = sum / float(TAPS);
  }
  imageStore(shadow_out, px, vec4(visibility));
}
