#include "camera.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

#include "core/errors.h"

namespace showroom {

glm::mat4 reversed_perspective(float yfov, float aspect, float znear, float zfar) {
  float f = 1.0f / std::tan(yfov * 0.5f);
  glm::mat4 p(0.0f);
  p[0][0] = f / aspect;
  p[1][1] = -f;  // Vulkan's y points down
  p[2][3] = -1.0f;
  if (zfar > 0.0f) {  // z_ndc = (n f / (f - n)) / -z + n / (f - n)... maps -n -> 1, -f -> 0
    p[2][2] = znear / (zfar - znear);
    p[3][2] = znear * zfar / (zfar - znear);
  } else {  // infinite far plane: z_ndc = n / -z
    p[2][2] = 0.0f;
    p[3][2] = znear;
  }
  return p;
}

glm::mat4 reversed_orthographic(float xmag, float ymag, float znear, float zfar) {
  glm::mat4 p(1.0f);
  p[0][0] = 1.0f / xmag;
  p[1][1] = -1.0f / ymag;
  p[2][2] = 1.0f / (zfar - znear);  // -n -> 1, -f -> 0
  p[3][2] = zfar / (zfar - znear);
  return p;
}

namespace {
glm::vec3 to_vec(const std::array<float, 3>& a) { return {a[0], a[1], a[2]}; }

glm::mat4 look_at(glm::vec3 eye, glm::vec3 target, glm::vec3 up) {
  glm::vec3 f = glm::normalize(target - eye);
  if (std::abs(glm::dot(f, glm::normalize(up))) > 0.9999f)  // looking along up: pick another up
    up = std::abs(f.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(0, 0, 1);
  return glm::lookAtRH(eye, target, up);
}

// Near plane for a camera at distance d from a bounding sphere of radius r: in front of the
// sphere, never below a small fraction of the whole depth range.
float fit_near(float d, float r) { return std::max(d - r * 1.05f, (d + r) * 1e-5f); }
// The default view's distance (issue 39's framing), along `dir` from `target`: the bounds' eight
// corners projected fill 90% of the frame's limiting side (5% margins). A box is not symmetric
// in perspective, so the target (when the request gave none) moves in the view plane to centre
// the projected corners, and the distance is found again: three rounds. Bisection on the
// distance, between touching the bounds' sphere and 1.5 times the sphere fit's (which fits).
void fit_box(const scene::Bounds& b, float yfov, float aspect, glm::vec3 up, glm::vec3 dir, bool recentre, glm::vec3& target, glm::vec3& eye) {
  const float ty = std::tan(yfov * 0.5f), tx = ty * aspect, r = std::max(b.radius(), 1e-6f);
  glm::vec3 corners[8];
  for (int i = 0; i < 8; ++i) corners[i] = glm::vec3(i & 1 ? b.max.x : b.min.x, i & 2 ? b.max.y : b.min.y, i & 4 ? b.max.z : b.min.z);
  // The corners' extent in the frame from `e` towards `t`, as fractions of the half-sides (1 fills
  // it), and the projected box's centre; infinite where a corner is behind the eye.
  auto extent = [&](glm::vec3 e, glm::vec3 t, glm::vec2* centre) {
    const glm::mat4 view = look_at(e, t, up);
    glm::vec2 lo(1e30f), hi(-1e30f);
    for (const glm::vec3& c : corners) {
      const glm::vec3 q = glm::vec3(view * glm::vec4(c, 1.0f));
      if (!(-q.z > 1e-6f * r)) return 1e30f;
      const glm::vec2 ndc(q.x / (-q.z * tx), q.y / (-q.z * ty));
      lo = glm::min(lo, ndc), hi = glm::max(hi, ndc);
    }
    if (centre) *centre = (lo + hi) * 0.5f;
    return std::max(hi.x - lo.x, hi.y - lo.y) * 0.5f;
  };
  for (int round = 0; round < 3; ++round) {
    float near_d = r * 1.0001f, far_d = std::max(1.5f * glm::length(eye - target), near_d * 2.0f);
    if (extent(target + dir * far_d, target, nullptr) > 0.9f) return;  // a degenerate view: the sphere's fit stays
    for (int it = 0; it < 48; ++it) {
      const float mid = 0.5f * (near_d + far_d);
      (extent(target + dir * mid, target, nullptr) > 0.9f ? near_d : far_d) = mid;
    }
    eye = target + dir * far_d;
    if (!recentre) return;
    glm::vec2 centre;
    extent(eye, target, &centre);
    // Move the target and the eye together by the centre's offset at the target's distance.
    const glm::mat4 view = look_at(eye, target, up);
    const glm::vec3 right(view[0][0], view[1][0], view[2][0]), camera_up(view[0][1], view[1][1], view[2][1]);
    const glm::vec3 shift = (right * centre.x * tx + camera_up * centre.y * ty) * far_d;
    target += shift, eye += shift;
  }
}
}  // namespace

View make_view(const scene::Scene& scene, const FrameSettings& settings) {
  const ViewSettings& params = settings.view;
  View v;
  float aspect = float(settings.width) / float(settings.height);
  glm::vec3 c = scene.bounds.center();
  float r = std::max(scene.bounds.radius(), 1e-6f);
  if (params.camera) {
    int i = *params.camera;
    if (size_t(i) >= scene.cameras.size())
      throw invalid_scene("camera=" + std::to_string(i) + " but the scene has " +
                                    std::to_string(scene.cameras.size()) + " cameras");
    const scene::Camera& cam = scene.cameras[i];
    if (!cam.placed)
      throw invalid_scene("cameras[" + std::to_string(i) + "] is not used by any node of the scene, so it has no position");
    glm::mat4 world = cam.world;
    // Cameras ignore node scale: rebuild an orthonormal frame.
    glm::vec3 eye(world[3]);
    glm::vec3 fwd = -glm::normalize(glm::vec3(world[2]));
    glm::vec3 up = glm::normalize(glm::vec3(world[1]));
    v.view = look_at(eye, eye + fwd, up);
    v.eye = eye;
    v.znear = cam.znear;
    v.zfar = cam.zfar;
    if (cam.orthographic) {
      v.orthographic = true;
      // Keep the output undistorted: ymag decides, xmag follows the output's aspect.
      v.proj = reversed_orthographic(cam.ymag * aspect, cam.ymag, cam.znear, cam.zfar);
    } else {
      v.proj = reversed_perspective(cam.yfov, aspect, cam.znear, cam.zfar);
    }
    return v;
  }
  float yfov = glm::radians(params.yfov_degrees.value_or(40.0f));
  glm::vec3 up = params.up ? glm::normalize(to_vec(*params.up)) : glm::vec3(0, 1, 0);
  glm::vec3 target = params.target ? to_vec(*params.target) : c;
  glm::vec3 eye;
  if (params.eye) {
    eye = to_vec(*params.eye);
  } else {
    // A three-quarter view from the front, slightly above, far enough to fit the bounds.
    glm::vec3 dir = glm::normalize(glm::vec3(0.3f, 0.42f, 1.0f));
    float fit = std::min(yfov, 2.0f * std::atan(std::tan(yfov * 0.5f) * aspect));
    float dist = r / std::sin(fit * 0.5f) * 1.02f;
    eye = target + dir * dist;
    if (!params.fit_sphere && !scene.bounds.empty()) fit_box(scene.bounds, yfov, aspect, up, dir, !params.target, target, eye);
  }
  if (glm::length(eye - target) < 1e-20f)
    throw invalid_input("'eye' and 'target' are too close together to define a view direction");
  v.eye = eye;
  v.view = look_at(eye, target, up);
  float d = glm::length(eye - c);
  v.znear = fit_near(d, r);
  v.zfar = 0.0f;
  v.proj = reversed_perspective(yfov, aspect, v.znear, 0.0f);
  return v;
}

gpu::FrameUniforms frame_uniforms(const View& v, uint32_t width, uint32_t height) {
  gpu::FrameUniforms u{};
  u.view = v.view;
  u.proj = v.proj;
  u.view_proj = v.proj * v.view;
  glm::mat4 inv_proj = glm::inverse(v.proj);
  glm::mat4 inv_view = glm::inverse(v.view);
  const glm::vec2 corners[4] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
  for (int i = 0; i < 4; ++i) {
    // Two points on the pixel's ray: the near plane (depth 1) and depth 0.5 (finite even for an
    // infinite far plane).
    glm::vec4 n = inv_proj * glm::vec4(corners[i], 1.0f, 1.0f);
    glm::vec4 m = inv_proj * glm::vec4(corners[i], 0.5f, 1.0f);
    glm::vec3 pn = glm::vec3(n) / n.w, pm = glm::vec3(m) / m.w;
    glm::vec3 ray = pm - pn;
    ray /= ray.z;  // z-normalized: P_view = O + z_view * D'
    glm::vec3 origin = pn - ray * pn.z;
    u.ray_origin[i] = glm::vec4(glm::vec3(inv_view * glm::vec4(origin, 1.0f)), 1.0f);
    u.ray_dir[i] = glm::vec4(glm::mat3(inv_view) * ray, 0.0f);
  }
  u.depth_params = glm::vec4(v.proj[2][2], v.proj[3][2], v.proj[2][3], v.proj[3][3]);
  u.camera_pos = glm::vec4(v.eye, v.orthographic ? 1.0f : 0.0f);
  u.viewport = glm::vec4(float(width), float(height), 1.0f / float(width), 1.0f / float(height));
  return u;
}

}  // namespace showroom
