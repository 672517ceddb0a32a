#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
// Vertices arrive in world space: the scene flattener bakes node transforms, skins at bind
// pose and morph targets at their default weights.
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec4 a_tangent;
layout(location = 3) in vec2 a_uv0;
layout(location = 4) in vec2 a_uv1;
layout(location = 5) in vec4 a_color;

layout(location = 0) out vec3 v_position;
layout(location = 1) out vec3 v_normal;
layout(location = 2) out vec4 v_tangent;
layout(location = 3) out vec2 v_uv0;
layout(location = 4) out vec2 v_uv1;
layout(location = 5) out vec4 v_color;

void main() {
  v_position = a_position;
  v_normal = a_normal;
  v_tangent = a_tangent;
  v_uv0 = a_uv0;
  v_uv1 = a_uv1;
  v_color = a_color;
  // The ids pass redraws with an EQUAL depth test against the G-buffer's depth: the same module
  // with no contraction gives bit-identical positions. (invariant on gl_Position trips
  // spirv-val's "decoration not allowed on struct members" with glslang's gl_PerVertex.)
  precise vec4 clip = frame.view_proj * vec4(a_position, 1.0);
  gl_Position = clip;
}
