// Set 0 of every pass: per-frame camera constants and the light list.
// Storage, not uniform, buffers: lavapipe (Mesa 22.3) recompiles a shader at every bind of a
// uniform buffer whose values feed a branch or loop (uniform inlining, lvp_execute.c
// update_inline_shader_state) and never frees the variants: about 5 MB per frame.
#include "shared_structs.h"
layout(set = 0, binding = 0, std430) readonly buffer FrameBlock { FrameUniforms frame; };
layout(set = 0, binding = 1, std430) readonly buffer LightBlock { LightData lights[]; };

// The direction from a world point towards the eye (orthographic: the view axis).
vec3 view_direction(vec3 p) {
  return frame.camera_pos.w > 0.5 ? normalize(frame.ray_dir[0].xyz + frame.ray_dir[2].xyz) : normalize(frame.camera_pos.xyz - p);
}
