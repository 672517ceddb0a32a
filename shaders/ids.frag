#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "material.glsl"
// node_id and material_id of the visible opaque surface, for the id outputs and picking. Drawn
// with an EQUAL depth test against the G-buffer, so only the surface the G-buffer kept writes.
layout(location = 0) out uvec2 o_ids;

void main() {
  if (int(material.params2.y) == SR_ALPHA_MASK && sample_material().base_color.a < material.params.z) discard;
  o_ids = uvec2(draw.node_id & ~SR_DRAW_REFLECTOR_BIT, draw.material_id);
}
