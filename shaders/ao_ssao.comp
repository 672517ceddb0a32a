#version 460
#extension GL_GOOGLE_include_directive : require
// The baseline a user would otherwise pick: normal-oriented hemisphere SSAO (Crytek's SSAO with
// the hemisphere of later practice). SAMPLES points in the hemisphere over N, denser near the
// centre, rotated by the 4x4 dither; a point is occluded when the depth buffer has a surface in
// front of it, weighted by the shared falloff of that surface's distance.
#include "ao.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(constant_id = 0) const int SAMPLES = 16;
layout(set = 1, binding = 0) uniform sampler2D view_z;  // ao_linearize.comp
layout(set = 1, binding = 1) uniform sampler2D g_normal;
layout(set = 1, binding = 2, r32f) uniform writeonly image2D ao_raw;

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= ao.extent.x || px.y >= ao.extent.y) return;
  float z = texelFetch(view_z, px, 0).r;
  if (z == 0.0) {
    imageStore(ao_raw, px, vec4(1.0));
    return;
  }
  ViewXY xy = view_xy_coefficients();
  vec3 P = view_position(xy, vec2(px), z);
  vec3 N = view_normal(texelFetch(g_normal, px, 0).xy);
  float radius = ao.params.x, radius2 = radius * radius;
  if (!(radius * pixels_per_unit(P.z) >= 1.0)) {
    imageStore(ao_raw, px, vec4(1.0));
    return;
  }
  // A basis around N, rotated by the dither.
  vec3 up = abs(N.y) < 0.99 ? vec3(0, 1, 0) : vec3(1, 0, 0);
  vec3 X = normalize(cross(up, N)), Y = cross(N, X);
  float rot = dither4(px, 0) * 6.2831853;
  vec3 Xr = X * cos(rot) + Y * sin(rot), Yr = cross(N, Xr);
  float occluded = 0.0;
  for (int i = 0; i < SAMPLES; ++i) {
    // Fibonacci points on the hemisphere, scaled towards the centre (quadratic).
    float fi = float(i) + 0.5;
    float z = 1.0 - fi / float(SAMPLES);
    float r = sqrt(max(0.0, 1.0 - z * z));
    float phi = fi * 2.3999632;
    float scale = mix(0.1, 1.0, (fi / float(SAMPLES)) * (fi / float(SAMPLES)));
    vec3 k = (Xr * (r * cos(phi)) + Yr * (r * sin(phi)) + N * max(z, 0.05)) * (radius * scale);
    vec3 Q = P + k;
    vec4 clip = frame.proj * vec4(Q, 1.0);
    if (!(clip.w > 0.0)) continue;
    vec2 uv = clip.xy / clip.w * 0.5 + 0.5;
    if (!(all(greaterThanEqual(uv, vec2(0.0))) && all(lessThan(uv, vec2(1.0))))) continue;  // also NaN
    ivec2 q = ivec2(floor(uv * vec2(ao.extent.xy)));
    if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, ao.extent.xy))) continue;
    float zq = texelFetch(view_z, q, 0).r;
    if (zq == 0.0) continue;
    vec3 S = view_position(xy, vec2(q), zq);
    if (S.z > Q.z + 0.02 * radius) {  // the surface there is in front of the sample point
      vec3 H = S - P;
      occluded += falloff(dot(H, H), radius2);
    }
  }
  float visibility = 1.0 - ao.params.y * occluded / float(SAMPLES);
  imageStore(ao_raw, px, vec4(clamp(visibility, 0.0, 1.0)));
}
