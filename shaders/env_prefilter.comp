#version 460
#extension GL_GOOGLE_include_directive : require
#include "environment.glsl"
// One mip of the prefiltered specular cube (or one of the three maps): the environment
// convolved with the GGX lobe at one roughness, with n = v = r, by GGX importance sampling of
// the source cube at the mip its PDF asks for (Colbert and Krivanek 2007, "GPU-Based
// Importance Sampling", GPU Gems 3 ch. 20), weighted by n.l (Karis 2013).
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 1, binding = 0) uniform samplerCube src;
layout(set = 1, binding = 1, rgba32f) uniform writeonly image2DArray dst;
layout(push_constant) uniform Push {
  vec4 params;   // x perceptual roughness, y source face size, z source mips, w output face size
  ivec4 count;   // x samples
} push;

const float MIN_ROUGHNESS = 0.045;  // as brdf.glsl

void main() {
  ivec3 p = ivec3(gl_GlobalInvocationID);
  int size = int(push.params.w);
  if (p.x >= size || p.y >= size) return;
  vec3 n = cube_direction(p.xy, p.z, size);
  float src_size = push.params.y, max_lod = push.params.z - 1.0;
  float roughness = push.params.x;
  // Roughness 0 is a mirror: the source at the output's resolution.
  if (roughness <= 0.0) {
    imageStore(dst, p, vec4(textureLod(src, n, clamp(log2(src_size / float(size)), 0.0, max_lod)).rgb, 1.0));
    return;
  }
  float r = max(roughness, MIN_ROUGHNESS);
  float a2 = r * r * r * r;
  vec3 t, b;
  basis(n, t, b);
  uint count = uint(push.count.x);
  float texel_solid_angle = 4.0 * ENV_PI / (6.0 * src_size * src_size);
  vec3 sum = vec3(0.0);
  float weight = 0.0;
  for (uint i = 0u; i < count; ++i) {
    vec3 hl = sample_ggx(hammersley(i, count), a2);
    vec3 h = t * hl.x + b * hl.y + n * hl.z;
    vec3 l = 2.0 * dot(n, h) * h - n;
    float n_l = dot(n, l);
    if (n_l <= 0.0) continue;
    // pdf(l) = D (n.h) / (4 v.h) = D / 4 with v = n.
    float dd = hl.z * hl.z * (a2 - 1.0) + 1.0;
    float pdf = a2 / (ENV_PI * dd * dd) * 0.25;
    float sample_solid_angle = 1.0 / (float(count) * pdf + 1e-30);
    float lod = clamp(0.5 * log2(sample_solid_angle / texel_solid_angle) + 1.0, 0.0, max_lod);
    sum += textureLod(src, l, lod).rgb * n_l;
    weight += n_l;
  }
  imageStore(dst, p, vec4(sum / max(weight, 1e-30), 1.0));
}
