// The G-buffer of the Helix deferred path (gbuffer.frag). Scenes with a clear-coated material
// draw with SR_GBUFFER_COAT defined (gbuffer_coat.frag), which writes the coat's target; scenes
// with a sheen with SR_GBUFFER_SHEEN (gbuffer_sheen.frag, and gbuffer_coat_sheen.frag for both),
// which writes the sheen's after it. Emission
// gets a target of its own rather than Helix's albedo-scaled alpha, since glTF's emissive colour
// is independent of the base colour.
#include "frame.glsl"
#include "packing.glsl"
#include "material.glsl"
layout(location = 0) out vec4 g_albedo;    // rgb albedo (half floats), a occlusion
layout(location = 1) out vec4 g_normal;    // xy octahedral normal, z translucency, w profile id
layout(location = 2) out vec4 g_material;  // x metallic, y reflectivity, z roughness
layout(location = 3) out vec4 g_emission;  // rgb emitted radiance, a the dielectric F90 (KHR_materials_specular's factor)
#ifdef SR_GBUFFER_COAT
layout(location = 4) out vec4 g_coat;      // x clear coat factor, y its roughness, zw its octahedral normal
#define SR_SHEEN_LOCATION 5
#else
#define SR_SHEEN_LOCATION 4
#endif
#ifdef SR_GBUFFER_SHEEN
layout(location = SR_SHEEN_LOCATION) out vec4 g_sheen;  // rgb sheen colour (sRGB-encoded storage), a sheen roughness
#endif

void main() {
  MaterialSample m = sample_material();
  if (int(material.params2.y) == SR_ALPHA_MASK && m.base_color.a < material.params.z) discard;
  if (material.coat.w > 0.5) {
    vec3 v = view_direction(v_position);
    apply_carpaint(m, v);
  }
  g_albedo = vec4(clamp(m.base_color.rgb, 0.0, 1.0), m.occlusion);
  // z translucency, w the subsurface profile id (the seed's Helix layout; renderer/effects/sss.cpp).
  g_normal = vec4(encode_normal(m.normal), clamp(material.subsurface.y, 0.0, 1.0), material.subsurface.x);
  g_material = vec4(m.metallic, material.params2.w, m.roughness, (draw.node_id & SR_DRAW_REFLECTOR_BIT) != 0u ? SR_GBUFFER_REFLECTOR : 1.0);
  g_emission = vec4(finite_or_zero(max(m.emission, vec3(0.0))), clamp(material.emissive.w, 0.0, 1.0));
#ifdef SR_GBUFFER_COAT
  g_coat = vec4(m.coat, m.coat_roughness, encode_normal(m.coat_normal));
#endif
#ifdef SR_GBUFFER_SHEEN
  g_sheen = vec4(m.sheen_color, m.sheen_roughness);
#endif
}
