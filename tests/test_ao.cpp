// The ao effect (renderer/effects/ao.cpp): which rungs run and when, what the ao output holds,
// and the hard cases: a grazing floor does not occlude itself, no value is NaN or Inf.
#include <functional>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "gltf_builder.h"
#include "scene_shapes.h"
#include "renderer.h"
#include "scene/default_scene.h"
#include "scene/gltf_import.h"
#include "validated_renderer.h"

using namespace showroom;

namespace {
FrameSettings ao_frame(uint32_t w, uint32_t h, const std::string& rung = "") {
  FrameSettings f;
  f.width = w;
  f.height = h;
  f.outputs = {output_named("ao")};
  f.color = ColorEncoding::linear_hdr;
  f.format = ImageFormat::exr;
  if (!rung.empty()) f.effects["ao"].rung = rung;
  return f;
}
std::vector<std::string> names(const RenderResult& r) {
  std::vector<std::string> n;
  for (auto& p : r.passes) n.push_back(p.name);
  return n;
}
bool has(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }
const std::vector<float>& ao_of(const RenderResult& r) { return r.layer(output_named("ao"))->data; }

// A square linear EXR frame of the diffuse light (before albedo) with positions and normals, lit
// by the scene's lights alone (no environment): what the bounce tests measure.
FrameSettings diffuse_frame(uint32_t size) {
  FrameSettings f;
  f.width = f.height = size;
  f.outputs = {Output::diffuse, Output::position, Output::normal};
  f.color = ColorEncoding::linear_hdr;
  f.format = ImageFormat::exr;
  f.environment.id = "none";
  f.lights = LightRig::scene;
  return f;
}

// The mean diffuse light (before albedo, green) over the pixels `keep` picks (given each pixel's
// position and normal; the frame must have both outputs), each finite, and how many.
std::pair<double, size_t> mean_diffuse(const RenderResult& res, const std::function<bool(glm::vec3 p, glm::vec3 n)>& keep) {
  const auto& diffuse = res.layer(Output::diffuse)->data;
  const auto& pos = res.layer(Output::position)->data;
  const auto& nrm = res.layer(Output::normal)->data;
  size_t nc = res.layer(Output::diffuse)->channels.size(), n = 0;
  double sum = 0;
  for (size_t i = 0; i < size_t(res.width) * res.height; ++i) {
    if (!keep({pos[i * 3], pos[i * 3 + 1], pos[i * 3 + 2]}, {nrm[i * 3], nrm[i * 3 + 1], nrm[i * 3 + 2]})) continue;
    EXPECT_TRUE(std::isfinite(diffuse[i * nc + 1]));
    sum += diffuse[i * nc + 1], ++n;
  }
  return {n ? sum / double(n) : 0.0, n};
}

// Every value finite and in [0, 1]; answers the smallest.
float check_visibility(const std::vector<float>& ao) {
  float lo = 1.0f;
  for (float v : ao) {
    EXPECT_TRUE(std::isfinite(v));
    EXPECT_GE(v, 0.0f);
    EXPECT_LE(v, 1.0f);
    if (std::isfinite(v)) lo = std::min(lo, v);
  }
  return lo;
}

GpuScene& default_gpu() {
  static scene::Scene s = scene::default_scene();
  static std::unique_ptr<GpuScene> gpu = test::renderer().upload(s);
  return *gpu;
}
}  // namespace

// Every rung: visibility in [0, 1], finite, 1 on the background, darker where the spheres meet
// the floor than on open floor.
TEST(Ao, EveryRungDarkensContactsAndLeavesTheBackgroundUnoccluded) {
  auto& r = test::renderer();
  for (std::string rung : {"ssao", "hbao-2x4-half", "hbao-2x8-half", "gtao-2x4-half", "gtao-2x8-half", "hbao-4x8-half", "hbao-4", "hbao-8"}) {
    SCOPED_TRACE(rung);
    RenderResult res = r.render(default_gpu(), ao_frame(128, 96, rung));
    ASSERT_NE(res.layer(output_named("ao")), nullptr);
    const auto& ao = ao_of(res);
    ASSERT_EQ(ao.size(), 128u * 96u);
    float lo = check_visibility(ao);
    EXPECT_EQ(ao[0], 1.0f);          // the top-left corner is background
    EXPECT_LT(lo, 0.9f);             // something is occluded: the contacts
    double mean = 0;
    for (float v : ao) mean += v;
    EXPECT_GT(mean / ao.size(), 0.95);  // most of the frame is open
    auto n = names(res);
    EXPECT_TRUE(has(n, rung == "ssao" ? "ao.ssao" : rung.rfind("gtao", 0) == 0 ? "ao.gtao" : "ao.hbao")) << n.size();
    EXPECT_TRUE(has(n, "ao.blur"));
    EXPECT_EQ(has(n, "ao.upsample"), rung.find("-half") != std::string::npos);
    ASSERT_EQ(res.effects.at(0).name, "ao");
    EXPECT_EQ(res.effects.at(0).rung, rung);
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// A plane seen at 85 degrees from its normal: its own samples lie in its tangent plane and must
// not occlude it (visibility >= 0.98 wherever it is drawn), at every rung.
TEST(Ao, GrazingFloorDoesNotOccludeItself) {
  auto& r = test::renderer();
  scene::Scene s = scene::import_gltf(test::quad_scene(0.0f, 50.0f).glb(), scene::Bundle{}, {});
  auto gpu = r.upload(s);
  float elevation = 5.0f * 3.14159265f / 180.0f;
  for (std::string rung : {"ssao", "hbao-2x4-half", "hbao-2x8-half", "hbao-4x8-half", "hbao-4", "hbao-8"}) {
    SCOPED_TRACE(rung);
    FrameSettings f = ao_frame(96, 96, rung);
    f.outputs = {output_named("ao"), Output::depth};
    f.view.eye = std::array<float, 3>{0.0f, -20.0f * std::cos(elevation), 20.0f * std::sin(elevation)};
    f.view.target = std::array<float, 3>{0.0f, 0.0f, 0.0f};
    f.view.up = std::array<float, 3>{0.0f, 0.0f, 1.0f};
    RenderResult res = r.render(*gpu, f);
    const auto& ao = ao_of(res);
    const auto& depth = res.layer(Output::depth)->data;
    size_t drawn = 0;
    float lo = 1.0f;
    for (size_t i = 0; i < ao.size(); ++i)
      if (depth[i] > 0.0f) ++drawn, lo = std::min(lo, ao[i]);
    EXPECT_GT(drawn, ao.size() / 4);  // the plane fills the lower part of the frame
    EXPECT_GE(lo, 0.98f);
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
}

// Off (by name, or with quality=off): no AO pass runs and the ao output is all 1; strength 0
// leaves the lighting as it is without AO.
TEST(Ao, OffMeansNoPassAndAnUnoccludedOutput) {
  auto& r = test::renderer();
  FrameSettings off = ao_frame(64, 48);
  off.effects["ao"].enabled = false;
  FrameSettings quality_off = ao_frame(64, 48);
  quality_off.quality = Quality::off;
  for (auto* f : {&off, &quality_off}) {
    RenderResult res = r.render(default_gpu(), *f);
    auto n = names(res);
    EXPECT_FALSE(has(n, "ao.linearize") || has(n, "ao.hbao") || has(n, "ao.ssao") || has(n, "ao.blur"));
    EXPECT_TRUE(has(n, "ao.unoccluded"));
    for (float v : ao_of(res)) ASSERT_EQ(v, 1.0f);
    EXPECT_FALSE(res.effects.at(0).added);
    EXPECT_NE(res.effects.at(0).why.find("off"), std::string::npos) << res.effects.at(0).why;
  }
  // Diffuse light: with AO darker somewhere, never brighter; with strength 0 the same as without.
  auto diffuse = [&](FrameSettings f) {
    f.outputs = {Output::diffuse};
    return r.render(default_gpu(), f).layers.at(0).data;
  };
  FrameSettings base = ao_frame(64, 48);
  auto without = diffuse(off), with = diffuse(base);
  base.effects["ao"].params["strength"] = 0.0;
  auto zero = diffuse(base);
  ASSERT_EQ(without.size(), with.size());
  bool darker = false;
  for (size_t i = 0; i < with.size(); ++i) {
    EXPECT_LE(with[i], without[i] + 1e-3f);
    darker |= with[i] < without[i] - 1e-3f;
    EXPECT_NEAR(zero[i], without[i], 1e-3f);
  }
  EXPECT_TRUE(darker);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// At half resolution the lighting upsamples the AO itself (shaders/include/ao_upsample.glsl) and
// the upsampling pass runs only for the ao output: the visibility the lighting applied must be the
// one that output shows. Diffuse light is direct + ambient * visibility; a full-resolution rung
// gives each pixel's ambient, from which the half rung's diffuse is predicted.
TEST(Ao, LightingAppliesTheVisibilityTheOutputShows) {
  auto& r = test::renderer();
  auto frame = [&](const char* rung) {
    FrameSettings f = ao_frame(96, 72, rung);
    f.outputs = {Output::diffuse, output_named("ao")};
    RenderResult res = r.render(default_gpu(), f);
    EXPECT_EQ(res.effects.at(0).rung, rung);
    return std::pair{res.layer(Output::diffuse)->data, res.layer(output_named("ao"))->data};
  };
  FrameSettings off = ao_frame(96, 72);
  off.outputs = {Output::diffuse};
  off.effects["ao"].enabled = false;
  auto open = r.render(default_gpu(), off).layers.at(0).data;
  auto [full, full_ao] = frame("hbao-4");
  auto [half, half_ao] = frame("hbao-2x8-half");
  size_t channels = open.size() / full_ao.size(), checked = 0;
  ASSERT_GE(channels, 3u);
  for (size_t i = 0; i < full_ao.size(); ++i) {
    if (full_ao[i] > 0.95f) continue;  // too little occlusion to tell the ambient part
    for (size_t c = 0; c < 3; ++c) {
      size_t k = i * channels + c;
      float ambient = (open[k] - full[k]) / (1.0f - full_ao[i]);
      float predicted = open[k] - ambient * (1.0f - half_ao[i]);
      EXPECT_NEAR(half[k], predicted, 2e-3f + 0.02f * open[k]) << "pixel " << i << " channel " << c;
      ++checked;
    }
  }
  EXPECT_GT(checked, 30u) << *std::min_element(full_ao.begin(), full_ao.end());
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Nothing opaque (one BLEND quad): AO is not called for, whatever the request says.
TEST(Ao, NotCalledForWithoutOpaqueGeometry) {
  auto& r = test::renderer();
  auto b = test::quad_scene();
  b.j["materials"] = {{{"alphaMode", "BLEND"}}};
  b.j["meshes"][0]["primitives"][0]["material"] = 0;
  scene::Scene s = scene::import_gltf(b.glb(), scene::Bundle{}, {});
  auto gpu = r.upload(s);
  FrameSettings f = ao_frame(32, 32, "hbao-8");
  f.outputs = {Output::color};
  RenderResult res = r.render(*gpu, f);
  EXPECT_FALSE(res.effects.at(0).added);
  EXPECT_NE(res.effects.at(0).why.find("nothing in this frame calls for it"), std::string::npos);
  EXPECT_FALSE(has(names(res), "ao.hbao"));
}

// ao:reference: Embree rays from the frame's own G-buffer (read back first), uploaded as the ao
// image. Close to the screen-space rungs where both see the geometry; culled with its outputs.
TEST(Ao, ReferenceRungTracesTheFramesOwnGBuffer) {
  auto& r = test::renderer();
  FrameSettings f = ao_frame(64, 48, "reference");
  f.effects["ao"].params["rays"] = 64;
  RenderResult ref = r.render(default_gpu(), f);
  auto n = names(ref);
  EXPECT_TRUE(has(n, "ao.reference"));
  EXPECT_FALSE(has(n, "ao.hbao"));
  const auto& ao = ao_of(ref);
  float lo = check_visibility(ao);
  EXPECT_EQ(ao[0], 1.0f);  // background
  EXPECT_LT(lo, 0.8f);     // the ray-traced contacts are dark
  RenderResult hbao = r.render(default_gpu(), ao_frame(64, 48, "hbao-8"));
  double diff = 0;
  for (size_t i = 0; i < ao.size(); ++i) diff += std::abs(ao[i] - ao_of(hbao)[i]);
  EXPECT_LT(diff / ao.size(), 0.07);  // mostly open floor and background in both (the spheres framed close: 0.056)
  // Depth alone needs no AO: the reference pass is culled.
  FrameSettings depth = f;
  depth.outputs = {Output::depth};
  EXPECT_FALSE(has(names(r.render(default_gpu(), depth)), "ao.reference"));
  // And it lights the colour frame.
  FrameSettings color = f;
  color.outputs = {Output::color};
  color.color = ColorEncoding::display;
  color.format = ImageFormat::png;
  EXPECT_TRUE(has(names(r.render(default_gpu(), color)), "ao.reference"));
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

namespace {
scene::Scene scaled_default(float k) {
  scene::Scene s = scene::default_scene();
  for (auto& v : s.vertices) v.position *= k;
  for (auto& d : s.draws) d.bounds_min *= k, d.bounds_max *= k;
  s.bounds.min *= k;
  s.bounds.max *= k;
  for (auto& l : s.lights) l.position *= k;
  return s;
}
}  // namespace

// Tiny and huge scenes: the default radius follows the scene's size, so the same scene 1e-3 and
// 1e4 times as large gets the same occlusion (within the dither's noise), and nothing is NaN.
TEST(Ao, TinyAndHugeScenesLookTheSame) {
  auto& r = test::renderer();
  std::vector<float> base;
  for (float k : {1.0f, 1e-3f, 1e4f}) {
    SCOPED_TRACE(k);
    scene::Scene s = scaled_default(k);
    auto gpu = r.upload(s);
    RenderResult res = r.render(*gpu, ao_frame(96, 72, "hbao-8"));
    const auto& ao = ao_of(res);
    float lo = 1.0f;
    for (float v : ao) {
      ASSERT_TRUE(std::isfinite(v));
      lo = std::min(lo, v);
    }
    EXPECT_LT(lo, 0.9f);
    if (base.empty()) {
      base = ao;
      continue;
    }
    double diff = 0;
    for (size_t i = 0; i < ao.size(); ++i) diff += std::abs(ao[i] - base[i]);
    EXPECT_LT(diff / ao.size(), 0.01);
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
}

// Depth discontinuities: a card 5 units in front of a wall, with a radius of 1, occludes nothing
// on the wall. Wall texels farther from the card's silhouette than the blur reaches (2 texels at
// the AO's resolution, plus one frame texel for the upsampling) keep visibility >= 0.98: no halo.
TEST(Ao, NoHaloAroundSilhouettesBeyondTheBlur) {
  auto& r = test::renderer();
  auto b = test::quad_scene(0.0f, 10.0f);  // the wall, facing the camera
  int p = b.floats({-1, -1, 5, 1, -1, 5, 1, 1, 5, -1, 1, 5}, "VEC3", 3);
  int n = b.floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  int i = b.indices({0, 1, 2, 0, 2, 3});
  b.mesh(p, n, i);
  b.j["scenes"][0]["nodes"].push_back(b.node({{"mesh", 1}}));
  b.j["cameras"] = {{{"type", "perspective"}, {"perspective", {{"yfov", 0.8}, {"znear", 0.1}}}}};
  b.j["scenes"][0]["nodes"].push_back(b.node({{"camera", 0}, {"translation", {0.3, 0.2, 12.0}}}));
  scene::Scene s = scene::import_gltf(b.glb(), scene::Bundle{}, {});
  auto gpu = r.upload(s);
  constexpr int W = 96, H = 96;
  for (std::string rung : {"ssao", "hbao-2x4-half", "hbao-2x8-half", "hbao-4x8-half", "hbao-4", "hbao-8"}) {
    SCOPED_TRACE(rung);
    FrameSettings f = ao_frame(W, H, rung);
    f.view.camera = 0;
    f.outputs = {output_named("ao"), Output::depth};
    f.effects["ao"].params["radius"] = 1.0;
    RenderResult res = r.render(*gpu, f);  // named: the layers refer into it
    const auto& ao = res.layer(output_named("ao"))->data;
    const auto& depth = res.layer(Output::depth)->data;
    int reach = rung.find("-half") != std::string::npos ? 2 * 2 + 1 : 2;
    std::vector<int> card;
    for (int k = 0; k < W * H; ++k)
      if (depth[k] < 9.5f) card.push_back(k);
    ASSERT_GT(card.size(), 200u);  // the card is in view
    int wall_checked = 0;
    float worst = 1.0f;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        if (depth[y * W + x] < 9.5f) continue;
        int nearest = 1 << 30;  // Chebyshev distance to the card, in frame texels
        for (int k : card) nearest = std::min(nearest, std::max(std::abs(k % W - x), std::abs(k / W - y)));
        if (nearest <= reach) continue;
        worst = std::min(worst, ao[y * W + x]);
        ++wall_checked;
      }
    EXPECT_GT(wall_checked, W * H / 2);
    EXPECT_GE(worst, 0.98f);
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// A glTF camera with znear 1e-3 and no far plane over a flat floor: no self-occlusion; and a
// mesh with zero-area triangles and zero normals: finite, in range.
TEST(Ao, ExtremeNearPlaneAndDegenerateGeometryStayFinite) {
  auto& r = test::renderer();
  auto b = test::quad_scene(0.0f, 10.0f);
  b.j["cameras"] = {{{"type", "perspective"}, {"perspective", {{"yfov", 0.8}, {"znear", 1e-3}}}}};
  b.j["nodes"].push_back({{"camera", 0}, {"translation", {0.0, 0.0, 2.0}}});
  b.j["scenes"][0]["nodes"].push_back(int(b.j["nodes"].size()) - 1);
  scene::Scene s = scene::import_gltf(b.glb(), scene::Bundle{}, {});
  auto gpu = r.upload(s);
  for (std::string rung : {"ssao", "hbao-2x8-half", "hbao-8"}) {
    FrameSettings f = ao_frame(64, 64, rung);
    f.view.camera = 0;
    RenderResult res = r.render(*gpu, f);  // named: ao_of() refers into it
    for (float v : ao_of(res)) {
      ASSERT_TRUE(std::isfinite(v));
      EXPECT_GE(v, 0.98f) << rung;
    }
  }
  test::GltfBuilder d;
  // Two triangles, one of zero area; the normals are all zero (the importer repairs them).
  int p = d.floats({-1, 0, -1, 1, 0, -1, 0, 1, 1, 0.5f, 0.5f, 0, 0.5f, 0.5f, 0, 0.5f, 0.5f, 0}, "VEC3", 3);
  int n = d.floats(std::vector<float>(18, 0.0f), "VEC3", 3);
  int i = d.indices({0, 1, 2, 3, 4, 5});
  d.j["materials"] = {{{"doubleSided", true}}};
  d.mesh(p, n, i, 0);
  d.scene({d.node({{"mesh", 0}})});
  scene::Scene ds = scene::import_gltf(d.glb(), scene::Bundle{}, {});
  auto dgpu = r.upload(ds);
  for (std::string rung : {"ssao", "hbao-2x8-half", "hbao-8", "reference"}) {
    FrameSettings f = ao_frame(48, 48, rung);
    f.effects["ao"].params["rays"] = 16;
    f.outputs = {output_named("ao"), Output::depth};
    RenderResult res = r.render(*dgpu, f);
    size_t drawn = 0;
    for (float z : res.layer(Output::depth)->data) drawn += z > 0.0f;
    EXPECT_GT(drawn, 0u) << rung;  // the triangle is on screen (thin, seen from the framing camera)
    for (float v : ao_of(res)) {
      ASSERT_TRUE(std::isfinite(v)) << rung;
      ASSERT_GE(v, 0.0f) << rung;
      ASSERT_LE(v, 1.0f) << rung;
    }
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// budget_ms: per effect the costliest rung whose measured cost fits; nothing fits: off; a rung
// the request names stays. Every choice says why.
TEST(Ao, BudgetPicksByMeasuredCost) {
  auto& r = test::renderer();
  FrameSettings f = ao_frame(64, 48);
  f.budget_ms = 1e6;
  RenderResult big = r.render(default_gpu(), f);
  ASSERT_TRUE(big.effects.at(0).added);
  EXPECT_EQ(big.effects.at(0).rung, "hbao-8");  // everything fits: the best GPU rung, not the reference's CPU rays
  EXPECT_NE(big.effects.at(0).why.find("budget_ms=1e+06 picks"), std::string::npos) << big.effects.at(0).why;
  f.budget_ms = 0.001;
  RenderResult none = r.render(default_gpu(), f);
  EXPECT_FALSE(none.effects.at(0).added);
  EXPECT_NE(none.effects.at(0).why.find("no rung fits"), std::string::npos) << none.effects.at(0).why;
  for (float v : ao_of(none)) ASSERT_EQ(v, 1.0f);
  // Just under what the big budget's pick was estimated at: that rung no longer fits, so a cheaper
  // one is picked (GPU times on lavapipe vary: what is picked is only checked to be cheaper).
  std::string why = big.effects.at(0).why;
  double picked_ms = std::stod(why.substr(why.find("about ") + 6));
  f.budget_ms = picked_ms * 0.5;
  RenderResult half = r.render(default_gpu(), f);
  if (half.effects.at(0).added) {
    std::string w = half.effects.at(0).why;
    EXPECT_LE(std::stod(w.substr(w.find("about ") + 6)), picked_ms * 0.5 + 1e-9) << w;
  } else {
    EXPECT_NE(half.effects.at(0).why.find("no rung fits"), std::string::npos);
  }
  // Named by the request: kept, whatever the budget.
  FrameSettings named = ao_frame(64, 48, "ssao");
  named.budget_ms = 0.001;
  EXPECT_EQ(r.render(default_gpu(), named).effects.at(0).rung, "ssao");
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// The hard case of issue 38: a unit sphere resting on a plane under a uniform sky. The plane's
// visibility at distance d from the contact is 1 - 1/(d^2 + 1)^1.5 (the sphere's cosine-weighted
// form factor), which no depth buffer holds from above. The best real-time rung, traced-16-half
// with the reach it picks from the scene, is within 0.05 of it in every band of d that the camera
// sees, at three elevations, straight down among them. GTAO's bands are printed beside it, for
// the record: a depth buffer cannot hold the sphere's underside.
TEST(Ao, TracedRungSeesTheSphereOverThePlaneFromAnyElevation) {
  auto& r = test::renderer();
  scene::Scene s;
  s.materials = {test::lambert(0.5f)};
  test::add_floor(s, 0.0f, 1000.0f, 0);
  test::add_sphere(s, {0, 1, 0}, 1.0f, 0, 96);
  auto gpu = r.upload(s);
  for (std::string rung : {"traced-16-half", "gtao-2x8-half", "hbao-2x8-half"})
  for (float elevation : {20.0f, 50.0f, 90.0f}) {
    SCOPED_TRACE(rung + ", elevation " + std::to_string(elevation));
    float e = glm::radians(elevation);
    FrameSettings f = ao_frame(160, 160, rung);
    f.outputs = {output_named("ao"), Output::position, Output::depth};
    f.view.eye = std::array<float, 3>{0.0f, 1.0f + 7.0f * std::sin(e), 7.0f * std::cos(e)};
    f.view.target = std::array<float, 3>{0.0f, 0.0f, 0.0f};
    f.view.up = std::array<float, 3>{0.0f, elevation > 80.0f ? 0.0f : 1.0f, elevation > 80.0f ? -1.0f : 0.0f};
    f.view.yfov_degrees = 60.0f;
    RenderResult res = r.render(*gpu, f);
    const auto& ao = ao_of(res);
    const auto& pos = res.layer(Output::position)->data;
    const auto& depth = res.layer(Output::depth)->data;
    check_visibility(ao);
    // Floor pixels by distance from the contact, in bands 0.25 wide from 0.5 to 3.
    std::vector<double> sum(10, 0.0), expected(10, 0.0);
    std::vector<int> count(10, 0);
    for (size_t i = 0; i < ao.size(); ++i) {
      if (!(depth[i] > 0.0f) || std::abs(pos[i * 3 + 1]) > 1e-3f) continue;  // the floor only
      double d = std::hypot(pos[i * 3], pos[i * 3 + 2]);
      int band = int((d - 0.5) / 0.25);
      if (d < 0.5 || band >= 10) continue;
      sum[band] += ao[i], expected[band] += 1.0 - 1.0 / std::pow(d * d + 1.0, 1.5), ++count[band];
    }
    int bands = 0;
    double worst = 0;
    for (int b = 0; b < 10; ++b) {
      if (count[b] < 20) continue;  // hidden by the sphere from straight above
      ++bands;
      worst = std::max(worst, std::abs(sum[b] - expected[b]) / count[b]);
      if (rung == "traced-16-half")
        EXPECT_NEAR(sum[b] / count[b], expected[b] / count[b], 0.05) << "d in [" << 0.5 + 0.25 * b << ", " << 0.75 + 0.25 * b << ")";
    }
    std::printf("%s at %.0f degrees: %d bands, the worst off the analytic visibility by %.3f\n", rung.c_str(), elevation, bands, worst);
    EXPECT_GE(bands, 6);
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// The bounce effect's traced rung (renderer/effects/bounce.cpp) against the analytic answer: a
// wall standing on a wide floor of albedo 0.8 lit by a 2 lux sun from straight above, no
// environment. The sun grazes the wall, so all its light is the floor's bounce: the floor fills
// half of its hemisphere, so its diffuse light (before albedo) is 0.5 x 0.8 x 2 / pi. The fit
// rung and `off` give it none (no ambient light to raise), the traced rung within 10%.
TEST(Bounce, TracedBounceGivesAWallTheLitFloorsLight) {
  auto& r = test::renderer();
  scene::Scene s;
  s.materials = {test::lambert(0.8f), test::lambert(0.5f)};
  test::add_floor(s, 0.0f, 50.0f, 0);
  // The wall: x in [-2, 2], y in [0, 3] on z = 0, facing +z.
  test::add_quad(s, {glm::vec3(-2, 0, 0), glm::vec3(2, 0, 0), glm::vec3(2, 3, 0), glm::vec3(-2, 3, 0)}, {0, 0, 1}, 1);
  scene::Light sun;
  sun.type = scene::LightType::directional;
  sun.direction = {0.0f, -1.0f, 0.0f};
  sun.intensity = 2.0f;
  s.lights = {sun};
  auto gpu = r.upload(s);
  const double expected = 0.5 * 0.8 * 2.0 / M_PI;
  for (std::string rung : {"traced-4-half", "traced-16-half", "probe-grid", "multi-bounce-fit", "off"}) {
    SCOPED_TRACE(rung);
    FrameSettings f = diffuse_frame(128);
    if (rung == "off")
      f.effects["bounce"].enabled = false;
    else
      f.effects["bounce"].rung = rung;
    // The grid's light is occluded by the AO, which here sees the floor whose light it is (half the
    // wall's hemisphere): without AO it is the bounce alone.
    if (rung == "probe-grid")
      f.effects["ao"].enabled = false;
    else
      f.effects["ao"].rung = "traced-16-half";
    f.view.eye = std::array<float, 3>{0.0f, 1.5f, 6.0f};
    f.view.target = std::array<float, 3>{0.0f, 1.5f, 0.0f};
    f.view.yfov_degrees = 50.0f;
    auto [mean, n] = mean_diffuse(r.render(*gpu, f), [](glm::vec3 p, glm::vec3 nrm) {
      return nrm.z >= 0.99f && p.y >= 0.5f && p.y <= 2.5f && std::abs(p.x) <= 1.5f;  // the wall's middle
    });
    ASSERT_GT(n, 1000u);
    std::printf("bounce:%s: the wall's diffuse light %.4f, analytic %.4f\n", rung.c_str(), mean, expected);
    if (rung.rfind("traced", 0) == 0)
      EXPECT_NEAR(mean, expected, 0.10 * expected);
    else if (rung == "probe-grid")  // probes an 11th of the floor apart: the wall's light from the nearest
      EXPECT_NEAR(mean, expected, 0.15 * expected);
    else
      EXPECT_LT(mean, 0.01 * expected);
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// The probe grid's visibility (DDGI's Chebyshev test, shaders/bounce_probes.comp): two closed
// rooms side by side, the left one lit by a point light, the right one dark, no environment. The
// right room's bounce light is all leak: with visibility, under 2% of the bounce light the probes give
// the lit room; without (the test's switch), the probes in the lit room light the dark one's wall
// (12.5% of it when this was written, against 0.7% with the test).
TEST(Bounce, ProbeGridLeaksNoLightThroughAWall) {
  auto& r = test::renderer();
  scene::Scene s;
  s.materials = {test::lambert(0.8f)};
  // A room's six faces, facing in: x in [x0, x1], y in [0, 3], z in [-2, 2].
  auto room = [&](float x0, float x1) {
    test::add_quad(s, {glm::vec3(x0, 0, -2), glm::vec3(x1, 0, -2), glm::vec3(x1, 0, 2), glm::vec3(x0, 0, 2)}, {0, 1, 0}, 0);
    test::add_quad(s, {glm::vec3(x0, 3, -2), glm::vec3(x1, 3, -2), glm::vec3(x1, 3, 2), glm::vec3(x0, 3, 2)}, {0, -1, 0}, 0);
    test::add_quad(s, {glm::vec3(x0, 0, -2), glm::vec3(x1, 0, -2), glm::vec3(x1, 3, -2), glm::vec3(x0, 3, -2)}, {0, 0, 1}, 0);
    test::add_quad(s, {glm::vec3(x0, 0, 2), glm::vec3(x1, 0, 2), glm::vec3(x1, 3, 2), glm::vec3(x0, 3, 2)}, {0, 0, -1}, 0);
    test::add_quad(s, {glm::vec3(x0, 0, -2), glm::vec3(x0, 3, -2), glm::vec3(x0, 3, 2), glm::vec3(x0, 0, 2)}, {1, 0, 0}, 0);
    test::add_quad(s, {glm::vec3(x1, 0, -2), glm::vec3(x1, 3, -2), glm::vec3(x1, 3, 2), glm::vec3(x1, 0, 2)}, {-1, 0, 0}, 0);
  };
  // The wall between them off the grid's planes of probes (a probe inside it is not used, and one
  // on either side of it is what could leak).
  room(-4.0f, 0.25f);
  room(0.35f, 4.0f);
  scene::Light lamp;
  lamp.type = scene::LightType::point;
  lamp.position = {-2.0f, 1.5f, 0.0f};
  lamp.intensity = 20.0f;
  s.lights = {lamp};
  auto gpu = r.upload(s);
  // The mean diffuse light (before albedo) of what a camera at x = eye_x sees, looking at the wall.
  auto seen = [&](float eye_x, const std::string& rung, double visibility) {
    FrameSettings f = diffuse_frame(96);
    f.stage = StageKind::none;
    f.quality = Quality::off;
    if (rung.empty())
      f.effects["bounce"].enabled = false;
    else
      f.effects["bounce"].rung = rung, f.effects["bounce"].params["visibility"] = visibility;
    f.view.eye = std::array<float, 3>{eye_x, 1.5f, 0.0f};
    f.view.target = std::array<float, 3>{0.0f, 1.5f, 0.0f};
    f.view.yfov_degrees = 70.0f;
    auto [mean, n] = mean_diffuse(r.render(*gpu, f), [&](glm::vec3 p, glm::vec3) { return (p.x > 0.3f) == (eye_x > 0.0f); });
    EXPECT_GT(n, size_t(f.width) * f.height / 2);  // only its own room
    return mean;
  };
  // The bounce's share: the frame with the probes less the frame without (the point light is not
  // shadowed without the shadows effect, so it lights the dark room's walls directly).
  const double lit_bounce = seen(-3.6f, "probe-grid", 1) - seen(-3.6f, "", 1), dark = seen(3.6f, "", 1);
  const double leak = seen(3.6f, "probe-grid", 1) - dark, unguarded = seen(3.6f, "probe-grid", 0) - dark;
  std::printf("probe grid: the lit room's bounce light %.4f; the dark room's %.5f with visibility, %.5f without\n", lit_bounce,
              leak, unguarded);
  EXPECT_GT(lit_bounce, 0.01);
  EXPECT_LT(leak, 0.02 * lit_bounce);
  EXPECT_GT(unguarded, 0.05 * lit_bounce);  // the test sees a leak where there is one
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}
