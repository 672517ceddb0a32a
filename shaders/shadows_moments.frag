#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "material.glsl"
#include "reconstruct.glsl"
// The variance rungs' shadow map (renderer/effects/shadows.cpp): beside the depth, the moments
// (d, d^2) of the distance d from the light's near plane over its depth range, in 32-bit float
// (seed: "Post-filtered Soft Variance Shadow Mapping"), linear in the distance along the light's
// axis for orthographic and perspective maps alike. MASK materials cut out as in the G-buffer.
layout(location = 0) out vec2 moments;
void main() {
  if (int(material.params2.y) == SR_ALPHA_MASK) {
    MaterialSample m = sample_material();
    if (m.base_color.a < material.params.z) discard;
  }
  float near = view_z_from_depth(1.0), far = view_z_from_depth(0.0);  // negative view z
  float d = clamp((near - view_z_from_depth(gl_FragCoord.z)) / (near - far), 0.0, 1.0);
  moments = vec2(d, d * d);
}
