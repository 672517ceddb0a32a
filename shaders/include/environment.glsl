// Environments (renderer/environment/): the equirectangular mapping (as environment.cpp), cube
// faces, and the sampling the prefilter, the ibl effect and its reference share.
#ifndef SR_ENVIRONMENT_GLSL
#define SR_ENVIRONMENT_GLSL
const float ENV_PI = 3.14159265358979;

// u = 0.5 + atan(d.x, -d.z) / 2pi, v = acos(d.y) / pi: v = 0 is straight up.
vec2 equirect_uv(vec3 d) {
  return vec2(0.5 + atan(d.x, -d.z) / (2.0 * ENV_PI), acos(clamp(d.y, -1.0, 1.0)) / ENV_PI);
}
vec3 equirect_direction(vec2 uv) {
  float phi = (uv.x - 0.5) * 2.0 * ENV_PI, theta = uv.y * ENV_PI;
  return vec3(sin(theta) * sin(phi), cos(theta), -sin(theta) * cos(phi));
}

// The direction through texel `p` of cube face `face` (+X, -X, +Y, -Y, +Z, -Z) of size `size`.
vec3 cube_direction(ivec2 p, int face, int size) {
  vec2 st = (vec2(p) + 0.5) / float(size) * 2.0 - 1.0;
  vec3 d;
  if (face == 0) d = vec3(1.0, -st.y, -st.x);
  else if (face == 1) d = vec3(-1.0, -st.y, st.x);
  else if (face == 2) d = vec3(st.x, 1.0, st.y);
  else if (face == 3) d = vec3(st.x, -1.0, -st.y);
  else if (face == 4) d = vec3(st.x, -st.y, 1.0);
  else d = vec3(-st.x, -st.y, -1.0);
  return normalize(d);
}

// World to environment: the environment turned by `rotation` (cos, sin) about +Y.
vec3 env_from_world(vec3 d, vec2 rotation) {
  return vec3(rotation.x * d.x - rotation.y * d.z, d.y, rotation.y * d.x + rotation.x * d.z);
}

vec2 hammersley(uint i, uint n) {
  uint bits = i;
  bits = (bits << 16u) | (bits >> 16u);
  bits = ((bits & 0x55555555u) << 1u) | ((bits & 0xAAAAAAAAu) >> 1u);
  bits = ((bits & 0x33333333u) << 2u) | ((bits & 0xCCCCCCCCu) >> 2u);
  bits = ((bits & 0x0F0F0F0Fu) << 4u) | ((bits & 0xF0F0F0F0u) >> 4u);
  bits = ((bits & 0x00FF00FFu) << 8u) | ((bits & 0xFF00FF00u) >> 8u);
  return vec2((float(i) + 0.5) / float(n), float(bits) * 2.3283064365386963e-10);
}

// An orthonormal basis around n (Duff et al. 2017, "Building an Orthonormal Basis, Revisited").
void basis(vec3 n, out vec3 t, out vec3 b) {
  float s = n.z >= 0.0 ? 1.0 : -1.0;
  float a = -1.0 / (s + n.z), c = n.x * n.y * a;
  t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
  b = vec3(c, s + n.y * n.y * a, -n.y);
}

// A GGX half vector around +z for alpha^2 = a2; its pdf is D(h) (n.h).
vec3 sample_ggx(vec2 u, float a2) {
  float cos_t = sqrt((1.0 - u.x) / (1.0 + (a2 - 1.0) * u.x));
  float sin_t = sqrt(max(0.0, 1.0 - cos_t * cos_t));
  float phi = 2.0 * ENV_PI * u.y;
  return vec3(sin_t * cos(phi), sin_t * sin(phi), cos_t);
}
// A cosine-weighted direction around +z; its pdf is cos / pi.
vec3 sample_cosine(vec2 u) {
  float r = sqrt(u.x), phi = 2.0 * ENV_PI * u.y;
  return vec3(r * cos(phi), r * sin(phi), sqrt(max(0.0, 1.0 - u.x)));
}

// Irradiance / pi from 9 SH coefficients (environment.cpp's compute_lighting and sh_basis).
vec3 sh9(vec4 sh[9], vec3 d) {
  vec3 e = sh[0].rgb * 0.282095 + sh[1].rgb * (0.488603 * d.y) + sh[2].rgb * (0.488603 * d.z) + sh[3].rgb * (0.488603 * d.x) +
           sh[4].rgb * (1.092548 * d.x * d.y) + sh[5].rgb * (1.092548 * d.y * d.z) +
           sh[6].rgb * (0.315392 * (3.0 * d.z * d.z - 1.0)) + sh[7].rgb * (1.092548 * d.x * d.z) +
           sh[8].rgb * (0.546274 * (d.x * d.x - d.y * d.y));
  return max(e, vec3(0.0));
}
#endif
