// The shadows effect (renderer/effects/shadows.cpp): which lights cast, what the shadow output
// holds, and the hard cases: a plate's shadow where geometry puts it, no acne on a lit plane at
// 80 degrees to the light, a light parallel to its receiver, tiny and huge scenes, the soft
// rungs against the analytic penumbra, light bleeding under stacked occluders, peter-panning.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <tuple>
#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "camera.h"
#include "effects/shadow_fit.h"
#include "core/srgb.h"
#include "gltf_builder.h"
#include "renderer.h"
#include "scene/default_scene.h"
#include "scene/gltf_import.h"
#include "scene_shapes.h"
#include "render_params.h"
#include "validated_renderer.h"

using namespace showroom;
using nlohmann::json;

namespace {
constexpr int W = 96, H = 96;
constexpr float kView = 2.5f;  // the camera sees x and z in [-kView, kView]

// The quaternion turning -Z (a glTF light's and camera's forward) into `d`.
std::vector<double> facing(glm::vec3 d) {
  glm::vec3 a(0, 0, -1), b = glm::normalize(d);
  float c = glm::dot(a, b);
  if (c > 0.999999f) return {0, 0, 0, 1};
  glm::vec3 axis = glm::cross(a, b);
  if (glm::length(axis) < 1e-6f) return {1, 0, 0, 0};  // opposite: half a turn about X
  axis = glm::normalize(axis);
  float h = 0.5f * std::acos(std::clamp(c, -1.0f, 1.0f));
  return {axis.x * std::sin(h), axis.y * std::sin(h), axis.z * std::sin(h), std::cos(h)};
}

// A floor (y = 0, facing up, half size 4); on it a plate of side 1 at height 1, two plates
// stacked (side 1 at 0.25, side 0.6 at 1.5) or a unit cube (also without the floor); one light travelling along `light_dir`; and an
// orthographic camera looking straight down (or from `to_camera`); `k` scales it all.
enum class Occluder { none, plate, stacked, box, box_alone };

scene::Scene occluder_scene(Occluder what, glm::vec3 light_dir, json light_extras = nullptr, const char* type = "directional",
                            float k = 1.0f, glm::vec3 to_camera = {0, 1, 0}) {
  test::GltfBuilder b;
  // A quad through four corners (counter-clockwise seen from where `n` points).
  auto quad4 = [&](std::vector<glm::vec3> c, glm::vec3 n) {
    std::vector<float> pos, nrm;
    for (auto& v : c) pos.insert(pos.end(), {v.x * k, v.y * k, v.z * k}), nrm.insert(nrm.end(), {n.x, n.y, n.z});
    return b.node({{"mesh", b.mesh(b.floats(pos, "VEC3", 3), b.floats(nrm, "VEC3", 3), b.indices({0, 1, 2, 0, 2, 3}))}});
  };
  auto quad = [&](float half, float y) {
    return quad4({{-half, y, half}, {half, y, half}, {half, y, -half}, {-half, y, -half}}, {0, 1, 0});
  };
  std::vector<int> roots;
  if (what != Occluder::box_alone) roots.push_back(quad(4.0f, 0.0f));
  if (what == Occluder::plate) roots.push_back(quad(0.5f, 1.0f));
  if (what == Occluder::stacked) roots.push_back(quad(0.5f, 0.25f)), roots.push_back(quad(0.3f, 1.5f));
  if (what == Occluder::box || what == Occluder::box_alone) {  // a unit cube standing on the floor: its top and four sides
    roots.push_back(quad(0.5f, 1.0f));
    roots.push_back(quad4({{0.5f, 0, 0.5f}, {0.5f, 0, -0.5f}, {0.5f, 1, -0.5f}, {0.5f, 1, 0.5f}}, {1, 0, 0}));
    roots.push_back(quad4({{-0.5f, 0, -0.5f}, {-0.5f, 0, 0.5f}, {-0.5f, 1, 0.5f}, {-0.5f, 1, -0.5f}}, {-1, 0, 0}));
    roots.push_back(quad4({{-0.5f, 0, 0.5f}, {0.5f, 0, 0.5f}, {0.5f, 1, 0.5f}, {-0.5f, 1, 0.5f}}, {0, 0, 1}));
    roots.push_back(quad4({{0.5f, 0, -0.5f}, {-0.5f, 0, -0.5f}, {-0.5f, 1, -0.5f}, {0.5f, 1, -0.5f}}, {0, 0, -1}));
  }
  json light = {{"type", type}, {"intensity", 3.0}};
  if (std::string(type) == "spot") light["spot"] = {{"outerConeAngle", 0.6}};
  if (!light_extras.is_null()) light["extras"] = light_extras;
  b.j["extensionsUsed"] = {"KHR_lights_punctual"};
  b.j["extensions"] = {{"KHR_lights_punctual", {{"lights", {light}}}}};
  roots.push_back(b.node({{"rotation", facing(light_dir)},
                          {"translation", {0.0, 3.0 * k, 0.0}},
                          {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}}));
  b.j["cameras"] = {{{"type", "orthographic"},
                     {"orthographic", {{"xmag", kView * k}, {"ymag", kView * k}, {"znear", 0.1 * k}, {"zfar", 20.0 * k}}}}};
  glm::vec3 eye = glm::normalize(to_camera) * 6.0f * k;
  roots.push_back(b.node({{"camera", 0}, {"rotation", facing(-to_camera)}, {"translation", {eye.x, eye.y, eye.z}}}));
  b.scene(roots);
  return scene::import_gltf(b.glb(), scene::Bundle{}, {});
}

scene::Scene plate_scene(glm::vec3 light_dir, bool plate, json light_extras = nullptr, const char* type = "directional",
                         float k = 1.0f, glm::vec3 to_camera = {0, 1, 0}) {
  return occluder_scene(plate ? Occluder::plate : Occluder::none, light_dir, light_extras, type, k, to_camera);
}

// Every rung drawn from a shadow map, from the lowest quality to the highest.
const std::vector<std::string> kMapRungs = {"hard", "vsm", "pcf", "vsm-soft", "pcss"};

FrameSettings shadow_frame(const std::string& rung = "") {
  FrameSettings f;
  f.width = W;
  f.height = H;
  f.view.camera = 0;
  f.outputs = {output_named("shadow"), Output::depth};
  f.color = ColorEncoding::linear_hdr;
  f.format = ImageFormat::exr;
  f.effects["ao"].enabled = false;
  if (!rung.empty()) f.effects["shadows"].rung = rung;
  return f;
}

bool ran(const RenderResult& r, const std::string& prefix) {
  return std::any_of(r.passes.begin(), r.passes.end(), [&](auto& p) { return p.name.rfind(prefix, 0) == 0; });
}
const effects::EffectRun* report(const RenderResult& r, const std::string& name) {
  for (auto& e : r.effects)
    if (e.name == name) return &e;
  return nullptr;
}

// The shadow frame at `size` with the world positions and depths to find the floor by.
FrameSettings floor_frame(const std::string& rung, uint32_t size = W) {
  FrameSettings f = shadow_frame(rung);
  f.width = f.height = size;
  f.outputs = {output_named("shadow"), Output::position, Output::depth};
  return f;
}
// Calls f(world position, visibility) for every pixel of the floor (y = 0) in a floor_frame render.
template <class F>
void for_each_floor_pixel(const RenderResult& res, F&& f) {
  const auto& vis = res.layer(output_named("shadow"))->data;
  const auto& pos = res.layer(Output::position)->data;
  const auto& depth = res.layer(Output::depth)->data;
  for (size_t i = 0; i < vis.size(); ++i) {
    glm::vec3 p(pos[i * 3], pos[i * 3 + 1], pos[i * 3 + 2]);
    if (depth[i] > 0.0f && std::abs(p.y) <= 1e-3f) f(p, vis[i]);
  }
}

// World x and z of pixel (col, row): the camera looks down with -z up the image.
glm::vec2 floor_at(int col, int row) {
  return {-kView + (col + 0.5f) / W * 2 * kView, -kView + (row + 0.5f) / H * 2 * kView};
}
// The plate's shadow (light along (0.5, -1, 0)): floor pixels well inside it dark, well outside
// it lit; answers how many of each were checked.
std::pair<int, int> check_plate_shadow(const std::vector<float>& vis, const std::vector<float>& depth) {
  int inside = 0, outside = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      if (depth[y * W + x] < 5.5f) continue;  // the plate is 5 from the camera, the floor 6
      glm::vec2 p = floor_at(x, y);
      float v = vis[y * W + x];
      if (p.x > 0.6f && p.x < 0.9f && std::abs(p.y) < 0.4f) {
        EXPECT_LE(v, 0.02f) << "shadow " << p.x << "," << p.y;
        ++inside;
      } else if (p.x > 1.15f || p.x < -0.65f || std::abs(p.y) > 0.65f) {
        EXPECT_GE(v, 0.99f) << "open floor " << p.x << "," << p.y;
        ++outside;
      }
    }
  return {inside, outside};
}
}  // namespace

// The light travels along (0.5, -1, 0): the plate's shadow lies on the floor over x in [0, 1],
// z in [-0.5, 0.5], its part x > 0.5 visible beside the plate. Inside it: dark; well outside
// it: lit (which also shows no acne at 27 degrees); the plate's top: lit.
TEST(Shadows, PlateShadowFallsWhereTheGeometryPutsIt) {
  auto& r = test::renderer();
  scene::Scene s = plate_scene({0.5f, -1.0f, 0.0f}, true);
  auto gpu = r.upload(s);
  for (const std::string& rung : kMapRungs) {
    SCOPED_TRACE(rung);
    RenderResult res = r.render(*gpu, shadow_frame(rung));
    ASSERT_TRUE(ran(res, "shadows.map") && ran(res, "shadows.lookup"));
    ASSERT_EQ(report(res, "shadows")->rung, rung);
    const auto& vis = res.layer(output_named("shadow"))->data;
    const auto& depth = res.layer(Output::depth)->data;
    int top = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        float v = vis[y * W + x];
        ASSERT_TRUE(std::isfinite(v) && v >= 0.0f && v <= 1.0f) << v;
        glm::vec2 p = floor_at(x, y);
        if (depth[y * W + x] < 5.5f && std::abs(p.x) < 0.4f && std::abs(p.y) < 0.4f) {
          EXPECT_GE(v, 0.99f) << "plate " << p.x << "," << p.y;
          ++top;
        }
      }
    auto [inside, outside] = check_plate_shadow(vis, depth);
    EXPECT_GT(inside, 20);
    EXPECT_GT(outside, W * H / 2);
    EXPECT_GT(top, 100);
    // `hard` is a step at the geometric edge x = 1 (within two map texels and a pixel).
    if (rung == "hard") {
      int row = H / 2;
      for (int x = 0; x < W; ++x) {
        float px = floor_at(x, row).x;
        if (depth[row * W + x] < 5.5f) continue;
        if (px > 0.55f && px < 0.95f) {
          EXPECT_EQ(vis[row * W + x], 0.0f) << px;
        }
        if (px > 1.05f) {
          EXPECT_EQ(vis[row * W + x], 1.0f) << px;
        }
      }
    }
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// A light straight down puts the plate's top on the nearest plane of the map's fit: it must still
// be drawn (not clipped), so the floor under the plate, seen from the side, is dark.
TEST(Shadows, TopOfTheBoundsStillCasts) {
  auto& r = test::renderer();
  scene::Scene s = plate_scene({0.0f, -1.0f, 0.0f}, true, nullptr, "directional", 1.0f, {1.0f, 1.0f, 0.0f});
  auto gpu = r.upload(s);
  for (const std::string& rung : kMapRungs) {
    int under = 0;
    for_each_floor_pixel(r.render(*gpu, floor_frame(rung)), [&](glm::vec3 p, float v) {
      if (std::abs(p.x) < 0.4f && std::abs(p.z) < 0.4f) {
        EXPECT_LE(v, 0.02f) << rung << " at " << p.x << "," << p.z;
        ++under;
      }
    });
    EXPECT_GT(under, 50) << rung;
  }
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// A lit plane at 80 degrees to the light, nothing above it: no acne (visibility >= 0.99); and a
// light exactly parallel to it: finite everywhere (its visibility is 0 there: a receiver that
// does not face the light is in its own shadow).
TEST(Shadows, GrazingAndParallelLightsLeaveAPlaneLit) {
  auto& r = test::renderer();
  float a = 80.0f * 3.14159265f / 180.0f;
  for (glm::vec3 dir : {glm::vec3(std::sin(a), -std::cos(a), 0.0f), glm::vec3(0.3f, -std::cos(a), -std::sin(a))}) {
    scene::Scene s = plate_scene(dir, false);
    auto gpu = r.upload(s);
    for (const std::string& rung : kMapRungs) {
      RenderResult res = r.render(*gpu, shadow_frame(rung));
      ASSERT_TRUE(ran(res, "shadows.lookup"));
      float lo = 1.0f;
      for (float v : res.layer(output_named("shadow"))->data) lo = std::min(lo, v);
      EXPECT_GE(lo, 0.99f) << rung;
    }
  }
  scene::Scene parallel = plate_scene({1.0f, 0.0f, 0.0f}, true);
  auto gpu = r.upload(parallel);
  FrameSettings f = shadow_frame("pcf");
  f.outputs = {output_named("shadow"), Output::color};
  RenderResult res = r.render(*gpu, f);
  for (auto& layer : res.layers)
    for (float v : layer.data) ASSERT_TRUE(std::isfinite(v));
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Only a casting directional or spot light calls for shadows: castShadows false, a point light
// (lit unshadowed), shadows:off and quality=off run no shadow pass and leave the output at 1;
// explain says why.
TEST(Shadows, OnlyACastingLightCallsForThem) {
  auto& r = test::renderer();
  struct Case {
    scene::Scene s;
    std::string why;
  };
  std::vector<Case> cases;
  cases.push_back({plate_scene({0.5f, -1, 0}, true, {{"showroom", {{"castShadows", false}}}}), "no light casts"});
  cases.push_back({plate_scene({0.5f, -1, 0}, true, nullptr, "point"), "point lights are lit unshadowed"});
  for (auto& c : cases) {
    auto gpu = r.upload(c.s);
    RenderResult res = r.render(*gpu, shadow_frame());
    EXPECT_FALSE(ran(res, "shadows.")) << c.why;
    EXPECT_NE(report(res, "shadows")->why.find(c.why), std::string::npos) << report(res, "shadows")->why;
    for (float v : res.layer(output_named("shadow"))->data) ASSERT_EQ(v, 1.0f);
  }
  scene::Scene s = plate_scene({0.5f, -1, 0}, true);
  auto gpu = r.upload(s);
  FrameSettings off = shadow_frame();
  off.effects["shadows"].enabled = false;
  FrameSettings quality_off = shadow_frame();
  quality_off.quality = Quality::off;
  for (auto* f : {&off, &quality_off}) {
    RenderResult res = r.render(*gpu, *f);
    EXPECT_FALSE(ran(res, "shadows."));
    for (float v : res.layer(output_named("shadow"))->data) ASSERT_EQ(v, 1.0f);
  }
  // extras.showroom is checked.
  EXPECT_THROW(plate_scene({0, -1, 0}, true, {{"showroom", {{"castShadows", "yes"}}}}), RenderError);
  EXPECT_THROW(plate_scene({0, -1, 0}, true, {{"showroom", {{"angularDiameterDeg", -1}}}}), RenderError);
  EXPECT_NO_THROW(plate_scene({0, -1, 0}, true, {{"showroom", {{"angularDiameterDeg", 10}, {"radius", 0.5}}}}));
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// The lighting multiplies the shadowed light's direct light by the visibility and leaves ambient
// light alone: in the shadow, diffuse light drops but stays above zero (the studio ambient).
TEST(Shadows, DarkenDirectLightOnly) {
  auto& r = test::renderer();
  scene::Scene s = plate_scene({0.5f, -1.0f, 0.0f}, true);
  auto gpu = r.upload(s);
  FrameSettings with = shadow_frame("hard");
  with.outputs = {Output::diffuse, output_named("shadow")};
  FrameSettings without = with;
  without.effects["shadows"].enabled = false;
  RenderResult a = r.render(*gpu, with), b = r.render(*gpu, without);
  const auto& da = a.layer(Output::diffuse)->data;
  const auto& db = b.layer(Output::diffuse)->data;
  const auto& vis = a.layer(output_named("shadow"))->data;
  size_t ch = da.size() / vis.size();
  int shadowed = 0;
  for (size_t i = 0; i < vis.size(); ++i) {
    if (vis[i] == 0.0f) {
      EXPECT_LT(da[i * ch], 0.5f * db[i * ch]);
      EXPECT_GT(da[i * ch], 0.0f);  // ambient remains
      ++shadowed;
    } else if (vis[i] == 1.0f) {
      EXPECT_NEAR(da[i * ch], db[i * ch], 1e-4f + 1e-4f * db[i * ch]);
    }
  }
  EXPECT_GT(shadowed, 20);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// The same scene 1e-3 and 1e4 times as large casts the same shadow; the default scene's studio
// key light casts, and explain names the map's texel size.
TEST(Shadows, TinyAndHugeScenesAndTheStudioKeyLight) {
  auto& r = test::renderer();
  for (std::string rung : {"pcf", "vsm-soft"}) {
  std::vector<float> base;
  for (float k : {1.0f, 1e-3f, 1e4f}) {
    SCOPED_TRACE(rung + " at " + std::to_string(k));
    scene::Scene s = plate_scene({0.5f, -1.0f, 0.0f}, true, nullptr, "directional", k);
    auto gpu = r.upload(s);
    RenderResult res = r.render(*gpu, shadow_frame(rung));
    const auto& vis = res.layer(output_named("shadow"))->data;
    if (base.empty()) {
      base = vis;
      continue;
    }
    double diff = 0;
    for (size_t i = 0; i < vis.size(); ++i) diff += std::abs(vis[i] - base[i]);
    EXPECT_LT(diff / vis.size(), 0.01);
  }
  }
  scene::Scene d = scene::default_scene();
  auto gpu = r.upload(d);
  FrameSettings f = shadow_frame();
  f.view.camera.reset();
  RenderResult res = r.render(*gpu, f);
  const effects::EffectRun* e = report(res, "shadows");
  ASSERT_TRUE(e && e->added);
  EXPECT_EQ(e->rung, "pcf");  // quality=balanced
  EXPECT_NE(e->why.find("texel"), std::string::npos) << e->why;
  float lo = 1.0f;
  for (float v : res.layer(output_named("shadow"))->data) lo = std::min(lo, v);
  EXPECT_LT(lo, 0.1f);  // the spheres shadow the floor
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// shadows:reference traces Embree rays from the frame's G-buffer over the light's disk (here
// 0.53 degrees): the plate's shadow where the geometry puts it; no shadow map is drawn for it;
// and the ladder measures every map rung against it on the shadow output.
TEST(Shadows, ReferenceAndLadder) {
  auto& r = test::renderer();
  scene::Scene s = plate_scene({0.5f, -1.0f, 0.0f}, true);
  auto gpu = r.upload(s);
  FrameSettings f = shadow_frame("reference");
  f.effects["shadows"].params["rays"] = 32;
  RenderResult res = r.render(*gpu, f);
  EXPECT_TRUE(ran(res, "shadows.reference"));
  EXPECT_FALSE(ran(res, "shadows.map"));
  const auto& vis = res.layer(output_named("shadow"))->data;
  const auto& depth = res.layer(Output::depth)->data;
  auto [inside, outside] = check_plate_shadow(vis, depth);
  EXPECT_GT(inside, 20);
  EXPECT_GT(outside, W * H / 2);
  FrameSettings l = shadow_frame();
  l.effects["shadows"].params["rays"] = 32;
  LadderResult ladder = r.ladder(*gpu, l, "shadows", 1, LadderTruth::model);
  EXPECT_EQ(ladder.output, "shadow");
  ASSERT_EQ(ladder.rungs.size(), kMapRungs.size());  // the reference is not among them
  for (auto& rung : ladder.rungs) {
    EXPECT_TRUE(std::isfinite(rung.error.rmse)) << rung.rung;
    EXPECT_LT(rung.error.rmse, 0.15) << rung.rung;  // only the shadow's edge differs
    EXPECT_GT(rung.median_ms, 0.0) << rung.rung;
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

namespace {
// The analytic visibility beside the plate's edge x = 0.5, the light straight down with a disk of
// half-angle `half_angle` (as test_reference's PlateEdgeMatchesTheAnalyticPenumbra): 1 - the
// part of the disk, seen from (x, 0), that the plate 1 above blocks.
double plate_edge_visibility(float x, float half_angle) {
  const float a = std::tan(half_angle), pi = 3.14159265f;
  auto segment = [&](float e) {  // the disk's fraction beyond a chord at distance e >= 0
    float t = std::min(e / a, 1.0f);
    return (std::acos(t) - t * std::sqrt(1 - t * t)) / pi;
  };
  float e = 0.5f - x;  // > 0: under the plate
  return e >= 0 ? segment(e) : 1.0 - segment(-e);
}

struct EdgeError {
  double mean_abs = 0;
  int samples = 0;
};
// Each rung's visibility on the floor across the plate's edge x = 0.5 (|z| < 0.25), against the
// analytic penumbra; the camera looks from +x and above, so the whole penumbra is in view.
EdgeError edge_error(const RenderResult& res, float half_angle) {
  const auto& vis = res.layer(output_named("shadow"))->data;
  const auto& pos = res.layer(Output::position)->data;
  const auto& depth = res.layer(Output::depth)->data;
  EdgeError e;
  for (size_t i = 0; i < vis.size(); ++i) {
    glm::vec3 p(pos[i * 3], pos[i * 3 + 1], pos[i * 3 + 2]);
    if (!(depth[i] > 0.0f) || std::abs(p.y) > 1e-3f || std::abs(p.z) > 0.25f || std::abs(p.x - 0.5f) > 0.15f) continue;
    e.mean_abs += std::abs(vis[i] - plate_edge_visibility(p.x, half_angle));
    ++e.samples;
  }
  if (e.samples) e.mean_abs /= e.samples;
  return e;
}
}  // namespace

// A plate 1 above the floor and a light straight down 10 degrees across: its penumbra is 0.175
// wide. The soft rungs follow the analytic penumbra closer than the fixed-width ones; the
// reference (64 rays) follows it within its Monte Carlo noise.
TEST(Shadows, SoftRungsFollowTheAnalyticPenumbra) {
  auto& r = test::renderer();
  const float half_angle = 5.0f * 3.14159265f / 180.0f;
  scene::Scene s = occluder_scene(Occluder::plate, {0.0f, -1.0f, 0.0f}, {{"showroom", {{"angularDiameterDeg", 10}}}},
                                  "directional", 1.0f, {1.0f, 1.0f, 0.0f});
  auto gpu = r.upload(s);
  std::map<std::string, double> err;
  for (const std::string& rung : {std::string("reference"), std::string("hard"), std::string("pcf"), std::string("vsm-soft"), std::string("pcss")}) {
    FrameSettings f = shadow_frame(rung);
    f.width = f.height = 256;
    f.outputs = {output_named("shadow"), Output::position, Output::depth};
    f.effects["shadows"].params["rays"] = 64;
    RenderResult res = r.render(*gpu, f);
    EdgeError e = edge_error(res, half_angle);
    ASSERT_GT(e.samples, 200) << rung;
    err[rung] = e.mean_abs;
    std::cout << "  shadows:" << rung << " mean |visibility - analytic| across the 10-degree penumbra: " << e.mean_abs
              << " (" << e.samples << " pixels)\n";
  }
  EXPECT_LT(err["reference"], 0.03);  // 64 rays: a standard deviation of at most 0.0625 per pixel
  for (const char* soft : {"vsm-soft", "pcss"}) {
    EXPECT_LT(err[soft], 0.06) << soft;
    EXPECT_LT(err[soft], 0.6 * err["pcf"]) << soft;
    EXPECT_LT(err[soft], 0.6 * err["hard"]) << soft;
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Light bleeding, VSM's known failure: a plate 0.25 above the floor and a smaller one at 1.5.
// The floor under the lower plate is in full shadow, but where a filter window holds both plates'
// depths the variance is large and Chebyshev's bound lets light through onto the floor below.
// The comparison rungs stay dark; the variance rungs' bleeding is reported (and bounded).
TEST(Shadows, StackedOccludersReportTheBleeding) {
  auto& r = test::renderer();
  scene::Scene s = occluder_scene(Occluder::stacked, {0.3f, -1.0f, 0.0f}, {{"showroom", {{"angularDiameterDeg", 4}}}},
                                  "directional", 1.0f, {1.0f, 0.3f, 0.0f});
  auto gpu = r.upload(s);
  for (const std::string& rung : kMapRungs) {
    double sum = 0, worst = 0;
    int n = 0;
    for_each_floor_pixel(r.render(*gpu, floor_frame(rung, 256)), [&](glm::vec3 p, float v) {
      // The floor in the lower plate's umbra: its shadow spans x in [-0.425, 0.575] and z in
      // [-0.5, 0.5] (light along (0.3, -1, 0), 4 degrees: a penumbra of 0.02 at this height).
      if (std::abs(p.z) > 0.45f || p.x < -0.3f || p.x > 0.5f) return;
      sum += v, worst = std::max<double>(worst, v), ++n;
    });
    ASSERT_GT(n, 400) << rung;
    std::cout << "  shadows:" << rung << " under the stacked plates: mean visibility " << sum / n << ", at most " << worst
              << " (" << n << " pixels; 0 is right)\n";
    if (rung == "hard" || rung == "pcf" || rung == "pcss") {
      EXPECT_LE(worst, 0.02) << rung;
    }
    EXPECT_LT(sum / n, 0.25) << rung;
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Peter-panning: the bias and normal offset must not detach a shadow from its caster. A unit
// cube on the floor, the light along (1, -1, 0) (0.53 degrees): the floor just beside the cube's
// +x face is dark from within 2 map texels of the face.
TEST(Shadows, ABoxShadowTouchesTheBox) {
  auto& r = test::renderer();
  scene::Scene s = occluder_scene(Occluder::box, {1.0f, -1.0f, 0.0f});
  auto gpu = r.upload(s);
  for (const std::string& rung : kMapRungs) {
    FrameSettings f = shadow_frame(rung);
    f.width = f.height = 256;
    f.outputs = {output_named("shadow"), Output::position, Output::depth};
    RenderResult res = r.render(*gpu, f);
    const effects::EffectRun* e = report(res, "shadows");
    ASSERT_TRUE(e && e->added) << rung;
    size_t at = e->why.find("texel ");
    ASSERT_NE(at, std::string::npos) << e->why;
    float texel = std::stof(e->why.substr(at + 6));
    ASSERT_GT(texel, 0.0f);
    int n = 0;
    for_each_floor_pixel(res, [&](glm::vec3 p, float v) {
      // The shadow covers the floor over x in [0.5, 1.5]: check it from 2 texels past the face.
      if (std::abs(p.z) > 0.4f || p.x < 0.5f + 2.0f * texel || p.x > 1.2f) return;
      EXPECT_LE(v, 0.05f) << rung << " at x " << p.x << " (" << (p.x - 0.5f) / texel << " texels from the face)";
      ++n;
    });
    EXPECT_GT(n, 300) << rung;
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// The stage: a unit cube with no floor of its own gets one under it (stage=auto), at the
// bounds' lowest y, that receives the cube's shadow and AO; a scene with its own floor gets
// none; stage=none draws none (the background shows); a camera under the plane sees none.
TEST(Stage, AFloorUnderASceneWithoutOne) {
  auto& r = test::renderer();
  scene::Scene cube = occluder_scene(Occluder::box_alone, {0.5f, -1.0f, 0.0f}, nullptr, "directional", 1.0f, {0.3f, 1.0f, 0.2f});
  scene::Scene plate = plate_scene({0.5f, -1.0f, 0.0f}, true);
  auto gpu = r.upload(cube);
  auto stage_ran = [](const RenderResult& res) { return ran(res, "stage"); };
  FrameSettings f = shadow_frame("pcf");
  f.outputs = {output_named("shadow"), Output::position, Output::depth, output_named("ao"), Output::node_id};
  f.effects["ao"].enabled = true;
  f.effects["ao"].rung = "hbao-2x8-half";  // the contact it darkens most (GTAO's falls off faster)
  f.effects["ao"].params["radius"] = 0.5;  // several pixels at this size
  ASSERT_EQ(f.stage, StageKind::automatic);
  RenderResult res = r.render(*gpu, f);
  ASSERT_TRUE(stage_ran(res));
  const auto& vis = res.layer(output_named("shadow"))->data;
  const auto& pos = res.layer(Output::position)->data;
  const auto& depth = res.layer(Output::depth)->data;
  const auto& ao = res.layer(output_named("ao"))->data;
  const auto& ids = res.layer(Output::node_id)->data;
  int floor = 0, shadowed = 0, lit = 0, contact = 0;
  for (size_t i = 0; i < vis.size(); ++i) {
    glm::vec3 p(pos[i * 3], pos[i * 3 + 1], pos[i * 3 + 2]);
    if (!(depth[i] > 0.0f) || std::abs(p.y) > 1e-3f) continue;
    ++floor;
    EXPECT_LT(ids[i], 0.0f) << "the stage has no node id";
    // The shadow (light along (0.5, -1, 0)) covers x in [0.5, 1.0] beside the cube.
    if (p.x > 0.6f && p.x < 0.9f && std::abs(p.z) < 0.4f) {
      EXPECT_LE(vis[i], 0.05f);
      ++shadowed;
    }
    if (p.x < -0.8f || std::abs(p.z) > 0.9f) {
      EXPECT_GE(vis[i], 0.99f);
      ++lit;
    }
    // AO darkens the floor at the cube's foot and leaves the open floor alone.
    if (p.z > 0.5f && p.z < 0.6f && std::abs(p.x) < 0.3f) {  // the foot of the face towards the camera
      EXPECT_LT(ao[i], 0.9f);
      ++contact;
    }
    if (std::abs(p.x) > 2.0f || std::abs(p.z) > 2.0f) {
      EXPECT_GT(ao[i], 0.95f);
    }
  }
  EXPECT_GT(floor, W * H / 3);
  EXPECT_GT(shadowed, 20);
  EXPECT_GT(lit, 200);
  EXPECT_GT(contact, 3);

  FrameSettings none = f;
  none.stage = StageKind::none;
  RenderResult bare = r.render(*gpu, none);
  EXPECT_FALSE(stage_ran(bare));
  // The stage reaches 4 radii out, but the map covers receivers only where casters are: its
  // texels stay as fine as without it.
  auto texel = [](const RenderResult& x) {
    const effects::EffectRun* e = report(x, "shadows");
    size_t at = e ? e->why.find("texel ") : std::string::npos;
    return at == std::string::npos ? 0.0f : std::stof(e->why.substr(at + 6));
  };
  ASSERT_GT(texel(bare), 0.0f);
  EXPECT_LT(texel(res), 1.3f * texel(bare)) << texel(res) << " with the stage, " << texel(bare) << " without";
  int background = 0;
  for (float d : bare.layer(Output::depth)->data) background += d > 0.0f ? 0 : 1;
  EXPECT_GT(background, W * H / 3);

  auto own = r.upload(plate);
  EXPECT_FALSE(stage_ran(r.render(*own, f))) << "the plate scene has its own floor";
  FrameSettings forced = f;
  forced.stage = StageKind::floor;
  EXPECT_TRUE(stage_ran(r.render(*own, forced)));

  // From under the floor: the stage is not seen, nothing is NaN.
  scene::Scene under = occluder_scene(Occluder::box_alone, {0.5f, -1.0f, 0.0f}, nullptr, "directional", 1.0f, {0.3f, -1.0f, 0.2f});
  auto gpu_under = r.upload(under);
  RenderResult below = r.render(*gpu_under, f);
  const auto& bpos = below.layer(Output::position)->data;
  const auto& bdepth = below.layer(Output::depth)->data;
  for (size_t i = 0; i < bdepth.size(); ++i)
    if (bdepth[i] > 0.0f) {
      EXPECT_GT(std::abs(bpos[i * 3 + 1]), 1e-3f) << "a stage pixel seen from below";
    }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// stage=shadow-catcher: in a PNG the backdrop is transparent, the cube opaque, the floor's
// shadow black at the darkening's opacity and the open floor clear; in a JPEG (no alpha) the
// shadow darkens the backdrop instead.
TEST(Stage, ShadowCatcherKeepsOnlyTheDarkening) {
  auto& r = test::renderer();
  scene::Scene cube = occluder_scene(Occluder::box_alone, {0.5f, -1.0f, 0.0f}, nullptr, "directional", 1.0f, {0.3f, 1.0f, 0.2f});
  auto gpu = r.upload(cube);
  FrameSettings where = shadow_frame("pcf");
  where.stage = StageKind::shadow_catcher;
  where.outputs = {Output::position, Output::depth, Output::node_id};
  RenderResult geo = r.render(*gpu, where);
  const auto& pos = geo.layer(Output::position)->data;
  const auto& depth = geo.layer(Output::depth)->data;
  const auto& ids = geo.layer(Output::node_id)->data;
  FrameSettings png = where;
  png.outputs = {Output::color};
  png.format = ImageFormat::png;
  png.color = ColorEncoding::display;
  RenderResult a = r.render(*gpu, png);
  FrameSettings jpeg = png;
  jpeg.format = ImageFormat::jpeg;
  RenderResult b = r.render(*gpu, jpeg);
  FrameSettings plain = jpeg;
  plain.stage = StageKind::none;
  RenderResult c = r.render(*gpu, plain);
  FrameSettings plain_png = png;
  plain_png.stage = StageKind::none;
  RenderResult d = r.render(*gpu, plain_png);
  for (size_t i = 0; i < size_t(W * H); ++i) ASSERT_EQ(d.rgba8[i * 4 + 3], 255) << "without a catcher every pixel is opaque";
  ASSERT_EQ(a.rgba8.size(), size_t(W * H * 4));
  int shadow = 0, open = 0, cube_px = 0, background = 0;
  for (size_t i = 0; i < depth.size(); ++i) {
    float alpha = a.rgba8[i * 4 + 3] / 255.0f;
    glm::vec3 p(pos[i * 3], pos[i * 3 + 1], pos[i * 3 + 2]);
    if (!(depth[i] > 0.0f)) {
      EXPECT_EQ(alpha, 0.0f);
      EXPECT_EQ(a.rgba8[i * 4], 0);
      ++background;
    } else if (ids[i] >= 0.0f) {
      EXPECT_EQ(alpha, 1.0f);
      ++cube_px;
    } else if (p.x > 0.6f && p.x < 0.9f && std::abs(p.z) < 0.4f) {
      EXPECT_GT(alpha, 0.4f);
      EXPECT_EQ(a.rgba8[i * 4], 0);
      EXPECT_LT(b.rgba8[i * 4], c.rgba8[i * 4]) << "the JPEG's shadow darkens the backdrop";
      EXPECT_EQ(b.rgba8[i * 4 + 3], 255);
      ++shadow;
    } else if (std::abs(p.x) > 1.5f || std::abs(p.z) > 1.5f) {
      EXPECT_LT(alpha, 0.05f);
      EXPECT_NEAR(b.rgba8[i * 4], c.rgba8[i * 4], 3) << "the open floor is the backdrop";
      ++open;
    }
  }
  EXPECT_GT(shadow, 20);
  EXPECT_GT(open, 200);
  EXPECT_GT(cube_px, 200);
  EXPECT_GT(background, 0) << "the view's corners lie beyond the stage's rim";
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// A spot light 3 above the floor shining straight down (cone 0.6 rad): the plate at height 1
// throws its shadow out to |x| = 0.75 (similar triangles), which the camera sees around the
// plate; farther out, inside the cone, the floor is lit. Every map rung and the reference agree;
// explain names the spot light's texel size per unit of distance.
TEST(Shadows, SpotLightShadowsFallWhereTheConeProjectsThem) {
  auto& r = test::renderer();
  scene::Scene s = plate_scene({0.0f, -1.0f, 0.0f}, true, nullptr, "spot");
  auto gpu = r.upload(s);
  std::vector<std::string> rungs = kMapRungs;
  rungs.push_back("reference");
  for (const std::string& rung : rungs) {
    FrameSettings f = shadow_frame(rung);
    f.effects["shadows"].params["rays"] = 16;
    RenderResult res = r.render(*gpu, f);
    const effects::EffectRun* e = report(res, "shadows");
    ASSERT_TRUE(e && e->added) << rung << ": " << (e ? e->why : "");
    if (rung != "reference") {
      EXPECT_NE(e->why.find("(spot)"), std::string::npos) << e->why;
    }
    const auto& vis = res.layer(output_named("shadow"))->data;
    const auto& depth = res.layer(Output::depth)->data;
    int dark = 0, lit = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        if (depth[y * W + x] < 5.5f) continue;  // the plate
        glm::vec2 p = floor_at(x, y);
        float v = vis[y * W + x];
        ASSERT_TRUE(std::isfinite(v)) << rung;
        float edge = std::max(std::abs(p.x), std::abs(p.y));  // the shadow is a square of half side 0.75
        if (edge > 0.55f && edge < 0.68f) {
          EXPECT_LE(v, 0.02f) << rung << " at " << p.x << "," << p.y;
          ++dark;
        } else if (edge > 0.85f && glm::length(p) < 1.6f) {
          EXPECT_GE(v, 0.99f) << rung << " at " << p.x << "," << p.y;
          ++lit;
        }
      }
    EXPECT_GT(dark, 40) << rung;
    EXPECT_GT(lit, 300) << rung;
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

namespace {
float note_texel(const RenderResult& res) {
  const effects::EffectRun* e = report(res, "shadows");
  if (!e) return 0.0f;
  size_t at = e->why.find("texel ");
  return at == std::string::npos ? 0.0f : std::stof(e->why.substr(at + 6));
}
}  // namespace

// A map fitted to the view covers only the receivers in view (and every caster towards the
// light): a camera close over the plate's shadow gets texels several times smaller than the view
// of the whole floor, and the shadow in the same place. The close-up gets that fit by default;
// the wide view keeps the scene's (issue 40), which shadow_cache=0 turns off.
TEST(Shadows, TheMapFitsWhatTheViewSees) {
  auto& r = test::renderer();
  scene::Scene s = plate_scene({0.5f, -1.0f, 0.0f}, true);
  auto gpu = r.upload(s);
  FrameSettings wide = shadow_frame("pcf");
  wide.effects["shadows"].params["cache"] = 0;  // the view's own fit, as every frame had before issue 40
  RenderResult a = r.render(*gpu, wide);
  FrameSettings close = shadow_frame("pcf");
  close.view.camera.reset();
  close.view.eye = {{0.75f, 2.0f, 0.0f}};
  close.view.target = {{0.75f, 0.0f, 0.0f}};
  close.view.up = {{0.0f, 0.0f, -1.0f}};
  close.view.yfov_degrees = 30.0f;
  close.outputs = {output_named("shadow"), Output::position, Output::depth};
  RenderResult b = r.render(*gpu, close);
  float ta = note_texel(a), tb = note_texel(b);
  ASSERT_GT(ta, 0.0f);
  ASSERT_GT(tb, 0.0f);
  std::cout << "  texel: " << ta << " (the whole view), " << tb << " (close)\n";
  EXPECT_LT(ta, 8.0f / 1024.0f) << "the wide view sees 5 of the floor's 8 units";
  EXPECT_LT(tb, 0.4f * ta);
  EXPECT_NE(report(b, "shadows")->why.find("fitted to the view"), std::string::npos) << report(b, "shadows")->why;
  RenderResult c = r.render(*gpu, shadow_frame("pcf"));  // the wide view at the default: the scene's fit
  EXPECT_NE(report(c, "shadows")->why.find("fitted to the scene"), std::string::npos) << report(c, "shadows")->why;
  EXPECT_GT(note_texel(c), ta) << "the scene's fit covers the whole floor, the view's 5 units of it";
  int dark = 0, lit = 0;
  for_each_floor_pixel(b, [&](glm::vec3 p, float v) {
    if (p.x > 0.6f && p.x < 0.9f && std::abs(p.z) < 0.4f) {
      EXPECT_LE(v, 0.02f) << p.x << "," << p.z;
      ++dark;
    } else if (p.x > 1.1f || std::abs(p.z) > 0.6f) {
      EXPECT_GE(v, 0.99f) << p.x << "," << p.z;
      ++lit;
    }
  });
  EXPECT_GT(dark, 100);
  EXPECT_GT(lit, 100);
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Issue 40: a map fitted to the scene is drawn once and kept while the camera moves. A second
// view of the same scene under the same light draws no map (its Server-Timing fact:
// shadows.map;desc="cached") and shows the shadow that the same view gets from a map drawn
// afresh; another light, or shadow_cache=0, draws it again. For a compare rung and a variance
// rung with mips.
TEST(Shadows, AMapFittedToTheSceneIsDrawnOnceAndKept) {
  auto& r = test::renderer();
  scene::Scene s = plate_scene({0.5f, -1.0f, 0.0f}, true);
  for (const std::string rung : {"pcf", "vsm-soft"}) {
    SCOPED_TRACE(rung);
    auto gpu = r.upload(s);
    FrameSettings top = floor_frame(rung), side = floor_frame(rung);
    side.view.camera.reset();
    side.view.eye = {{2.5f, 4.0f, 3.5f}};
    side.view.target = {{0.5f, 0.0f, 0.0f}};
    side.view.yfov_degrees = 60.0f;
    RenderResult a = r.render(*gpu, top);
    EXPECT_TRUE(ran(a, "shadows.map"));
    RenderResult b = r.render(*gpu, side);
    EXPECT_FALSE(ran(b, "shadows.map")) << "the second view draws no map";
    const effects::EffectRun* e = report(b, "shadows");
    ASSERT_NE(e, nullptr);
    EXPECT_NE(std::find(e->facts.begin(), e->facts.end(), std::pair<std::string, std::string>{"map", "cached"}), e->facts.end());
    EXPECT_NE(e->why.find("kept from an earlier frame"), std::string::npos) << e->why;

    auto fresh = r.upload(s);  // the same view, its map drawn for it
    RenderResult c = r.render(*fresh, side);
    EXPECT_TRUE(ran(c, "shadows.map"));
    const auto &kept = b.layer(output_named("shadow"))->data, &drawn = c.layer(output_named("shadow"))->data;
    ASSERT_EQ(kept.size(), drawn.size());
    float worst = 0.0f;
    size_t shadowed = 0;
    for (size_t i = 0; i < kept.size(); ++i) worst = std::max(worst, std::abs(kept[i] - drawn[i])), shadowed += drawn[i] < 0.5f;
    EXPECT_LE(worst, 1e-6f) << "the kept map is the one this view would draw";
    EXPECT_GT(shadowed, 100u) << "the plate's shadow is in view";

    FrameSettings studio = side;  // other lights: their own maps
    studio.lights = LightRig::studio;
    EXPECT_TRUE(ran(r.render(*fresh, studio), "shadows.map"));
    FrameSettings uncached = side;
    uncached.effects["shadows"].params["cache"] = 0;
    EXPECT_TRUE(ran(r.render(*fresh, uncached), "shadows.map"));
    EXPECT_TRUE(ran(r.render(*fresh, uncached), "shadows.map")) << "shadow_cache=0 draws every frame";
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// The clipping under the fit: a box wholly in view comes back whole, one behind the camera not
// at all, one half across the frustum's side plane halved.
TEST(Shadows, VisiblePartOfABox) {
  View v;
  v.view = glm::lookAtRH(glm::vec3(0, 0, 10), glm::vec3(0, 0, 0), glm::vec3(0, 1, 0));
  v.proj = reversed_perspective(2.0f * std::atan(0.5f), 1.0f, 0.1f, 0.0f);  // tan(half fov) = 0.5
  v.znear = 0.1f;
  auto aabb = [](const std::vector<glm::vec3>& pts) {
    glm::vec3 lo(1e30f), hi(-1e30f);
    for (auto& p : pts) lo = glm::min(lo, p), hi = glm::max(hi, p);
    return std::pair{lo, hi};
  };
  auto whole = effects::visible_part({-1, -1, -1}, {1, 1, 1}, v);
  ASSERT_FALSE(whole.empty());
  auto [lo, hi] = aabb(whole);
  EXPECT_NEAR(lo.x, -1, 1e-4);
  EXPECT_NEAR(hi.z, 1, 1e-4);
  EXPECT_TRUE(effects::visible_part({-1, -1, 11}, {1, 1, 12}, v).empty());
  // At z = 0 (10 from the eye) the frustum spans x in [-5, 5]: a box over x in [0, 10] keeps [0, 5].
  auto half = effects::visible_part({0, -0.1f, -0.1f}, {10, 0.1f, 0.1f}, v);
  auto [hlo, hhi] = aabb(half);
  EXPECT_NEAR(hlo.x, 0, 1e-4);
  EXPECT_NEAR(hhi.x, 5.05, 0.06);  // the box's far face, 10.1 from the eye
}

// A long thin scene (a floor 100 by 1, a plate over its middle) under a camera whose depth range
// runs from 1e-3 to infinity: the light's fit keeps the plate's shadow where it belongs; a spot
// light's receivers outside its cone are lit (not black); no NaN anywhere.
TEST(Shadows, ALongThinSceneAndAnInfiniteDepthRange) {
  auto& r = test::renderer();
  test::GltfBuilder b;
  auto quad = [&](float hx, float hz, float y) {
    int p = b.floats({-hx, y, hz, hx, y, hz, hx, y, -hz, -hx, y, -hz}, "VEC3", 3);
    int n = b.floats({0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0}, "VEC3", 3);
    return b.node({{"mesh", b.mesh(p, n, b.indices({0, 1, 2, 0, 2, 3}))}});
  };
  std::vector<int> roots{quad(50.0f, 0.5f, 0.0f), quad(0.25f, 0.25f, 0.5f)};
  b.j["extensionsUsed"] = {"KHR_lights_punctual"};
  b.j["extensions"] = {{"KHR_lights_punctual", {{"lights", {{{"type", "directional"}, {"intensity", 3.0}}}}}}};
  roots.push_back(b.node({{"rotation", facing({0.0f, -1.0f, 0.0f})}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}}));
  b.j["cameras"] = {{{"type", "perspective"}, {"perspective", {{"yfov", 0.8}, {"znear", 1e-3}}}}};
  roots.push_back(b.node({{"camera", 0}, {"rotation", facing({0.0f, -1.0f, -0.3f})}, {"translation", {0.0, 2.0, 0.6}}}));
  b.scene(roots);
  scene::Scene s = scene::import_gltf(b.glb(), scene::Bundle{}, {});
  auto gpu = r.upload(s);
  for (const std::string& rung : kMapRungs) {
    RenderResult res = r.render(*gpu, floor_frame(rung));
    for (float v : res.layer(output_named("shadow"))->data) ASSERT_TRUE(std::isfinite(v)) << rung;
    int under = 0, open = 0;
    for_each_floor_pixel(res, [&](glm::vec3 p, float v) {
      if (std::abs(p.x) < 0.2f && std::abs(p.z) < 0.2f) {
        EXPECT_LE(v, 0.02f) << rung << " at " << p.x << "," << p.z;
        ++under;
      } else if (std::abs(p.x) > 0.35f || std::abs(p.z) > 0.35f) {
        EXPECT_GE(v, 0.99f) << rung << " at " << p.x << "," << p.z;
        ++open;
      }
    });
    EXPECT_GT(under, 5) << rung;
    EXPECT_GT(open, 500) << rung;
  }
  // The spot light of SpotLightShadowsFallWhereTheConeProjectsThem lights a disk of radius
  // 3 tan(0.6) = 2.05 on the floor, its map a square of half side 2.06 there: beyond the map
  // visibility is 1.
  scene::Scene spot = plate_scene({0.0f, -1.0f, 0.0f}, true, nullptr, "spot");
  auto gspot = r.upload(spot);
  RenderResult res = r.render(*gspot, shadow_frame("pcf"));
  const auto& vis = res.layer(output_named("shadow"))->data;
  int outside = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      if (std::max(std::abs(floor_at(x, y).x), std::abs(floor_at(x, y).y)) > 2.1f) {
        EXPECT_EQ(vis[y * W + x], 1.0f);
        ++outside;
      }
  EXPECT_GT(outside, 200);
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Each jittered sample of a frame rotates the shadow taps by another noise seed
// (FrameUniforms.shading.z): accumulated, the per-pixel pattern averages out instead of staying.
// Along z the penumbra of the plate's edge x = 0.5 is uniform, so what changes from one row to
// the next there is the taps' noise.
TEST(Shadows, JitteredSamplesVaryTheTapsNoise) {
  auto& r = test::renderer();
  scene::Scene s = occluder_scene(Occluder::plate, {0.0f, -1.0f, 0.0f}, {{"showroom", {{"angularDiameterDeg", 10}}}},
                                  "directional", 1.0f, {0.0f, 1.0f, 0.0f});
  auto gpu = r.upload(s);
  auto row_noise = [&](const std::string& aa) {
    FrameSettings f = shadow_frame("pcss");
    f.width = f.height = 192;
    f.outputs = {Output::color, Output::position};
    f.effects["aa"].enabled = true;
    f.effects["aa"].rung = aa;
    RenderResult res = r.render(*gpu, f);
    const auto& c = res.layer(Output::color)->data;
    const auto& p = res.layer(Output::position)->data;
    double sum = 0;
    int n = 0;
    for (int y = 0; y + 1 < 192; ++y)
      for (int x = 0; x < 192; ++x) {
        size_t i = size_t(y) * 192 + x, j = i + 192;
        float px = p[i * 3], pz = p[i * 3 + 2];  // the floor's part of the penumbra beside the plate
        if (std::abs(p[i * 3 + 1]) > 1e-3f || px < 0.5f || px > 0.6f || std::abs(pz) > 0.4f) continue;
        sum += std::abs(c[i * 4] - c[j * 4]);
        ++n;
      }
    EXPECT_GT(n, 50) << aa;
    return sum / std::max(n, 1);
  };
  double one = row_noise("none"), sixteen = row_noise("samples-16");
  std::cout << "  mean |row-to-row difference| in the penumbra (pcss): 1 sample " << one << ", 16 samples " << sixteen << "\n";
  EXPECT_GT(one, 0.0);
  // Measured: 0.0462 for one sample, 0.0067 for 16; with the seed held at 0, 16 samples gave
  // 0.0178 (the pixel filter alone), which this bound refuses.
  EXPECT_LT(sixteen, 0.25 * one);
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// The endless studio (issue 39): a matte sphere on the stage, the default studio (its three
// lights cast), seen from 20 cameras (elevations 2 to 80 degrees, four headings). Away from the
// sphere and the floor its shadows can reach (6 units of the centre: the rig's fill light stands
// 23 degrees high), no two neighbouring pixels of the display image differ by more than 4/255:
// the floor fades into the sweep with no edge at its rim, and the sweep's horizon is the floor's.
TEST(Stage, TheFloorMeetsTheSweepWithNoEdge) {
  auto& r = test::renderer();
  scene::Scene s;
  s.materials = {test::lambert(0.7f)};
  test::add_sphere(s, {0, 1, 0}, 1.0f, 0, 64);
  auto gpu = r.upload(s);
  constexpr int w = 128, h = 96;
  int worst_overall = 0;
  for (float elevation : {2.0f, 8.0f, 20.0f, 45.0f, 80.0f})
    for (int heading = 0; heading < 4; ++heading) {
      const float e = glm::radians(elevation), a = glm::radians(90.0f * heading + 30.0f);
      const glm::vec3 eye = glm::vec3(0, 1, 0) + 24.0f * glm::vec3(std::cos(e) * std::sin(a), std::sin(e), std::cos(e) * std::cos(a));
      auto frame = [&](const std::string& extra) {
        char q[256];
        std::snprintf(q, sizeof q, "width=%d&height=%d&eye=%g,%g,%g&target=0,1,0&%s", w, h, eye.x, eye.y, eye.z, extra.c_str());
        return protocol::RenderParams::from_query(protocol::parse_query_string(q), protocol::Limits{}).frame_settings();
      };
      RenderResult png = r.render(*gpu, frame("format=png"));
      RenderResult aov = r.render(*gpu, frame("format=exr&output=position,depth,node_id"));
      ASSERT_EQ(png.rgba8.size(), size_t(w) * h * 4);
      const auto& pos = aov.layer(Output::position)->data;
      const auto& depth = aov.layer(Output::depth)->data;
      const auto& ids = aov.layer(Output::node_id)->data;
      std::vector<uint8_t> masked(size_t(w) * h, 0);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const size_t i = size_t(y) * w + x;
          const bool near_floor = depth[i] > 0.0f && std::hypot(pos[i * 3], pos[i * 3 + 2]) < 6.0f;
          if (!(ids[i] >= 0.0f) && !near_floor) continue;
          for (int dy = -2; dy <= 2; ++dy)  // and two pixels around it (FXAA, the upsampled AO)
            for (int dx = -2; dx <= 2; ++dx)
              if (x + dx >= 0 && y + dy >= 0 && x + dx < w && y + dy < h) masked[size_t(y + dy) * w + x + dx] = 1;
        }
      int worst = 0, compared = 0;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const size_t i = size_t(y) * w + x;
          if (masked[i]) continue;
          for (auto [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}}) {
            if (x + dx >= w || y + dy >= h || masked[size_t(y + dy) * w + x + dx]) continue;
            const size_t j = size_t(y + dy) * w + x + dx;
            for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(int(png.rgba8[i * 4 + c]) - int(png.rgba8[j * 4 + c])));
            ++compared;
          }
        }
      std::printf("elevation %4.0f, heading %3d: %5d neighbour pairs, largest step %d/255\n", elevation, 90 * heading + 30, compared, worst);
      EXPECT_GT(compared, 500) << elevation << " " << heading;
      EXPECT_LE(worst, 4) << "elevation " << elevation << ", heading " << 90 * heading + 30;
      worst_overall = std::max(worst_overall, worst);
    }
  std::printf("largest step over the 20 views: %d/255\n", worst_overall);
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// exposure=auto with the default tone mapper (issue 39): the stage's floor_color comes back as
// picked where nothing shades it (the median of the floor 1 to 1.6 from a sphere of radius 0.5) under
// the studio, under a scene's 3000-lux sun, and under a dim environment alone (env_intensity 0.1,
// no lights): within 0.05 of floor_color in linear display values.
TEST(Stage, AutoExposureShowsTheFloorAsPicked) {
  auto& r = test::renderer();
  scene::Scene s;
  s.materials = {test::lambert(0.7f)};
  test::add_sphere(s, {0, 0.5f, 0}, 0.5f, 0, 48);
  scene::Scene sun = s;
  scene::Light l;
  l.direction = glm::normalize(glm::vec3(0.3f, -1.0f, 0.2f));
  l.intensity = 3000.0f;
  sun.lights = {l};
  auto gpu = r.upload(s);
  auto gpu_sun = r.upload(sun);
  const auto& linear = srgb8_to_linear();  // core/srgb.h
  for (auto [name, g, extra] : {std::tuple{"studio", gpu.get(), ""}, std::tuple{"sun", gpu_sun.get(), ""},
                                std::tuple{"dim environment", gpu.get(), "&lights=none&env_intensity=0.1"}})
    for (float albedo : {0.3f, 0.8f}) {
      char q[256];
      std::snprintf(q, sizeof q, "width=96&height=96&eye=0,6,9&target=0,0,0&floor_color=%g,%g,%g%s", albedo, albedo, albedo, extra);
      auto frame = [&](const std::string& more) {
        return protocol::RenderParams::from_query(protocol::parse_query_string(std::string(q) + more), protocol::Limits{}).frame_settings();
      };
      RenderResult png = r.render(*g, frame(""));
      RenderResult aov = r.render(*g, frame("&format=exr&output=position,depth"));
      const auto& pos = aov.layer(Output::position)->data;
      const auto& depth = aov.layer(Output::depth)->data;
      std::vector<double> open;
      for (size_t i = 0; i < depth.size(); ++i) {
        const double d = std::hypot(pos[i * 3], pos[i * 3 + 2]);
        if (!(depth[i] > 0.0f) || std::abs(pos[i * 3 + 1]) > 1e-3f || d < 1.0 || d > 1.6) continue;
        open.push_back(linear[png.rgba8[i * 4 + 1]]);
      }
      ASSERT_GT(open.size(), 50u) << name;
      // The median: the sphere's shadows cover part of the ring (the stage's fade starts at 1.7).
      std::nth_element(open.begin(), open.begin() + open.size() / 2, open.end());
      const double median = open[open.size() / 2];
      std::printf("%-16s floor_color %.1f: the open floor shows %.3f\n", name, albedo, median);
      EXPECT_NEAR(median, albedo, 0.05) << name << ", floor_color " << albedo;
    }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}
