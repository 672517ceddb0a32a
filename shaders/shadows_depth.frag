#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "material.glsl"
// The shadow map from the shadowed light (renderer/effects/shadows.cpp): depth only; MASK
// materials cut out as they are in the G-buffer (gbuffer.frag). An orthographic map's reversed
// depth is linear already; a spot light's map writes its own (shadows_depth_linear.frag).
void main() {
  if (int(material.params2.y) == SR_ALPHA_MASK) {
    MaterialSample m = sample_material();
    if (m.base_color.a < material.params.z) discard;
  }
}
