// The glow effect (renderer/effects/glow.cpp, shaders/glow.vert): a sprite adds the light its
// profile integrates to, drawn over geometry that does not cover its core; it fades by the share
// of the core that geometry occludes (the reference against the analytic half, the tap rungs
// near it); the scene calls for it (a SHOWROOM_glow node, a point or spot light with a radius
// facing the eye) or no pass runs; huge, sub-pixel and eye-enclosing sprites stay finite; bad
// SHOWROOM_glow input is refused. Real Vulkan under the validation layer.
#include <gtest/gtest.h>

#include <cmath>

#include "core/errors.h"
#include "gltf_builder.h"
#include "render_params.h"
#include "renderer.h"
#include "scene/gltf_import.h"
#include "validated_renderer.h"

using namespace showroom;
using nlohmann::json;

namespace {
constexpr double kPi = 3.14159265358979;

// A black plate facing +Z over [x0, x1] x [y0, y1] at depth z (the scene must draw something).
void plate(test::GltfBuilder& b, float x0, float x1, float y0, float y1, float z) {
  int p = b.floats({x0, y0, z, x1, y0, z, x1, y1, z, x0, y1, z}, "VEC3", 3);
  int n = b.floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  int i = b.indices({0, 1, 2, 0, 2, 3});
  if (!b.j.contains("materials"))
    b.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorFactor", {0, 0, 0, 1}}, {"metallicFactor", 0.0}}}}};
  int m = b.mesh(p, n, i, 0);
  b.node({{"mesh", m}});
}

// A scene of `nodes` (glows and lights) with a plate: by default a tiny one far out of view.
scene::Scene scene_of(std::vector<json> nodes, json lights = json::array(), bool occluder = false, float edge = 0.0f,
                      float z = 1.0f) {
  test::GltfBuilder b;
  if (occluder) plate(b, -5.0f, edge, -5.0f, 5.0f, z);
  else plate(b, 50.0f, 50.01f, 0.0f, 0.01f, 0.0f);
  for (auto& n : nodes) b.node(n);
  std::vector<int> roots;
  for (size_t i = 0; i < b.j["nodes"].size(); ++i) roots.push_back(int(i));
  b.scene(roots);
  b.j["extensionsUsed"] = {"SHOWROOM_glow"};
  if (!lights.empty()) {
    b.j["extensions"]["KHR_lights_punctual"]["lights"] = lights;
    b.j["extensionsUsed"].push_back("KHR_lights_punctual");
  }
  return scene::import_gltf(b.glb(), scene::Bundle{}, {});
}

json glow_node(json glow, std::vector<double> at = {0, 0, 0}) {
  return {{"translation", at}, {"extensions", {{"SHOWROOM_glow", glow}}}};
}

FrameSettings frame(const std::string& extra, const char* format = "exr") {
  std::string q = std::string("width=64&height=64&eye=0,0,3&target=0,0,0&yfov=40&stage=none&env=none&exposure=1&format=") +
                  format + "&background=color&background_color=0,0,0" + (extra.empty() ? "" : "&" + extra);
  if (extra.find("quality=") == std::string::npos) q += "&quality=off";
  return protocol::RenderParams::from_query(protocol::parse_query_string(q), protocol::Limits{}).frame_settings();
}

// The red channel's sum over the frame, and one pixel's.
double red_sum(const RenderResult& r) {
  const OutputLayer* l = r.layer(protocol::Output::color);
  EXPECT_TRUE(l);
  if (!l) return 0;
  size_t nc = l->channels.size();
  double s = 0;
  for (size_t i = 0; i < l->data.size() / nc; ++i) s += l->data[i * nc];
  return s;
}
double red_at(const RenderResult& r, int x, int y) {
  const OutputLayer* l = r.layer(protocol::Output::color);
  return l ? l->data[(size_t(y) * 64 + size_t(x)) * l->channels.size()] : 0.0;
}

bool ran(const RenderResult& r, const std::string& pass) {
  for (auto& p : r.passes)
    if (p.name == pass) return true;
  return false;
}

// The light a sprite of world radius `size` at distance `dist` adds, by its profile (glow.frag):
// L pi R^2 / 4 with R in pixels (64 high, yfov 40 degrees).
double analytic(double radiance, double size, double dist) {
  double r_px = size / dist / std::tan(20.0 * kPi / 180.0) * 32.0;
  return radiance * kPi * r_px * r_px / 4.0;
}

// The light `rung` adds to the frame: the frame with it less the frame without.
double added(Renderer& r, const GpuScene& gpu, const std::string& rung, const std::string& extra = "") {
  RenderResult on = r.render(gpu, frame("effects=glow:" + rung + (extra.empty() ? "" : "&" + extra)));
  EXPECT_TRUE(ran(on, "glow.sprites")) << rung;
  return red_sum(on) - red_sum(r.render(gpu, frame(extra)));
}
}  // namespace

// Unoccluded, the sprite adds what its profile integrates to, though a plate nearer the eye
// covers a third of its disc: geometry does not cut it (the article's point).
TEST(Glow, AddsItsProfilesLightOverGeometryThatMissesItsCore) {
  auto& r = test::renderer();
  scene::Scene s = scene_of({glow_node({{"color", {1, 0.5, 0.25}}, {"intensity", 4.0}, {"size", 0.5}, {"radius", 0.05}})},
                            json::array(), true, -0.1f, 1.5f);
  auto gpu = r.upload(s);
  double expected = analytic(4.0, 0.5, 3.0);
  for (const char* rung : {"taps-1", "on", "reference"}) EXPECT_NEAR(added(r, *gpu, rung) / expected, 1.0, 0.03) << rung;
  // Over the plate (its edge projects 5.9 pixels left of the centre), the glow is there.
  RenderResult on = r.render(*gpu, frame("effects=glow:on")), off = r.render(*gpu, frame(""));
  EXPECT_GT(red_at(on, 23, 32) - red_at(off, 23, 32), 0.5);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// A plate whose edge passes through the light's centre hides half its core: the reference (every
// texel of the core) finds exactly half, so the sprite adds half the analytic light; the tap
// rungs come near it, the more taps the nearer; a plate over all of it hides the glow.
TEST(Glow, FadesByTheShareOfItsCoreThatIsOccluded) {
  auto& r = test::renderer();
  json g = {{"intensity", 4.0}, {"size", 0.5}, {"radius", 0.25}};
  scene::Scene half = scene_of({glow_node(g)}, json::array(), true, 0.0f, 1.0f);
  auto gpu = r.upload(half);
  double expected = analytic(4.0, 0.5, 3.0);
  double reference = added(r, *gpu, "reference") / expected;
  EXPECT_NEAR(reference, 0.5, 0.02);
  double on = added(r, *gpu, "on") / expected, many = added(r, *gpu, "taps-64") / expected;
  EXPECT_NEAR(added(r, *gpu, "taps-4") / expected, 0.5, 0.3);
  EXPECT_NEAR(on, 0.5, 0.2);
  EXPECT_NEAR(many, 0.5, 0.1);
  scene::Scene hidden = scene_of({glow_node(g)}, json::array(), true, 5.0f, 1.0f);
  auto hidden_gpu = r.upload(hidden);
  EXPECT_LT(std::abs(added(r, *hidden_gpu, "reference")) / expected, 0.01);
  EXPECT_LT(std::abs(added(r, *hidden_gpu, "on")) / expected, 0.01);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// What calls for it: a glow in view, a point light with a radius (an emitting sphere of radiance
// I / (pi r^2), its glow four radii wide), a spot light facing the eye. Not: a glow behind the
// eye, a spot light facing away, effects=glow:off. A preset turns it on for a scene that has one.
TEST(Glow, RunsOnlyWhereTheSceneCallsForIt) {
  auto& r = test::renderer();
  json g = {{"intensity", 2.0}, {"size", 0.3}};
  scene::Scene behind = scene_of({glow_node(g, {0, 0, 5})});
  auto behind_gpu = r.upload(behind);
  RenderResult b = r.render(*behind_gpu, frame("effects=glow:on"));
  EXPECT_FALSE(ran(b, "glow.sprites"));
  bool said = false;
  for (auto& e : b.effects)
    if (e.name == "glow") said = e.why.find("no glow in view") != std::string::npos;
  EXPECT_TRUE(said);

  scene::Scene in_view = scene_of({glow_node(g)});
  auto in_view_gpu = r.upload(in_view);
  EXPECT_TRUE(ran(r.render(*in_view_gpu, frame("quality=balanced")), "glow.sprites"));
  EXPECT_FALSE(ran(r.render(*in_view_gpu, frame("quality=balanced&effects=glow:off")), "glow.sprites"));
  EXPECT_FALSE(ran(r.render(*in_view_gpu, frame("")), "glow.sprites"));  // quality=off

  json point = {{"type", "point"}, {"intensity", 10.0}, {"extras", {{"showroom", {{"radius", 0.1}}}}}};
  // Lights are not in the scene's bounds: a plate behind them places the camera's near plane.
  scene::Scene lamp = scene_of({{{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}}}, json::array({point}), true, 5.0f, -1.0f);
  auto lamp_gpu = r.upload(lamp);
  EXPECT_NEAR(added(r, *lamp_gpu, "reference") / analytic(10.0 / (kPi * 0.01), 0.4, 3.0), 1.0, 0.03);

  json spot = {{"type", "spot"}, {"intensity", 10.0}, {"spot", {{"outerConeAngle", 0.5}}}, {"extras", {{"showroom", {{"radius", 0.1}}}}}};
  scene::Scene away = scene_of({{{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}}}, json::array({spot}), true, 5.0f, -1.0f);
  auto away_gpu = r.upload(away);
  EXPECT_FALSE(ran(r.render(*away_gpu, frame("effects=glow:on")), "glow.sprites"));  // it shines along -Z
  scene::Scene facing = scene_of({{{"rotation", {0, 1, 0, 0}}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}}},
                                 json::array({spot}), true, 5.0f, -1.0f);
  auto facing_gpu = r.upload(facing);
  EXPECT_TRUE(ran(r.render(*facing_gpu, frame("effects=glow:on")), "glow.sprites"));
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Two glows of intensity 1e9 (past half floats) over each other, one under a pixel, one around
// the eye, one of size 1e9 whose core lies far off the image, seen in HDR and on the display,
// with bloom after them: every value finite (the renderer's count), no crash. (On lavapipe the
// blend saturates at 65504, so the clamp pass has nothing to put back here.)
TEST(Glow, HugeTinyAndEnclosingSpritesStayFinite) {
  auto& r = test::renderer();
  // Two glows of 1e9 at one place: their sum passes half float's largest value in the blend.
  scene::Scene s = scene_of({glow_node({{"intensity", 1e9}, {"size", 0.5}}), glow_node({{"intensity", 1e9}, {"size", 0.4}}), glow_node({{"intensity", 3.0}, {"size", 1e-5}}, {0.5, 0, 0}),
                             glow_node({{"intensity", 1.0}, {"size", 2.0}, {"radius", 1.0}}, {0, 0, 2.5}),
                             // A core far off the image inside a sprite that covers it: the reference
                             // visits only the image's texels (its loop was once unbounded here).
                             glow_node({{"intensity", 1.0}, {"size", 1e9}, {"radius", 1e8}}, {1e4, 0, 0})});
  auto gpu = r.upload(s);
  uint64_t before = r.nonfinite_values();
  for (const char* rung : {"taps-1", "reference"}) {
    RenderResult hdr = r.render(*gpu, frame(std::string("effects=glow:") + rung + ",bloom:on"));
    EXPECT_TRUE(ran(hdr, "glow.clamp"));
    double sum = red_sum(hdr);
    EXPECT_TRUE(std::isfinite(sum));
    EXPECT_GT(sum, 1e5);
    RenderResult png = r.render(*gpu, frame(std::string("effects=glow:") + rung, "png"));
    EXPECT_EQ(png.rgba8.size(), 64u * 64u * 4u);
  }
  EXPECT_EQ(r.nonfinite_values(), before);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// SHOWROOM_glow is ours and strict: unknown keys and out-of-range values are refused (a 422).
TEST(Glow, BadGlowInputIsRefused) {
  for (json bad : {json{{"size", 0.0}}, json{{"size", 0.1}, {"radius", 0.2}}, json{{"color", {2, 0, 0}}},
                   json{{"intensity", -1.0}}, json{{"brightness", 1.0}}, json{{"size", "big"}}})
    EXPECT_THROW(scene_of({glow_node(bad)}), RenderError) << bad.dump();
  EXPECT_NO_THROW(scene_of({glow_node({{"color", {1, 1, 1}}, {"intensity", 5.0}, {"size", 0.2}, {"radius", 0.2}})}));
}
