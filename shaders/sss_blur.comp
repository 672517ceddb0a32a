#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "sss.glsl"
// One separable half of the subsurface scattering blur (renderer/effects/sss.cpp), as the seed's
// "Deferred Subsurface Scattering using Compute Shaders" has it: a line of THREADS pixels and
// MAX_RADIUS each side loaded once into shared memory (light, eye-relative position, profile);
// each pixel sums its neighbours within its profile's widest sigma (times `reach`), projected to
// pixels at its depth, by every Gaussian of its profile over their real distances, normalized
// by hand; neighbours of another profile or of the background are left out. All Gaussians in
// the same two passes: the article's "pseudo-separable" blur. separable-half takes every second
// neighbour: half the taps over the same reach, each Gaussian still normalized over what it took.
layout(constant_id = 0) const int AXIS = 0;         // 0: along rows, 1: along columns
layout(constant_id = 1) const int MAX_RADIUS = 32;  // the article's: pixels each side at most
layout(constant_id = 2) const int STEP = 1;         // every STEP-th neighbour (separable-half: 2)
// A line of PIXELS, two per invocation: 128 invocations, Vulkan's guaranteed minimum, and a
// line long enough that the apron (2 MAX_RADIUS) stays a small share of what is loaded.
const int PIXELS = 256, THREADS = 128;
layout(local_size_x = 128) in;
layout(set = 1, binding = 0) uniform sampler2D src;       // diffuse light, before albedo
layout(set = 1, binding = 1) uniform sampler2D g_depth;
layout(set = 1, binding = 2) uniform sampler2D g_normal;  // w: the profile id
layout(set = 1, binding = 4, rgba16f) uniform writeonly image2D dst;
layout(push_constant) uniform Push {
  vec4 p;  // x: the reach in widest sigmas
} push;

shared vec3 s_light[PIXELS + 2 * MAX_RADIUS];
shared vec3 s_pos[PIXELS + 2 * MAX_RADIUS];
shared int s_id[PIXELS + 2 * MAX_RADIUS];

ivec2 size;
int line;

ivec2 pixel_at(int k) { return AXIS == 0 ? ivec2(k, line) : ivec2(line, k); }

void load(int slot, int k) {
  s_id[slot] = -1;
  s_light[slot] = vec3(0.0);
  s_pos[slot] = vec3(0.0);
  if (k < 0 || k >= (AXIS == 0 ? size.x : size.y)) return;
  ivec2 q = pixel_at(k);
  float depth = texelFetch(g_depth, q, 0).r;
  s_light[slot] = finite_or_zero(texelFetch(src, q, 0).rgb);
  if (!(depth > 0.0)) return;
  s_id[slot] = profile_id(texelFetch(g_normal, q, 0));
  s_pos[slot] = eye_relative(q, depth);
}

// The pixel `i` of the line (k along it, c its slot).
void blur(int i, int k) {
  if (k >= (AXIS == 0 ? size.x : size.y) || line >= (AXIS == 0 ? size.y : size.x)) return;
  const int c = i + MAX_RADIUS;
  ivec2 px = pixel_at(k);
  vec3 centre = s_light[c];
  int id = s_id[c];
  if (id <= 0) {
    imageStore(dst, px, vec4(centre, 1.0));
    return;
  }
  SubsurfaceProfile p = sss.profile[id];
  float radius = push.p.x * p.original.w * pixels_per_unit(texelFetch(g_depth, px, 0).r);
  // Under a pixel: nothing to blur (the pass is a no-op there, not a division by nothing).
  if (!(radius >= 1.0)) {
    imageStore(dst, px, vec4(centre, 1.0));
    return;
  }
  int r = int(min(radius, float(MAX_RADIUS - 1)));  // capped: a close-up blurs no wider than this
  mat4x3 totals = mat4x3(0.0);
  vec4 weights = vec4(0.0);
  const int step = r >= 2 * STEP ? STEP : 1;  // a radius of a pixel or two keeps its neighbours
  for (int j = -(r - r % step); j <= r; j += step) {  // the centre is always among them
    int s = c + j;
    if (s_id[s] != id) continue;
    add_sample(p.exponents, s_pos[s] - s_pos[c], s_light[s], totals, weights);
  }
  imageStore(dst, px, vec4(min(finite_or_zero(blend_profile(p, centre, totals, weights)), vec3(SR_HDR_MAX)), 1.0));
}

void main() {
  size = textureSize(src, 0);
  line = int(gl_WorkGroupID.y);
  const int i = int(gl_LocalInvocationID.x), first = int(gl_WorkGroupID.x) * PIXELS;
  load(i + MAX_RADIUS, first + i);
  load(i + THREADS + MAX_RADIUS, first + i + THREADS);
  if (i < MAX_RADIUS) {  // the apron each side (MAX_RADIUS is at most THREADS)
    load(i, first + i - MAX_RADIUS);
    load(i + PIXELS + MAX_RADIUS, first + PIXELS + i);
  }
  barrier();
  blur(i, first + i);
  blur(i + THREADS, first + i + THREADS);
}
