#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
// A glow sprite's disc (glow.vert): radiance (1 - t^2)^3 at t, the distance from the centre over
// the radius, so a sprite of radius R pixels adds L pi R^2 / 4 (tests/test_glow.cpp measures it).
// Its coverage reaches 1 where the exposed glow is at least white.
layout(location = 0) in vec2 v_disc;
layout(location = 1) flat in vec4 v_radiance;
layout(location = 0) out vec4 o_color;

void main() {
  float t2 = dot(v_disc, v_disc);
  if (t2 >= 1.0) discard;
  float g = (1.0 - t2) * (1.0 - t2) * (1.0 - t2);
  vec3 c = v_radiance.rgb * g;
  float bright = max(c.r, max(c.g, c.b)) * max(frame.tonemap.x, 0.0);
  o_color = vec4(c, clamp(min(bright, 1.0), 0.0, 1.0));
}
