#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "brdf.glsl"
#include "material.glsl"
// The first step of glass (renderer/passes/forward_blend.cpp, after the Porsche showcase): what
// is behind is multiplied by the light this surface lets through: the transmission factor, the
// base colour, the volume's Beer-Lambert attenuation over the path through it (thickness / n.v;
// sigma = -ln(attenuationColor) / attenuationDistance, KHR_materials_volume), and 1 - Fresnel,
// which forward.frag then adds back as reflection.
layout(location = 0) out vec4 o_color;
layout(constant_id = SR_MIRROR_CONSTANT_ID) const int MIRROR = 0;  // SR_MIRROR_BLENDED: the floor reflection's mirror: nothing below the plane

void main() {
  if (MIRROR == SR_MIRROR_BLENDED && !(dot(frame.mirror_plane.xyz, v_position) - frame.mirror_plane.w >= 0.0)) discard;
  MaterialSample m = sample_material();
  vec3 v = view_direction(v_position);
  Surface s;
  s.albedo = clamp(m.base_color.rgb, 0.0, 1.0);
  s.metallic = m.metallic;
  s.reflectivity = material.params2.w;
  s.f90 = material.emissive.w;
  float n_v = clamp(abs(dot(m.normal, v)), 1e-4, 1.0);
  // The Fresnel of the lobe as a whole (the split sum's directional albedo, Lazarov's fit).
  vec2 ab = env_brdf_approx(n_v, m.roughness);
  vec3 reflected = surface_f0(s) * ab.x + surface_f90(s) * ab.y;
  vec3 through = vec3(1.0);
  float thickness = material.transmission.y, distance = material.transmission.z;
  if (thickness > 0.0 && distance > 0.0)
    through = pow(max(material.attenuation.rgb, vec3(1e-6)), vec3(thickness / (distance * max(n_v, 0.05))));
  vec3 t = material.transmission.x * s.albedo * (1.0 - s.metallic) * through * (1.0 - reflected);
  o_color = vec4(clamp(finite_or_zero(t), 0.0, 1.0), 1.0);
}
