#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "material.glsl"
// The variance rungs' shadow map (renderer/effects/shadows.cpp): beside the depth, the moments
// (d, d^2) of the distance d from the light's near plane over its depth range, in 32-bit float
// (seed: "Post-filtered Soft Variance Shadow Mapping"). The orthographic map's reversed depth is
// linear, so d = 1 - depth. MASK materials cut out as in the G-buffer.
layout(location = 0) out vec2 moments;
void main() {
  if (int(material.params2.y) == SR_ALPHA_MASK) {
    MaterialSample m = sample_material();
    if (m.base_color.a < material.params.z) discard;
  }
  float d = clamp(1.0 - gl_FragCoord.z, 0.0, 1.0);
  moments = vec2(d, d * d);
}
