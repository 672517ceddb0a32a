// Set 1: one glTF material: factors, texture transforms and its five texture slots.
// A storage buffer for the reason frame.glsl gives.
layout(set = 1, binding = 0, std430) readonly buffer MaterialBlock { MaterialUniforms material; };
layout(set = 1, binding = 1) uniform sampler2D tex_base_color;
layout(set = 1, binding = 2) uniform sampler2D tex_metallic_roughness;
layout(set = 1, binding = 3) uniform sampler2D tex_normal;
layout(set = 1, binding = 4) uniform sampler2D tex_occlusion;
layout(set = 1, binding = 5) uniform sampler2D tex_emissive;

layout(push_constant) uniform DrawPush { uint node_id; uint material_id; } draw;

layout(location = 0) in vec3 v_position;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec4 v_tangent;
layout(location = 3) in vec2 v_uv0;
layout(location = 4) in vec2 v_uv1;
layout(location = 5) in vec4 v_color;

bool has_texture(int slot) { return (material.uv_set_b.y & (1 << slot)) != 0; }

int uv_set(int slot) {
  return slot == SR_TEX_EMISSIVE ? material.uv_set_b.x : material.uv_set_a[slot];
}
vec2 slot_uv(int slot) {
  vec2 uv = uv_set(slot) == 1 ? v_uv1 : v_uv0;
  vec4 r0 = material.uv_xform[slot * 2];
  vec4 r1 = material.uv_xform[slot * 2 + 1];
  return vec2(dot(r0.xyz, vec3(uv, 1.0)), dot(r1.xyz, vec3(uv, 1.0)));
}

struct MaterialSample {
  vec4 base_color;  // linear rgb, alpha
  vec3 normal;      // world space, facing the viewer on double-sided faces
  float metallic;
  float roughness;
  float occlusion;
  vec3 emission;
};

MaterialSample sample_material() {
  MaterialSample m;
  m.base_color = material.base_color_factor * v_color;
  if (has_texture(SR_TEX_BASE_COLOR)) m.base_color *= texture(tex_base_color, slot_uv(SR_TEX_BASE_COLOR));
  m.metallic = material.params.x;
  m.roughness = material.params.y;
  if (has_texture(SR_TEX_METALLIC_ROUGHNESS)) {
    vec4 mr = texture(tex_metallic_roughness, slot_uv(SR_TEX_METALLIC_ROUGHNESS));
    m.roughness *= mr.g;
    m.metallic *= mr.b;
  }
  m.occlusion = 1.0;
  if (has_texture(SR_TEX_OCCLUSION))
    m.occlusion = mix(1.0, texture(tex_occlusion, slot_uv(SR_TEX_OCCLUSION)).r, material.params2.x);
  m.emission = material.emissive.rgb;
  if (has_texture(SR_TEX_EMISSIVE)) m.emission *= texture(tex_emissive, slot_uv(SR_TEX_EMISSIVE)).rgb;

  vec3 n = normalize(v_normal);
  if (!gl_FrontFacing) n = -n;
  if (has_texture(SR_TEX_NORMAL)) {
    vec3 t = v_tangent.xyz - n * dot(n, v_tangent.xyz);
    float tl = length(t);
    if (tl > 1e-6) {
      t /= tl;
      vec3 b = cross(n, t) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
      vec3 tn = texture(tex_normal, slot_uv(SR_TEX_NORMAL)).xyz * 2.0 - 1.0;
      tn.xy *= material.params.w;
      vec3 pn = t * tn.x + b * tn.y + n * tn.z;
      float pl = length(pn);
      if (pl > 1e-6) n = pn / pl;
    }
  }
  m.normal = n;
  m.metallic = clamp(m.metallic, 0.0, 1.0);
  m.roughness = clamp(m.roughness, 0.0, 1.0);
  return m;
}
