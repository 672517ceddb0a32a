// The ray-traced references (renderer/reference/, Embree 3) against analytic answers: a unit
// sphere resting on a plane, a plane above a point for the falloff, a plate edge's penumbra.
#include <gtest/gtest.h>

#include <cmath>

#include "reference/ao_reference.h"
#include "reference/ray_scene.h"
#include "reference/shadow_reference.h"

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

// The shadow reference against the analytic penumbra: a square plate of side 1 at height 1, a
// directional light straight down 10 degrees across. Across the middle of an edge the plate is a
// half-plane to the light's disk: at the floor point x, directions with tan(theta_x) < 0.5 - x
// are blocked, so visibility = 1 - (the disk's part beyond the chord at 0.5 - x), in tangent
// units with the disk's radius tan(5 degrees). 4096 rays per point (a Hammersley set).
TEST(Reference, PlateEdgeMatchesTheAnalyticPenumbra) {
  scene::Scene s;
  auto quad = [&](float half, float y) {
    uint32_t base = uint32_t(s.vertices.size());
    for (glm::vec2 c : {glm::vec2(-1, 1), glm::vec2(1, 1), glm::vec2(1, -1), glm::vec2(-1, -1)}) {
      scene::Vertex v;
      v.position = {c.x * half, y, c.y * half};
      s.vertices.push_back(v);
    }
    s.indices.insert(s.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  };
  quad(0.5f, 1.0f);  // the plate; the floor itself is where the samples lie
  reference::RayScene rays(s);
  const float half_angle = 5.0f * kPi / 180.0f, a = std::tan(half_angle);
  auto segment = [&](float e) {  // the disk's fraction beyond a chord at distance e >= 0
    float t = std::min(e / a, 1.0f);
    return (std::acos(t) - t * std::sqrt(1 - t * t)) / kPi;
  };
  std::vector<AoSample> line;
  std::vector<double> expected;
  for (int k = 0; k <= 20; ++k) {
    float x = 0.4f + 0.2f * k / 20;  // across the edge at x = 0.5, the penumbra 0.5 -+ 0.0875
    line.push_back({{x, 0.0f, 0.0f}, {0, 1, 0}});
    float e = 0.5f - x;  // > 0: the point is under the plate
    double blocked = e >= 0 ? 1.0 - segment(e) : segment(-e);
    expected.push_back(1.0 - blocked);
  }
  reference::ShadowReferenceOptions o;
  o.to_light = {0, 1, 0};
  o.cone = half_angle;
  o.rays = 4096;
  auto v = reference::trace_shadow(rays, line, o);
  for (size_t k = 0; k < line.size(); ++k) EXPECT_NEAR(v[k], expected[k], 0.02) << "x = " << line[k].position.x;
  EXPECT_EQ(v.front(), 0.0f);  // fully under the plate
  EXPECT_EQ(v.back(), 1.0f);   // fully outside
  // A point-like light (cone 0): a step at the edge.
  o.cone = 0.0f;
  o.rays = 8;
  auto hard = reference::trace_shadow(rays, {{{0.49f, 0, 0}, {0, 1, 0}}, {{0.51f, 0, 0}, {0, 1, 0}}}, o);
  EXPECT_EQ(hard[0], 0.0f);
  EXPECT_EQ(hard[1], 1.0f);
}
