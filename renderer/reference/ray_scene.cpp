#include "reference/ray_scene.h"

#include <embree3/rtcore.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

namespace showroom::reference {

struct RayScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<uint32_t> tri;        // the BVH's triangles, 3 vertex indices each
  std::vector<uint32_t> tri_draw;   // each triangle's draw
  std::vector<glm::vec3> normals;   // the vertices' normals, for intersect()
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

RayScene::RayScene(const scene::Scene& s, int variant, bool with_blend) : impl_(std::make_unique<Impl>()) {
  auto t0 = std::chrono::steady_clock::now();
  impl_->device = rtcNewDevice(nullptr);
  if (!impl_->device) throw std::runtime_error("Embree: cannot create a device (error " + std::to_string(rtcGetDeviceError(nullptr)) + ")");
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
  std::vector<uint32_t>& tri = impl_->tri;
  if (s.draws.empty()) {
    tri = s.indices;
    impl_->tri_draw.assign(tri.size() / 3, UINT32_MAX);
  } else {
    for (size_t k = 0; k < s.draws.size(); ++k) {
      const auto& d = s.draws[k];
      uint32_t m = s.material_of(d, variant);
      bool blend = m < s.materials.size() && s.materials[m].alpha_mode == scene::AlphaMode::blend;
      if (blend && !with_blend) continue;
      tri.insert(tri.end(), s.indices.begin() + d.first_index, s.indices.begin() + d.first_index + d.index_count);
      impl_->tri_draw.insert(impl_->tri_draw.end(), d.index_count / 3, uint32_t(k));
    }
  }
  impl_->normals.resize(s.vertices.size());
  for (size_t i = 0; i < s.vertices.size(); ++i) impl_->normals[i] = s.vertices[i].normal;
  size_t nv = s.vertices.size(), nt = tri.size() / 3;
  if (nt) {  // a scene with nothing opaque has an empty BVH: every ray misses
    RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    // Embree reads 16 bytes per vertex: one float of padding at the end of the buffer.
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv + 1));
    for (size_t i = 0; i < nv; ++i) std::memcpy(v + 3 * i, &s.vertices[i].position, 3 * sizeof(float));
    std::memset(v + 3 * nv, 0, 3 * sizeof(float));
    auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), nt));
    if (nt) std::memcpy(idx, tri.data(), nt * 3 * sizeof(uint32_t));
    rtcCommitGeometry(geom);
    rtcAttachGeometry(impl_->scene, geom);
    rtcReleaseGeometry(geom);
  }
  rtcCommitScene(impl_->scene);
  if (rtcGetDeviceError(impl_->device) != RTC_ERROR_NONE) throw std::runtime_error("Embree: the BVH build failed");
  triangles_ = nt;
  build_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

RayScene::~RayScene() = default;

std::array<uint32_t, 3> RayScene::triangle(uint32_t prim) const {
  const uint32_t* v = &impl_->tri.at(size_t(prim) * 3);
  return {v[0], v[1], v[2]};
}

uint32_t RayScene::triangle_draw(uint32_t prim) const { return impl_->tri_draw.at(prim); }

namespace {
RTCRayHit ray_hit(const glm::vec3& origin, const glm::vec3& dir, float tnear, float tfar) {
  RTCRayHit rh{};
  rh.ray.org_x = origin.x;
  rh.ray.org_y = origin.y;
  rh.ray.org_z = origin.z;
  rh.ray.dir_x = dir.x;
  rh.ray.dir_y = dir.y;
  rh.ray.dir_z = dir.z;
  rh.ray.tnear = tnear;
  rh.ray.tfar = tfar;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  return rh;
}
}  // namespace

float RayScene::hit_distance(const glm::vec3& origin, const glm::vec3& dir, float tnear, float tfar) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh = ray_hit(origin, dir, tnear, tfar);
  rtcIntersect1(impl_->scene, &ctx, &rh);
  return rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? -1.0f : rh.ray.tfar;
}

std::optional<RayHit> RayScene::intersect(const glm::vec3& origin, const glm::vec3& dir, float tnear, float tfar) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh = ray_hit(origin, dir, tnear, tfar);
  rtcIntersect1(impl_->scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID || rh.hit.primID >= impl_->tri_draw.size()) return std::nullopt;
  RayHit hit;
  hit.t = rh.ray.tfar;
  hit.draw = impl_->tri_draw[rh.hit.primID];
  const uint32_t* v = &impl_->tri[size_t(rh.hit.primID) * 3];
  float u = rh.hit.u, w = rh.hit.v;  // Embree's barycentrics: P = (1-u-v) v0 + u v1 + v v2
  glm::vec3 n = (1.0f - u - w) * impl_->normals[v[0]] + u * impl_->normals[v[1]] + w * impl_->normals[v[2]];
  glm::vec3 ng(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
  if (!(glm::dot(n, n) > 1e-12f) || !std::isfinite(n.x + n.y + n.z)) n = ng;  // degenerate normals: the face's
  float len = glm::length(n);
  n = len > 0.0f && std::isfinite(len) ? n / len : -dir;
  ng = glm::dot(ng, ng) > 0.0f && std::isfinite(ng.x + ng.y + ng.z) ? glm::normalize(ng) : n;
  // Which side the ray met: the face's, turned the way its vertex normals point on the whole (the
  // interpolated normal alone gets grazing hits on coarse smooth meshes wrong).
  glm::vec3 vn = impl_->normals[v[0]] + impl_->normals[v[1]] + impl_->normals[v[2]];
  float facing = glm::dot(ng, vn);
  hit.front = (facing < 0.0f ? -glm::dot(ng, dir) : glm::dot(ng, dir)) <= 0.0f;
  if (glm::dot(n, dir) > 0.0f) n = -n;  // the side the ray came from (a back face shows its back)
  if (glm::dot(ng, dir) > 0.0f) ng = -ng;
  hit.normal = n;
  hit.face_normal = ng;
  hit.prim = rh.hit.primID;
  hit.vertices = {v[0], v[1], v[2]};
  hit.barycentric = {u, w};
  return hit;
}

bool RayScene::occluded(const glm::vec3& origin, const glm::vec3& dir, float tnear, float tfar) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay ray{};
  ray.org_x = origin.x;
  ray.org_y = origin.y;
  ray.org_z = origin.z;
  ray.dir_x = dir.x;
  ray.dir_y = dir.y;
  ray.dir_z = dir.z;
  ray.tnear = tnear;
  ray.tfar = tfar;
  ray.mask = 0xFFFFFFFFu;
  rtcOccluded1(impl_->scene, &ctx, &ray);
  return ray.tfar < 0.0f;  // Embree sets tfar to -inf on a hit
}

}  // namespace showroom::reference
