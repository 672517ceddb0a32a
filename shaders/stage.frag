#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "packing.glsl"
#include "reconstruct.glsl"
// The stage (renderer/passes/stage.cpp): the disc frame.stage (centre, radius) on the plane
// y = frame.stage.y, facing up, intersected with each pixel's view ray and written into the
// G-buffer where it is nearer than the scene. Seen from below, or beyond its rim, nothing.
// A matte light grey (a reflective floor: a darker glossy one, studio.cpp); material.w marks it (SR_GBUFFER_STAGE) so the combine pass fades it into
// the backdrop towards the rim, or for the shadow catcher keeps only its darkening.
layout(location = 0) out vec4 g_albedo;
layout(location = 1) out vec4 g_normal;
layout(location = 2) out vec4 g_material;
layout(location = 3) out vec4 g_emission;

void main() {
  vec3 o, d;
  corner_ray(gl_FragCoord.xy * frame.viewport.zw, o, d);
  // The view ray is o - t d for t > 0 (d points back towards the eye, view z = +1).
  float y0 = frame.stage.y;
  if (!(o.y > y0) || !(d.y > 0.0)) discard;  // the camera under the plane, or looking up
  float t = (o.y - y0) / d.y;
  vec3 p = o - t * d;
  p.y = y0;
  if (!(length(p.xz - frame.stage.xz) < frame.stage.w)) discard;
  vec4 clip = frame.view_proj * vec4(p, 1.0);
  float z = clip.z / clip.w;
  if (!(z > 0.0 && z <= 1.0)) discard;  // beyond the far plane (or not finite)
  gl_FragDepth = z;
  g_albedo = vec4(clamp(frame.stage_surface.yzw, 0.0, 1.0), 1.0);  // studio.cpp's
  g_normal = vec4(encode_normal(vec3(0.0, 1.0, 0.0)), 0.0, 0.0);
  g_material = vec4(0.0, 0.5, clamp(frame.stage_surface.x, 0.0, 1.0), SR_GBUFFER_STAGE);  // x metallic, y reflectivity, z roughness (studio.cpp's)
  g_emission = vec4(0.0, 0.0, 0.0, 1.0);
}
