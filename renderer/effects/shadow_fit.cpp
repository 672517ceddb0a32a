#include "effects/shadow_fit.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <glm/gtc/matrix_transform.hpp>

namespace showroom::effects {

namespace {

struct Plane {
  glm::vec3 n;
  float d;  // inside: dot(n, p) + d >= 0
  float at(const glm::vec3& p) const { return glm::dot(n, p) + d; }
};

Plane plane_through(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c, const glm::vec3& inside) {
  glm::vec3 n = glm::cross(b - a, c - a);
  Plane p{n, -glm::dot(n, a)};
  if (p.at(inside) < 0) p = {-n, -p.d};
  return p;
}

// Sutherland-Hodgman: the part of a convex polygon on the inner side of a plane.
std::vector<glm::vec3> clip(const std::vector<glm::vec3>& poly, const Plane& pl) {
  std::vector<glm::vec3> out;
  for (size_t i = 0; i < poly.size(); ++i) {
    const glm::vec3 &a = poly[i], &b = poly[(i + 1) % poly.size()];
    float da = pl.at(a), db = pl.at(b);
    if (da >= 0) out.push_back(a);
    if ((da >= 0) != (db >= 0)) out.push_back(a + (b - a) * (da / (da - db)));
  }
  return out;
}

// A hexahedron's 8 corners (bit 0: x, 1: y, 2: z side) as its 6 quads and 6 inward planes.
std::array<std::vector<glm::vec3>, 6> faces(const std::array<glm::vec3, 8>& c) {
  static const int q[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
  std::array<std::vector<glm::vec3>, 6> f;
  for (int i = 0; i < 6; ++i) f[size_t(i)] = {c[size_t(q[i][0])], c[size_t(q[i][1])], c[size_t(q[i][2])], c[size_t(q[i][3])]};
  return f;
}
std::array<Plane, 6> planes(const std::array<glm::vec3, 8>& c) {
  glm::vec3 centre(0.0f);
  for (auto& p : c) centre += p * 0.125f;
  auto f = faces(c);
  std::array<Plane, 6> out;
  for (size_t i = 0; i < 6; ++i) out[i] = plane_through(f[i][0], f[i][1], f[i][2], centre);
  return out;
}

}  // namespace

std::vector<glm::vec3> visible_part(const glm::vec3& lo, const glm::vec3& hi, const View& view) {
  std::array<glm::vec3, 8> box;
  for (int i = 0; i < 8; ++i) box[size_t(i)] = {i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z};
  glm::mat4 to_world = glm::inverse(view.view);
  float far = view.zfar;
  if (!(far > view.znear)) {  // infinite: just past the box's farthest corner
    far = view.znear;
    for (auto& p : box) far = std::max(far, -(view.view * glm::vec4(p, 1.0f)).z);
    far = far * 1.01f + 1e-30f;
  }
  // The frustum's corners in view space: x, y spread 1/P[0][0], 1/P[1][1] per unit of distance
  // (perspective) or absolutely (orthographic); glTF cameras are symmetric.
  float sx = 1.0f / view.proj[0][0], sy = 1.0f / view.proj[1][1];
  std::array<glm::vec3, 8> frustum;
  for (int i = 0; i < 8; ++i) {
    float t = i & 4 ? far : view.znear, k = view.orthographic ? 1.0f : t;
    glm::vec3 v((i & 1 ? sx : -sx) * k, (i & 2 ? sy : -sy) * k, -t);
    frustum[size_t(i)] = glm::vec3(to_world * glm::vec4(v, 1.0f));
  }
  for (auto& p : frustum)
    if (!std::isfinite(p.x + p.y + p.z)) return {box.begin(), box.end()};  // a degenerate view: all of it
  // The region's vertices lie on the box's faces clipped by the frustum, or on the frustum's
  // faces clipped by the box.
  std::vector<glm::vec3> out;
  auto clip_all = [&](const std::array<glm::vec3, 8>& a, const std::array<glm::vec3, 8>& b) {
    auto pl = planes(b);
    for (auto& face : faces(a)) {
      std::vector<glm::vec3> poly = face;
      for (auto& p : pl) {
        if (poly.empty()) break;
        poly = clip(poly, p);
      }
      out.insert(out.end(), poly.begin(), poly.end());
    }
  };
  // A flat box (the stage's square) has no volume to clip the frustum by; its faces suffice.
  clip_all(box, frustum);
  if (hi.x > lo.x && hi.y > lo.y && hi.z > lo.z) clip_all(frustum, box);
  return out;
}

FitRegion directional_region(const scene::Bounds& b, const StageGeometry& stage, const View& view) {
  glm::vec3 lo = b.empty() ? glm::vec3(-1.0f) : b.min, hi = b.empty() ? glm::vec3(1.0f) : b.max;
  FitRegion r;
  for (int i = 0; i < 8; ++i) r.casters.push_back({i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z});
  r.receivers = visible_part(lo, hi, view);
  if (stage.drawn() && view.eye.y > stage.centre.y) {  // from below, the stage is not drawn
    glm::vec3 c = stage.centre, e(stage.radius, 0.0f, stage.radius);
    std::vector<glm::vec3> floor = visible_part(c - e, c + e, view);
    r.receivers.insert(r.receivers.end(), floor.begin(), floor.end());
  }
  if (r.receivers.empty()) r.receivers = r.casters;  // nothing in view: the map is not looked at
  return r;
}

FitRegion scene_region(const scene::Bounds& b, const StageGeometry& stage, glm::vec3 dir) {
  glm::vec3 lo = b.empty() ? glm::vec3(-1.0f) : b.min, hi = b.empty() ? glm::vec3(1.0f) : b.max;
  FitRegion r;
  for (int i = 0; i < 8; ++i) r.casters.push_back({i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z});
  r.receivers = r.casters;
  if (!stage.drawn()) return r;
  const glm::vec3 c = stage.centre, e(stage.radius, 0.0f, stage.radius);
  const float len = glm::length(dir);
  // Steeper than 1e-3 below the horizon: the shadows' reach stays within float's range.
  if (len > 0.0f && dir.y / len < -1e-3f) {
    dir /= len;
    for (const glm::vec3& p : r.casters) {
      float t = std::max((c.y - p.y) / dir.y, 0.0f);
      glm::vec3 q = glm::clamp(p + dir * t, c - e, c + e);
      r.receivers.push_back({q.x, c.y, q.z});
    }
    return r;
  }
  for (int i = 0; i < 4; ++i) r.receivers.push_back(c + glm::vec3(i & 1 ? e.x : -e.x, 0.0f, i & 2 ? e.z : -e.z));
  return r;
}

LightFit fit_directional(const FitRegion& region, glm::vec3 dir, uint32_t size, float margin) {
  glm::vec3 lo = region.casters[0], hi = region.casters[0];
  for (const glm::vec3& p : region.casters) lo = glm::min(lo, p), hi = glm::max(hi, p);
  glm::vec3 c = 0.5f * (lo + hi);
  dir = glm::normalize(dir);
  glm::vec3 up = std::abs(dir.y) < 0.99f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
  // Looking along dir from the origin, then moved: c + dir would lose dir in a far-off scene.
  glm::mat4 at_centre = glm::lookAtRH(glm::vec3(0.0f), dir, up) * glm::translate(glm::mat4(1.0f), -c);
  const float big = std::numeric_limits<float>::max();
  glm::vec3 mn(big), mx(-big), cmn(big), cmx(-big);
  for (const glm::vec3& p : region.receivers) {
    glm::vec3 v = glm::vec3(at_centre * glm::vec4(p, 1.0f));
    mn = glm::min(mn, v), mx = glm::max(mx, v);
  }
  for (const glm::vec3& p : region.casters) {
    glm::vec3 v = glm::vec3(at_centre * glm::vec4(p, 1.0f));
    cmn = glm::min(cmn, v), cmx = glm::max(cmx, v);
  }
  // Across the light: the receivers where casters are (a stage reaching far beyond the scene
  // would otherwise coarsen every texel); along it: everything between them and the light.
  mn.x = std::max(mn.x, cmn.x), mn.y = std::max(mn.y, cmn.y), mx.x = std::min(mx.x, cmx.x), mx.y = std::min(mx.y, cmx.y);
  if (!(mn.x <= mx.x && mn.y <= mx.y)) mn.x = cmn.x, mn.y = cmn.y, mx.x = cmx.x, mx.y = cmx.y;  // no receiver in view under a caster
  mn.z = std::min(mn.z, cmn.z), mx.z = std::max(mx.z, cmx.z);
  // `margin` texels more where casters are beyond the receivers (the soft rungs' filters reach
  // that far); none where the receivers already span them.
  if (margin > 1.0f) {
    float grow = margin * std::max(mx.x - mn.x, mx.y - mn.y) / float(size);
    mn.x = std::max(mn.x - grow, cmn.x), mn.y = std::max(mn.y - grow, cmn.y);
    mx.x = std::min(mx.x + grow, cmx.x), mx.y = std::min(mx.y + grow, cmx.y);
  }
  float half = 0.5f * std::max({mx.x - mn.x, mx.y - mn.y, 1e-30f});
  half *= 1.0f + 2.0f / float(size);  // a texel of margin so the region's rim is inside the map
  float depth = std::max(mx.z - mn.z, 1e-30f), pad = 0.01f * depth + 1e-30f;
  LightFit f;
  // Centred on the region across the light, the eye `pad` before the nearest point and the far
  // plane `pad` past the farthest: no point lies on a clipping plane.
  glm::vec3 shift(0.5f * (mn.x + mx.x), 0.5f * (mn.y + mx.y), mx.z + pad);
  f.view = glm::translate(glm::mat4(1.0f), -shift) * at_centre;
  f.depth_range = depth + 2 * pad;
  f.proj = reversed_orthographic(half, half, 0.0f, f.depth_range);
  f.eye = glm::vec3(glm::inverse(f.view)[3]);
  f.texel = 2 * half / float(size);
  return f;
}

// A spot light's perspective map: from its position along its axis, the cone (outer angle and a
// texel of margin) as the field of view, near and far planes around the points it must cover.
LightFit fit_spot(const std::vector<glm::vec3>& points, const scene::Light& light, uint32_t size) {
  glm::vec3 dir = glm::normalize(light.direction), eye = light.position;
  glm::vec3 up = std::abs(dir.y) < 0.99f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
  LightFit f;
  f.perspective = true;
  f.eye = eye;
  f.view = glm::lookAtRH(eye, eye + dir, up);
  float lo = std::numeric_limits<float>::max(), hi = 0.0f;
  for (const glm::vec3& p : points) {
    float along = glm::dot(p - eye, dir);
    lo = std::min(lo, along), hi = std::max(hi, along);
  }
  float far = std::max(hi, 1e-30f) * 1.01f;
  // Before the nearest point, but not so near that the depth range's precision is lost.
  float near = std::clamp(lo * 0.99f, far * 1e-4f, far * 0.5f);
  float half = std::min(std::max(light.outer_cone, 1e-3f), 1.45f);  // up to 83 degrees off the axis
  float fov = 2.0f * std::atan(std::tan(half) * (1.0f + 2.0f / float(size)));
  f.proj = reversed_perspective(fov, 1.0f, near, far);
  f.near = near;
  f.depth_range = far - near;
  f.texel = 2.0f * std::tan(0.5f * fov) / float(size);
  return f;
}

}  // namespace showroom::effects
