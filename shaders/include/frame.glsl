// Set 0 of every pass: per-frame camera constants and the light list.
// Storage, not uniform, buffers: lavapipe (Mesa 22.3) recompiles a shader at every bind of a
// uniform buffer whose values feed a branch or loop (uniform inlining, lvp_execute.c
// update_inline_shader_state) and never frees the variants: about 5 MB per frame.
#include "shared_structs.h"
layout(set = 0, binding = 0, std430) readonly buffer FrameBlock { FrameUniforms frame; };
layout(set = 0, binding = 1, std430) readonly buffer LightBlock { LightData lights[]; };
// A fullscreen pass's pixels (SR_PIXELS_*): what the depth test leaves it, so that it can drop
// the other branch (lavapipe runs both sides of a branch).
layout(constant_id = SR_PIXELS_CONSTANT_ID) const int sr_pixels = SR_PIXELS_ALL;
// The pipeline's features (SR_FEATURE_*), or -1: `dynamic`, the frame's own answer per pixel.
layout(constant_id = SR_FEATURES_CONSTANT_ID) const int sr_features = -1;
bool feature(int bit, bool dynamic) { return sr_features < 0 ? dynamic : (sr_features & bit) != 0; }

// The direction from a world point towards the eye (orthographic: the view axis).
vec3 view_direction(vec3 p) {
  return frame.camera_pos.w > 0.5 ? normalize(frame.ray_dir[0].xyz + frame.ray_dir[2].xyz) : normalize(frame.camera_pos.xyz - p);
}
