#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "material.glsl"
// The G-buffer of the Helix deferred path. Emission gets a target of its own rather than
// Helix's albedo-scaled alpha, since glTF's emissive colour is independent of the base colour.
layout(location = 0) out vec4 g_albedo;    // rgb albedo (sRGB-encoded storage), a occlusion
layout(location = 1) out vec4 g_normal;    // xy octahedral normal, z translucency, w profile id
layout(location = 2) out vec4 g_material;  // x metallic, y reflectivity, z roughness
layout(location = 3) out vec4 g_emission;  // rgb emitted radiance

void main() {
  MaterialSample m = sample_material();
  if (int(material.params2.y) == SR_ALPHA_MASK && m.base_color.a < material.params.z) discard;
  g_albedo = vec4(clamp(m.base_color.rgb, 0.0, 1.0), m.occlusion);
  g_normal = vec4(encode_normal(m.normal), 0.0, 0.0);
  g_material = vec4(m.metallic, material.params2.w, m.roughness, 1.0);
  g_emission = vec4(finite_or_zero(max(m.emission, vec3(0.0))), 1.0);
}
