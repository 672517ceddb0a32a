#version 460
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
// A glow sprite (renderer/effects/glow.cpp), as the Porsche showcase draws its small lights and
// flares (seed: "Lens flares not cut off by geometry"): a camera-facing disc that the vertex
// shader moves to the near plane, so that no geometry cuts it, faded instead by how much of the
// light's core the depth buffer occludes. The taps are taken here, once per vertex: three per
// sprite (one triangle around the disc), where a fragment shader would take them per pixel.
layout(set = 1, binding = 0) uniform sampler2D scene_depth;  // the G-buffer's (reversed Z; 0: nothing drawn)
layout(push_constant) uniform GlowPush { GlowSprite glow; };
layout(location = 0) out vec2 v_disc;           // over the sprite's disc: length 1 at its edge
layout(location = 1) flat out vec4 v_radiance;  // rgb: the centre's radiance x visibility; a: visibility

// A sprite under a pixel would draw nothing or flicker: it is drawn a pixel wide with its energy.
const float kMinRadiusPx = 1.0;
// The reference visits every texel of the core's disc up to this radius, a grid as fine past it.
const float kReferenceRadiusPx = 256.0;

// Whether the scene occludes the light at pixel p (1: seen), counted where p is on the image:
// off the image nothing is known, so those taps do not count.
void tap(vec2 p, float source_depth, inout float seen, inout float counted) {
  if (any(lessThan(p, vec2(0.0))) || any(greaterThanEqual(p, frame.viewport.xy))) return;
  float d = texelFetch(scene_depth, ivec2(p), 0).r;
  counted += 1.0;
  seen += d > source_depth && d > 0.0 ? 0.0 : 1.0;  // reversed Z: a larger depth is nearer; 0: nothing drawn
}

void main() {
  vec4 vc = frame.view * vec4(glow.position_size.xyz, 1.0);
  vec4 clip = frame.proj * vc;
  // Behind the eye, or nearer than the near plane: nothing (a triangle of no area off the image).
  if (!(clip.w > 1e-20) || clip.z > clip.w) {
    gl_Position = vec4(-2.0, -2.0, 0.5, 1.0);
    v_disc = vec2(0.0);
    v_radiance = vec4(0.0);
    return;
  }
  bool ortho = frame.camera_pos.w > 0.5;
  vec2 ndc = clip.xy / clip.w;
  vec2 centre_px = (ndc * 0.5 + 0.5) * frame.viewport.xy;
  float px_per_unit = abs(frame.proj[1][1]) / clip.w * 0.5 * frame.viewport.y;
  float radius_px = glow.position_size.w * px_per_unit;
  float energy = 1.0;
  if (radius_px < kMinRadiusPx) {
    energy = radius_px * radius_px / (kMinRadiusPx * kMinRadiusPx);
    radius_px = kMinRadiusPx;
  }
  radius_px = min(radius_px, 4.0 * max(frame.viewport.x, frame.viewport.y));  // the eye inside the sprite
  // The light's depth, moved towards the eye by its core's radius, so that the light's own
  // housing (a surface at the centre) does not occlude it.
  float core = glow.radiance_radius.w;
  float dist = ortho ? 1e30 : length(vc.xyz);
  float visibility = 1.0;
  if (dist > core) {
    vec3 nearer = ortho ? vc.xyz + vec3(0.0, 0.0, core) : vc.xyz * (1.0 - core / dist);
    vec4 nc = frame.proj * vec4(nearer, 1.0);
    float source_depth = nc.w > 0.0 ? nc.z / nc.w : 2.0;
    float core_px = max(core * px_per_unit, 0.5);
    float seen = 0.0, counted = 0.0;
    int n = glow.taps.x;
    if (n > 0) {
      // Vogel's spiral: n taps spread evenly over the core's disc, the first at its centre.
      for (int i = 0; i < n; ++i) {
        float r = core_px * sqrt(float(i) / float(n));
        float a = float(i) * 2.39996323;
        tap(centre_px + r * vec2(cos(a), sin(a)), source_depth, seen, counted);
      }
    } else {
      // Integer counters over the grid's cells on the image (off it no tap counts): a core far
      // off the image or of any size visits at most the image's cells.
      float step = max(1.0, core_px / kReferenceRadiusPx);
      vec2 cells = ceil(frame.viewport.xy / step);
      ivec2 lo = ivec2(clamp(floor((centre_px - core_px) / step), vec2(0.0), cells));
      ivec2 hi = ivec2(clamp(ceil((centre_px + core_px) / step), vec2(0.0), cells));
      for (int y = lo.y; y < hi.y; ++y)
        for (int x = lo.x; x < hi.x; ++x) {
          vec2 p = (vec2(x, y) + 0.5) * step;
          if (distance(p, centre_px) <= core_px) tap(p, source_depth, seen, counted);
        }
      if (counted == 0.0) tap(centre_px, source_depth, seen, counted);  // a core between texel centres
    }
    visibility = counted > 0.0 ? seen / counted : 1.0;
  }
  // One triangle whose inscribed circle is the disc: its corners at twice the radius.
  float a = radians(90.0) + radians(120.0) * float(gl_VertexIndex);
  vec2 corner = 2.0 * vec2(cos(a), sin(a));
  v_disc = corner;
  v_radiance = vec4(min(glow.radiance_radius.rgb * (visibility * energy), vec3(SR_HDR_MAX)), visibility);
  gl_Position = vec4(ndc + corner * radius_px * 2.0 * frame.viewport.zw, 1.0, 1.0);  // z = w: the near plane
}
