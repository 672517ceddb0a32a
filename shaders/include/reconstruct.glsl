// Position reconstruction from the depth buffer, general perspective/orthographic case
// (David Lenaerts, "Reconstructing positions from the depth buffer pt. 2: Perspective and
// orthographic general case", Der Schmale):
// z_view from the projection's z row, then P = O + z_view * D' with per-pixel O, D'
// bilinearly interpolated from the four corner values.
float view_z_from_depth(float depth) {
  vec4 p = frame.depth_params;  // A, B, C, D
  return (p.y - depth * p.w) / (depth * p.z - p.x);
}
void corner_ray(vec2 uv, out vec3 origin, out vec3 dir) {
  // uv in [0,1], y down as in Vulkan's framebuffer; the corners are in NDC order.
  vec3 o0 = mix(frame.ray_origin[0].xyz, frame.ray_origin[1].xyz, uv.x);
  vec3 o1 = mix(frame.ray_origin[3].xyz, frame.ray_origin[2].xyz, uv.x);
  vec3 d0 = mix(frame.ray_dir[0].xyz, frame.ray_dir[1].xyz, uv.x);
  vec3 d1 = mix(frame.ray_dir[3].xyz, frame.ray_dir[2].xyz, uv.x);
  origin = mix(o0, o1, uv.y);
  dir = mix(d0, d1, uv.y);
}
vec3 world_position(vec2 uv, float depth) {
  vec3 o, d;
  corner_ray(uv, o, d);
  return o + view_z_from_depth(depth) * d;
}
