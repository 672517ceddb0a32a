#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "material.glsl"
#include "reconstruct.glsl"
// A spot light's perspective shadow map (renderer/effects/shadows.cpp): the depth written is
// 1 - d, d the distance along the light's axis from its near plane over the depth range, so
// every map holds reversed linear depth as an orthographic one does (a separate shader: writing
// gl_FragDepth at all costs the directional maps their early depth test).
void main() {
  if (int(material.params2.y) == SR_ALPHA_MASK) {
    MaterialSample m = sample_material();
    if (m.base_color.a < material.params.z) discard;
  }
  float near = view_z_from_depth(1.0), far = view_z_from_depth(0.0);  // negative view z
  gl_FragDepth = 1.0 - clamp((near - view_z_from_depth(gl_FragCoord.z)) / (near - far), 0.0, 1.0);
}
