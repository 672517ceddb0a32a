#version 460
#extension GL_GOOGLE_include_directive : require
// Touches every member of the shared structs so glslang's reflection lists their offsets;
// test_shared_layout compares them with the C++ offsetof of the same struct.
#include "frame.glsl"
layout(set = 1, binding = 0, std430) readonly buffer MaterialBlock { MaterialUniforms material; };
layout(set = 1, binding = 1, std430) readonly buffer EnvBlock { EnvironmentLight env_light; };
layout(set = 1, binding = 2, std430) readonly buffer ProbeBlock { ReflectionProbes probes; };
layout(set = 1, binding = 3, std430) readonly buffer ProfileBlock { SubsurfaceProfiles sss; };
layout(set = 1, binding = 4, std430) readonly buffer GridBlock { IrradianceGrid grid; };
layout(set = 1, binding = 5, std430) readonly buffer ShadowBlock { ShadowLights shadow_lights; };
layout(push_constant) uniform GlowPush { GlowSprite glow; };
layout(location = 0) out vec4 o;
void main() {
  vec4 s = frame.view[0] + frame.proj[0] + frame.view_proj[0] + frame.ray_origin[3] + frame.ray_dir[3] +
           frame.depth_params + frame.camera_pos + frame.viewport + frame.ambient_sky + frame.ambient_ground +
           frame.background_top + frame.background_bottom + frame.tonemap + vec4(frame.counts) + frame.stage + frame.env + vec4(frame.shading) +
           vec4(frame.inputs) + frame.stage_surface + frame.bloom + frame.backdrop + frame.mirror_plane + frame.mirror_surface + frame.transmittance[SR_MAX_SSS_PROFILES - 1] +
           frame.attenuation[SR_MAX_SSS_PROFILES - 1] + frame.env_sh[8] +
           frame.probes.centre[SR_MAX_PROBES - 1] + vec4(frame.probes.count);
  s += env_light.sh[8] + env_light.sky + env_light.ground + env_light.maps;
  s += lights[0].position_range + lights[0].direction_type + lights[0].color_intensity + lights[0].spot + lights[0].shadow_disk;
  s += material.base_color_factor + material.emissive + material.params + material.params2 + vec4(material.uv_set_a) +
       vec4(material.uv_set_b) + material.uv_xform[SR_MAX_UV_SLOTS * 2 - 1] +
       vec4(material.uv_set_c) + material.coat + material.flakes + material.flake_color + material.flip_color +
       material.transmission + material.attenuation + vec4(material.uv_set_d) + material.sheen + material.subsurface;
  s += vec4(sss.count) + sss.profile[1].blends[SR_MAX_SSS_GAUSSIANS - 1] + sss.profile[1].exponents + sss.profile[1].original;
  s += glow.position_size + glow.radiance_radius + vec4(glow.taps);
  s += vec4(probes.count) + probes.box_min[SR_MAX_PROBES - 1] + probes.box_max[SR_MAX_PROBES - 1] + probes.centre[SR_MAX_PROBES - 1];
  s += grid.origin + grid.spacing + vec4(grid.counts);
  s += shadow_lights.light[1].light[0] + shadow_lights.light[1].params + shadow_lights.light[1].to_light + shadow_lights.light[1].soft;
  o = s;
}
