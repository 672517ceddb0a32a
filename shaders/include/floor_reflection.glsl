// The floor reflection's blur (renderer/effects/floor_reflection.cpp), after the Porsche
// showcase's blurred floor reflections (seed: "blurred planar floor reflections"): the mirrored
// render holds in alpha the sigma of each point's height above the plane (forward.frag writes
// it, once per point, so the taps read it rather than the depth); a point spreads its light over a
// Gaussian whose width grows with that height (the GGX lobe of the floor's roughness widens a
// reflected ray along its path up to the point), so contact stays sharp. Gathered as a scatter:
// every tap is weighted by its own kernel, normalized over the taps' grid, so a point near the
// floor does not bleed into the blur of a far one and each point keeps its light.
#include "reconstruct.glsl"

const int kTaps = SR_REFLECTION_REACH;  // the separable passes: taps each side, one texel apart (a
const float kStep = 1.0;                // coarser step leaves a staircase where sigma is near it)
const float kMaxSigma = float(SR_REFLECTION_REACH) / 3.0;  // texels: three of them are what the taps reach

// sigma in texels of the reflection image for a point `h` above the plane whose mirrored image
// lies at `depth`: half the width 2 h alpha (alpha = roughness^2, the lobe's spread in radians),
// seen at that depth (the mirrored view's constants).
float reflection_sigma(float h, float depth, float image_height) {
  float alpha = clamp(frame.mirror_surface.x, 0.0, 1.0);
  alpha *= alpha;
  // Orthographic: a unit is as many texels at every depth.
  float z = frame.camera_pos.w > 0.5 ? 1.0 : abs(view_z_from_depth(depth));
  float px_per_unit = abs(frame.proj[1][1]) * 0.5 * image_height / max(z, 1e-20);
  float s = h * alpha * px_per_unit;
  return s < kMaxSigma ? s : kMaxSigma;  // NaN and Inf land on the cap
}

// The sum over a grid of spacing `step` texels of exp(-x^2 / 2 sigma^2): a tap's weight is divided
// by it. Past sigma = step the sum is sigma sqrt(2 pi) within 1e-8 (Poisson summation).
float grid_norm(float sigma, float step) {
  float s = sigma / step;
  if (s >= 1.0) return s * 2.5066283;
  if (s < 1e-3) return 1.0;
  float a = 1.0 / (2.0 * s * s);
  return 1.0 + 2.0 * exp(-a) + 2.0 * exp(-4.0 * a) + 2.0 * exp(-9.0 * a);
}

// The weight a tap of spread `sigma` gives a pixel `d` texels away.
float reflection_weight(float d, float sigma, float step) {
  if (sigma < 1e-3 * step) return d == 0.0 ? 1.0 : 0.0;
  return exp(-d * d / (2.0 * sigma * sigma)) / grid_norm(sigma, step);
}

// Premultiplied colour and coverage: more than full coverage (kernels that overlap) is scaled to 1.
vec4 reflection_result(vec3 c, float coverage) {
  if (coverage > 1.0) return vec4(c / coverage, 1.0);
  return vec4(c, max(coverage, 0.0));
}
