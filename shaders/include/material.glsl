// Set 1: one glTF material: factors, texture transforms and its texture slots (SR_TEX_*).
// A storage buffer for the reason frame.glsl gives.
layout(set = 1, binding = 0, std430) readonly buffer MaterialBlock { MaterialUniforms material; };
layout(set = 1, binding = 1) uniform sampler2D tex_base_color;
layout(set = 1, binding = 2) uniform sampler2D tex_metallic_roughness;
layout(set = 1, binding = 3) uniform sampler2D tex_normal;
layout(set = 1, binding = 4) uniform sampler2D tex_occlusion;
layout(set = 1, binding = 5) uniform sampler2D tex_emissive;
layout(set = 1, binding = 6) uniform sampler2D tex_clearcoat;
layout(set = 1, binding = 7) uniform sampler2D tex_clearcoat_roughness;
layout(set = 1, binding = 8) uniform sampler2D tex_clearcoat_normal;
layout(set = 1, binding = 9) uniform sampler2D tex_sheen_color;
layout(set = 1, binding = 10) uniform sampler2D tex_sheen_roughness;

layout(push_constant) uniform DrawPush { uint node_id; uint material_id; } draw;

layout(location = 0) in vec3 v_position;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec4 v_tangent;
layout(location = 3) in vec2 v_uv0;
layout(location = 4) in vec2 v_uv1;
layout(location = 5) in vec4 v_color;

bool has_texture(int slot) { return (material.uv_set_b.y & (1 << slot)) != 0; }

int uv_set(int slot) {
  if (slot >= SR_TEX_SHEEN_COLOR) return material.uv_set_d[slot - SR_TEX_SHEEN_COLOR];
  return slot == SR_TEX_EMISSIVE ? material.uv_set_b.x : slot > SR_TEX_EMISSIVE ? material.uv_set_c[slot - 5] : material.uv_set_a[slot];
}
vec2 slot_uv(int slot) {
  vec2 uv = uv_set(slot) == 1 ? v_uv1 : v_uv0;
  vec4 r0 = material.uv_xform[slot * 2];
  vec4 r1 = material.uv_xform[slot * 2 + 1];
  return vec2(dot(r0.xyz, vec3(uv, 1.0)), dot(r1.xyz, vec3(uv, 1.0)));
}

// The uv sets' screen derivatives, taken in uniform control flow at the top of sample_material:
// the texture reads below sit in branches on the material's slots, where implicit derivatives
// are undefined (lavapipe gave quads across a triangle edge the smallest mip, a seam along every
// quad's diagonal).
vec2 uv_dx[2], uv_dy[2];
vec4 sample_slot(sampler2D tex, int slot) {
  int set = uv_set(slot) == 1 ? 1 : 0;
  mat2 linear = transpose(mat2(material.uv_xform[slot * 2].xy, material.uv_xform[slot * 2 + 1].xy));
  return textureGrad(tex, slot_uv(slot), linear * uv_dx[set], linear * uv_dy[set]);
}

struct MaterialSample {
  vec4 base_color;  // linear rgb, alpha
  vec3 normal;      // world space, facing the viewer on double-sided faces
  float metallic;
  float roughness;
  float occlusion;
  vec3 emission;
  float coat;            // KHR_materials_clearcoat's factor (0: no coat)
  float coat_roughness;
  vec3 coat_normal;      // the geometric normal, or the clearcoat normal texture's
  vec3 sheen_color;      // KHR_materials_sheen (black: no sheen)
  float sheen_roughness;
};

// A tangent-space normal from `slot` applied to n, with the glTF scale on its xy.
vec3 perturbed_normal(vec3 n, int slot, sampler2D tex, float scale) {
  vec3 t = v_tangent.xyz - n * dot(n, v_tangent.xyz);
  float tl = length(t);
  if (tl <= 1e-6) return n;
  t /= tl;
  vec3 b = cross(n, t) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
  vec3 tn = sample_slot(tex, slot).xyz * 2.0 - 1.0;
  tn.xy *= scale;
  vec3 pn = t * tn.x + b * tn.y + n * tn.z;
  float pl = length(pn);
  return pl > 1e-6 ? pn / pl : n;
}

// A hash of an integer cell to three values in [0, 1) (Jarzynski and Olano 2020, "Hash
// Functions for GPU Rendering": pcg3d).
vec3 cell_hash(ivec3 c) {
  uvec3 v = uvec3(c) * 1664525u + 1013904223u;
  v.x += v.y * v.z; v.y += v.z * v.x; v.z += v.x * v.y;
  v ^= v >> 16u;
  v.x += v.y * v.z; v.y += v.z * v.x; v.z += v.x * v.y;
  return vec3(v & 0xFFFFFFu) / 16777216.0;
}

// SHOWROOM_materials_carpaint (the Porsche showcase's paint): the base colour turns to the flip
// colour at grazing angles (its Fresnel-based two-tone layer), and world-space cells of the
// flake size hold, at the flake density, a metallic flake tilted at random by the flake
// roughness. The clear coat over it is the coat of sample_material.
void apply_carpaint(inout MaterialSample m, vec3 view_dir) {
  float n_v = clamp(abs(dot(m.normal, view_dir)), 0.0, 1.0);
  float flip = material.flakes.w * (1.0 - n_v) * (1.0 - n_v);
  m.base_color.rgb = mix(m.base_color.rgb, material.flip_color.rgb, clamp(flip, 0.0, 1.0));
  vec3 h = cell_hash(ivec3(floor(v_position * material.flakes.y)));
  if (h.x < material.flakes.x) {
    vec3 r = cell_hash(ivec3(floor(v_position * material.flakes.y)) + ivec3(7919, 104729, 1299709)) * 2.0 - 1.0;
    vec3 tilted = m.normal + material.flakes.z * r;
    float tl = length(tilted);
    if (tl > 1e-6 && dot(tilted, m.normal) > 0.0) m.normal = tilted / tl;
    m.base_color.rgb = material.flake_color.rgb;
    m.metallic = 1.0;
  }
}

MaterialSample sample_material() {
  MaterialSample m;
  uv_dx[0] = dFdx(v_uv0), uv_dy[0] = dFdy(v_uv0);
  uv_dx[1] = dFdx(v_uv1), uv_dy[1] = dFdy(v_uv1);
  m.base_color = material.base_color_factor * v_color;
  if (has_texture(SR_TEX_BASE_COLOR)) m.base_color *= sample_slot(tex_base_color, SR_TEX_BASE_COLOR);
  m.metallic = material.params.x;
  m.roughness = material.params.y;
  if (has_texture(SR_TEX_METALLIC_ROUGHNESS)) {
    vec4 mr = sample_slot(tex_metallic_roughness, SR_TEX_METALLIC_ROUGHNESS);
    m.roughness *= mr.g;
    m.metallic *= mr.b;
  }
  m.occlusion = 1.0;
  if (has_texture(SR_TEX_OCCLUSION))
    m.occlusion = mix(1.0, sample_slot(tex_occlusion, SR_TEX_OCCLUSION).r, material.params2.x);
  m.emission = material.emissive.rgb;
  if (has_texture(SR_TEX_EMISSIVE)) m.emission *= sample_slot(tex_emissive, SR_TEX_EMISSIVE).rgb;

  vec3 n = normalize(v_normal);
  if (!gl_FrontFacing) n = -n;
  vec3 geometric = n;
  if (has_texture(SR_TEX_NORMAL)) n = perturbed_normal(n, SR_TEX_NORMAL, tex_normal, material.params.w);
  m.normal = n;
  // The coat sees the geometric normal unless it has a normal texture of its own (the spec).
  m.coat = material.coat.x;
  if (has_texture(SR_TEX_CLEARCOAT)) m.coat *= sample_slot(tex_clearcoat, SR_TEX_CLEARCOAT).r;
  m.coat_roughness = material.coat.y;
  if (has_texture(SR_TEX_CLEARCOAT_ROUGHNESS))
    m.coat_roughness *= sample_slot(tex_clearcoat_roughness, SR_TEX_CLEARCOAT_ROUGHNESS).g;
  m.coat_normal = has_texture(SR_TEX_CLEARCOAT_NORMAL)
                      ? perturbed_normal(geometric, SR_TEX_CLEARCOAT_NORMAL, tex_clearcoat_normal, material.coat.z)
                      : geometric;
  m.sheen_color = material.sheen.rgb;
  if (has_texture(SR_TEX_SHEEN_COLOR)) m.sheen_color *= sample_slot(tex_sheen_color, SR_TEX_SHEEN_COLOR).rgb;
  m.sheen_roughness = material.sheen.a;
  if (has_texture(SR_TEX_SHEEN_ROUGHNESS)) m.sheen_roughness *= sample_slot(tex_sheen_roughness, SR_TEX_SHEEN_ROUGHNESS).a;
  m.sheen_color = clamp(m.sheen_color, 0.0, 1.0);
  m.sheen_roughness = clamp(m.sheen_roughness, 0.0, 1.0);
  m.metallic = clamp(m.metallic, 0.0, 1.0);
  m.roughness = clamp(m.roughness, 0.0, 1.0);
  m.coat = clamp(m.coat, 0.0, 1.0);
  m.coat_roughness = clamp(m.coat_roughness, 0.0, 1.0);
  return m;
}
