// The ray-traced AO reference (renderer/reference/, Embree 3) against analytic answers: a unit
// sphere resting on a plane, and a plane above a point for the falloff.
#include <gtest/gtest.h>

#include <cmath>

#include "reference/ao_reference.h"
#include "reference/ray_scene.h"

using namespace showroom;
using reference::AoSample;

namespace {
constexpr float kPi = 3.14159265358979f;

// A UV sphere of `segments` x `segments / 2` quads: its inscribed polyhedron is within
// 1 - cos(pi / segments) of the radius (1e-4 at 256).
scene::Scene sphere(glm::vec3 centre, float r, int segments = 256) {
  scene::Scene s;
  int rings = segments / 2;
  for (int i = 0; i <= rings; ++i)
    for (int j = 0; j <= segments; ++j) {
      float theta = kPi * i / rings, phi = 2 * kPi * j / segments;
      scene::Vertex v;
      v.position = centre + r * glm::vec3(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
      s.vertices.push_back(v);
    }
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      uint32_t a = i * (segments + 1) + j, b = a + segments + 1;
      s.indices.insert(s.indices.end(), {a, b, a + 1, a + 1, b, b + 1});
    }
  return s;
}
}  // namespace

// Ground truth with a radius far beyond the scene: on the plane at horizontal distance d from
// the contact point of a sphere of radius r, visibility is 1 - r^3 / (d^2 + r^2)^(3/2) (the
// sphere's form factor). Ring averages of 32 points, 1024 rays each: Monte Carlo sigma < 0.003.
TEST(Reference, SphereOnAPlaneMatchesTheAnalyticProfile) {
  const float r = 1.0f;
  reference::RayScene rays(sphere({0, r, 0}, r));
  EXPECT_EQ(rays.triangles(), 256u * 128u * 2u);
  EXPECT_GE(rays.build_ms(), 0.0);
  for (float d : {0.25f, 0.5f, 1.0f, 2.0f, 4.0f}) {
    std::vector<AoSample> ring;
    for (int k = 0; k < 32; ++k) {
      float a = 2 * kPi * k / 32;
      ring.push_back({{d * std::cos(a), 0.0f, d * std::sin(a)}, {0, 1, 0}});
    }
    auto v = reference::trace_ao(rays, ring, {1e6f, 1024, 7});
    double mean = 0;
    for (float x : v) mean += x;
    mean /= v.size();
    double expected = 1.0 - std::pow(r, 3) / std::pow(d * d + r * r, 1.5);
    EXPECT_NEAR(mean, expected, 0.01) << "d = " << d;
  }
}

// The falloff the screen-space rungs share, W = 1 - t^2/R^2: under a plane at height h, a
// cosine-weighted ray at cos c hits at h / c, so mean W = 1 - a^2 + 2 a^2 ln a with a = h / R.
TEST(Reference, FalloffUnderAPlaneMatchesTheIntegral) {
  scene::Scene s;
  float h = 1.0f, half = 100.0f;
  for (auto [x, z] : {std::pair{-half, -half}, {half, -half}, {half, half}, {-half, half}}) {
    scene::Vertex v;
    v.position = {x, h, z};
    s.vertices.push_back(v);
  }
  s.indices = {0, 1, 2, 0, 2, 3};
  reference::RayScene rays(s);
  for (float radius : {2.0f, 4.0f}) {
    std::vector<AoSample> pts(64, AoSample{{0, 0, 0}, {0, 1, 0}});
    for (size_t i = 0; i < pts.size(); ++i) pts[i].position.x = 0.01f * i;
    auto v = reference::trace_ao(rays, pts, {radius, 1024, 3});
    double mean = 0;
    for (float x : v) mean += x;
    mean /= v.size();
    double a = h / radius;
    EXPECT_NEAR(mean, a * a - 2 * a * a * std::log(a), 0.01) << "radius " << radius;
  }
  // Nothing above within the radius: unoccluded. A bad normal: unoccluded, not NaN.
  auto open = reference::trace_ao(rays, {{{0, 0, 0}, {0, -1, 0}}, {{0, 0, 0}, {0, 0, 0}}, {{0, 0, 0}, {NAN, 0, 0}}}, {0.5f, 64, 1});
  for (float x : open) EXPECT_EQ(x, 1.0f);
}
