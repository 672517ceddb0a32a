// AOV outputs checked against their formulas on scenes whose answer is known: a plane at a
// known depth (perspective and orthographic), a tilted plane, a near/far ratio of 1e8, two
// parts with their own ids. Real Vulkan under the validation layer. Also the frame graph's
// culling per output combination and its transient memory aliasing, through Renderer::explain.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <set>

#include "gltf_builder.h"
#include "pass_names.h"
#include "image_encode.h"
#include "options.h"
#include "render_params.h"
#include "renderer.h"
#include "validated_renderer.h"
#include "scene/gltf_import.h"

using namespace showroom;
using protocol::Output;

namespace {
using test::renderer;

const std::vector<Output> kAll = {Output::color,    Output::depth,     Output::position, Output::normal,
                                  Output::albedo,   Output::emission,  Output::roughness, Output::metallic,
                                  Output::diffuse,  Output::specular,  Output::material_id, Output::node_id,
                                  output_named("ao")};

constexpr int kSize = 48;

// A square plane of half-size `half` in z = 0 (facing +Z) under a directional light of E = pi
// along -Z, seen by glTF camera 0 placed at z = `distance` looking down -Z.
test::GltfBuilder plane_scene(float half, float distance, nlohmann::json camera, float tilt_degrees = 0.0f) {
  auto b = test::quad_scene(0.0f, half);
  b.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorFactor", {0.2, 0.4, 0.6, 1}}, {"metallicFactor", 0.25},
                                                 {"roughnessFactor", 0.75}}},
                       {"emissiveFactor", {0.1, 0.2, 0.3}}}};
  b.j["meshes"][0]["primitives"][0]["material"] = 0;
  if (tilt_degrees != 0.0f) {
    float a = tilt_degrees * 3.14159265f / 180.0f;
    b.j["nodes"][0]["rotation"] = {std::sin(a / 2), 0.0, 0.0, std::cos(a / 2)};  // about +X
  }
  b.j["cameras"] = {camera};
  b.j["scenes"][0]["nodes"].push_back(b.node({{"camera", 0}, {"translation", {0, 0, distance}}}));
  b.j["extensions"] = {{"KHR_lights_punctual", {{"lights", {{{"type", "directional"}, {"intensity", 3.14159265}}}}}}};
  b.j["scenes"][0]["nodes"].push_back(b.node({{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}}));
  return b;
}

nlohmann::json perspective(float yfov, float znear, float zfar) {
  nlohmann::json p = {{"yfov", yfov}, {"znear", znear}, {"aspectRatio", 1.0}};
  if (zfar > 0) p["zfar"] = zfar;
  return {{"type", "perspective"}, {"perspective", p}};
}
nlohmann::json orthographic(float mag, float znear, float zfar) {
  return {{"type", "orthographic"}, {"orthographic", {{"xmag", mag}, {"ymag", mag}, {"znear", znear}, {"zfar", zfar}}}};
}

RenderResult render(const test::GltfBuilder& b, std::vector<Output> outputs) {
  auto s = scene::import_gltf(b.glb(), scene::Bundle{}, {});
  auto gpu = renderer().upload(s);
  protocol::RenderParams p;
  p.width = p.height = kSize;
  p.format = protocol::ImageFormat::exr;
  p.outputs = std::move(outputs);
  p.camera = 0;
  return renderer().render(*gpu, p.frame_settings());
}

const float* at(const RenderResult& r, Output o, int x, int y) {
  const OutputLayer* l = r.layer(o);
  EXPECT_TRUE(l) << protocol::to_string(o);
  return &l->data[(size_t(y) * r.width + x) * l->channels.size()];
}

// The world-space point where pixel (x, y)'s centre ray meets the plane through the origin with
// normal n, for a camera at (0, 0, d) looking down -Z. Returns the view depth (distance along the axis).
float ray_plane_depth(int x, int y, float tan_half, float d, glm::vec3 n, glm::vec3& hit) {
  float nx = (2.0f * (x + 0.5f) / kSize - 1.0f) * tan_half;
  float ny = -(2.0f * (y + 0.5f) / kSize - 1.0f) * tan_half;  // row 0 is the top
  glm::vec3 eye(0, 0, d), dir(nx, ny, -1.0f);                 // z-normalized: t is the view depth
  float t = -glm::dot(n, eye) / glm::dot(n, dir);
  hit = eye + t * dir;
  return t;
}
}  // namespace

TEST(Aovs, PlaneAtKnownDepthPerspectiveAndOrthographic) {
  for (bool ortho : {false, true}) {
    float d = 6.0f, yfov = 0.8f, mag = 2.5f;
    auto b = plane_scene(50.0f, d, ortho ? orthographic(mag, 0.05f, 50.0f) : perspective(yfov, 0.05f, 0.0f));
    RenderResult r = render(b, kAll);
    ASSERT_EQ(r.layers.size(), kAll.size());
    float tan_half = std::tan(yfov / 2);
    for (int y = 0; y < kSize; y += 5) {
      for (int x = 0; x < kSize; x += 5) {
        SCOPED_TRACE((ortho ? "ortho " : "persp ") + std::to_string(x) + "," + std::to_string(y));
        EXPECT_NEAR(at(r, Output::depth, x, y)[0], d, d * 2e-5f);
        const float* p = at(r, Output::position, x, y);
        float sx = 2.0f * (x + 0.5f) / kSize - 1.0f, sy = -(2.0f * (y + 0.5f) / kSize - 1.0f);
        float ex = ortho ? sx * mag : sx * tan_half * d, ey = ortho ? sy * mag : sy * tan_half * d;
        EXPECT_NEAR(p[0], ex, 1e-4f * d);
        EXPECT_NEAR(p[1], ey, 1e-4f * d);
        EXPECT_NEAR(p[2], 0.0f, 1e-4f * d);
        const float* n = at(r, Output::normal, x, y);
        EXPECT_NEAR(n[0], 0.0f, 2e-3f);
        EXPECT_NEAR(n[1], 0.0f, 2e-3f);
        EXPECT_NEAR(std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), 1.0f, 1e-5f);
        const float* a = at(r, Output::albedo, x, y);
        // Within 0.1% of the base colour (half floats; sRGB8 storage was off by up to 0.6%).
        EXPECT_NEAR(a[0], 0.2f, 0.2f * 1e-3f);
        EXPECT_NEAR(a[1], 0.4f, 0.4f * 1e-3f);
        EXPECT_NEAR(a[2], 0.6f, 0.6f * 1e-3f);
        const float* e = at(r, Output::emission, x, y);
        EXPECT_NEAR(e[0], 0.1f, 1e-3f);
        EXPECT_NEAR(e[1], 0.2f, 1e-3f);
        EXPECT_NEAR(e[2], 0.3f, 1e-3f);
        EXPECT_NEAR(at(r, Output::metallic, x, y)[0], 0.25f, 0.5f / 255);
        EXPECT_NEAR(at(r, Output::roughness, x, y)[0], 0.75f, 0.5f / 255);
        EXPECT_EQ(at(r, Output::material_id, x, y)[0], 0.0f);
        EXPECT_EQ(at(r, Output::node_id, x, y)[0], 0.0f);
        // Diffuse is light before albedo: E/pi = 1 from the light (N.L = 1) plus a dim ambient.
        float df = at(r, Output::diffuse, x, y)[0];
        EXPECT_GT(df, 0.9f);
        EXPECT_LT(df, 1.25f);
        const float* sp = at(r, Output::specular, x, y);
        EXPECT_GE(sp[0], 0.0f);
        EXPECT_LT(sp[0], df);
        // The combined colour: diffuse * albedo * (1 - metallic) + specular + emission.
        const float* c = at(r, Output::color, x, y);
        EXPECT_NEAR(c[0], df * a[0] * (1 - 0.25f) + sp[0] + e[0], 5e-3f);
      }
    }
  }
  EXPECT_EQ(renderer().context().validation_messages(), 0u);
}

// A plane tilted 50 degrees about X: depth, position and normal follow the ray-plane intersection.
TEST(Aovs, TiltedPlaneFollowsRayPlaneIntersection) {
  float d = 5.0f, yfov = 0.9f, tilt = 50.0f;
  auto b = plane_scene(40.0f, d, perspective(yfov, 0.01f, 0.0f), tilt);
  RenderResult r = render(b, {Output::depth, Output::position, Output::normal});
  float a = tilt * 3.14159265f / 180.0f;
  glm::vec3 n(0.0f, -std::sin(a), std::cos(a));  // +Z rotated about +X
  int checked = 0;
  for (int y = 0; y < kSize; y += 3) {
    for (int x = 0; x < kSize; x += 3) {
      glm::vec3 hit;
      float t = ray_plane_depth(x, y, std::tan(yfov / 2), d, n, hit);
      if (t <= 0 || std::abs(hit.x) > 39 || glm::length(glm::vec2(hit.y, hit.z)) > 39) continue;
      SCOPED_TRACE(std::to_string(x) + "," + std::to_string(y));
      EXPECT_NEAR(at(r, Output::depth, x, y)[0], t, t * 1e-4f);
      const float* p = at(r, Output::position, x, y);
      EXPECT_NEAR(p[0], hit.x, 1e-3f * t);
      EXPECT_NEAR(p[1], hit.y, 1e-3f * t);
      EXPECT_NEAR(p[2], hit.z, 1e-3f * t);
      const float* nn = at(r, Output::normal, x, y);
      EXPECT_NEAR(nn[0], n.x, 2e-3f);
      EXPECT_NEAR(nn[1], n.y, 2e-3f);
      EXPECT_NEAR(nn[2], n.z, 2e-3f);
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
  EXPECT_EQ(renderer().context().validation_messages(), 0u);
}

// near = 1e-3, far = 1e5: reversed-Z float depth keeps the view depth to 1e-5 relative across
// the range, at 2e-3 and at 5e4 alike.
TEST(Aovs, NearFarRatioOf1e8KeepsDepthPrecision) {
  for (float d : {2e-3f, 1.0f, 5e4f}) {
    SCOPED_TRACE("plane at " + std::to_string(d));
    auto b = plane_scene(d * 10, d, perspective(0.8f, 1e-3f, 1e5f));
    RenderResult r = render(b, {Output::depth, Output::position});
    for (int y = 0; y < kSize; y += 7)
      for (int x = 0; x < kSize; x += 7) {
        EXPECT_NEAR(at(r, Output::depth, x, y)[0], d, d * 1e-5f);
        EXPECT_NEAR(at(r, Output::position, x, y)[2], 0.0f, d * 1e-4f);
      }
  }
}

// Two parts with their own node and material: the ids tell them apart; the background is -1
// everywhere and 0 in depth, position and normal; every float is finite.
TEST(Aovs, IdsSeparatePartsAndBackgroundIsMarked) {
  test::GltfBuilder b;
  int p = b.floats({-1, -1, 0, 0, -1, 0, 0, 1, 0, -1, 1, 0}, "VEC3", 3);
  int q = b.floats({0.1f, -1, 0, 1, -1, 0, 1, 1, 0, 0.1f, 1, 0}, "VEC3", 3);
  int i = b.indices({0, 1, 2, 0, 2, 3});
  b.j["materials"] = {{{"name", "left"}}, {{"name", "right"}}};
  b.mesh(p, -1, i, 0);
  b.mesh(q, -1, i, 1);
  int empty = b.node({{"name", "empty"}});
  int left = b.node({{"mesh", 0}});
  int right = b.node({{"mesh", 1}});
  b.scene({empty, left, right});
  b.j["cameras"] = {perspective(0.6f, 0.1f, 0.0f)};
  b.j["scenes"][0]["nodes"].push_back(b.node({{"camera", 0}, {"translation", {0, 0, 5}}}));
  RenderResult r = render(b, kAll);
  int h = kSize / 2;
  EXPECT_EQ(at(r, Output::node_id, kSize / 2 - 6, h)[0], float(left));
  EXPECT_EQ(at(r, Output::material_id, kSize / 2 - 6, h)[0], 0.0f);
  EXPECT_EQ(at(r, Output::node_id, kSize / 2 + 6, h)[0], float(right));
  EXPECT_EQ(at(r, Output::material_id, kSize / 2 + 6, h)[0], 1.0f);
  EXPECT_EQ(at(r, Output::node_id, 0, 0)[0], -1.0f);
  EXPECT_EQ(at(r, Output::material_id, 0, 0)[0], -1.0f);
  EXPECT_EQ(at(r, Output::depth, 0, 0)[0], 0.0f);
  EXPECT_EQ(at(r, Output::normal, 0, 0)[2], 0.0f);
  for (auto& l : r.layers)
    for (float v : l.data) ASSERT_TRUE(std::isfinite(v)) << protocol::to_string(l.output);
  EXPECT_EQ(renderer().context().validation_messages(), 0u);
}

// Every output in one multi-layer EXR with the conventional channel names.
TEST(Aovs, MultiLayerExrHasConventionalChannels) {
  auto b = plane_scene(10.0f, 4.0f, perspective(0.8f, 0.1f, 0.0f));
  RenderResult r = render(b, {Output::color, Output::depth, Output::normal, Output::position, Output::albedo, Output::node_id});
  auto exr = encode_image(r);
  ASSERT_GT(exr.size(), 4u);
  EXPECT_EQ(exr[0], 0x76);  // OpenEXR magic 76 2f 31 01
  EXPECT_EQ(exr[1], 0x2f);
  std::string bytes(exr.begin(), exr.end());
  for (const char* c : {"R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z", "P.X", "P.Y", "P.Z", "albedo.R", "albedo.G",
                        "albedo.B", "node_id.X"})
    EXPECT_NE(bytes.find(std::string(c) + '\0'), std::string::npos) << c;  // the header's chlist
}

namespace {
std::vector<std::string> runs(const nlohmann::json& j) {
  std::vector<std::string> out;
  for (auto& p : j["passes"])
    if (p["runs"]) out.push_back(p["name"]);
  return out;
}
nlohmann::json explain(const scene::Scene& s, std::vector<Output> outputs, protocol::ImageFormat f) {
  auto gpu = renderer().upload(s);
  protocol::RenderParams p;
  p.width = p.height = 32;
  p.format = f;
  p.outputs = std::move(outputs);
  p.stage = StageKind::none;  // the passes of the scene alone (the stage: test_render's Stage tests)
  return renderer().explain(*gpu, p.frame_settings());
}
using Names = std::vector<std::string>;
}  // namespace

// What runs for each output, with and without a BLEND material in the scene.
TEST(Aovs, GraphCullsPerOutputCombination) {
  auto opaque = scene::import_gltf(test::quad_scene().glb(), scene::Bundle{}, {});
  auto glass_builder = test::quad_scene();
  glass_builder.j["materials"] = {{{"alphaMode", "BLEND"}}};
  glass_builder.j["meshes"][0]["primitives"][0]["material"] = 0;
  auto glass = scene::import_gltf(glass_builder.glb(), scene::Bundle{}, {});
  using F = protocol::ImageFormat;
  struct Case {
    std::vector<Output> outputs;
    F format;
    Names opaque, blend;
  };
  std::vector<Case> cases = {
      // Opaque: the lighting and combine write the display image themselves (no tonemap pass).
      {{Output::color}, F::png, test::cat({{"gbuffer", "ao.linearize", "ao.gtao", "ao.blur", "bounce.probes"}, test::studio_shadow_passes(), test::probe_capture_passes(), {"lighting", "combine", "aa.fxaa"}}), {"gbuffer", "lighting", "combine", "forward_blend", "tonemap", "aa.fxaa"}},
      {{Output::color}, F::exr, test::cat({{"gbuffer", "ao.linearize", "ao.gtao", "ao.blur", "bounce.probes"}, test::studio_shadow_passes(), test::probe_capture_passes(), {"lighting", "combine"}}), {"gbuffer", "lighting", "combine", "forward_blend"}},
      {{Output::depth}, F::exr, {"gbuffer", "aov.depth"}, {"gbuffer", "aov.depth"}},
      {{Output::position}, F::exr, {"gbuffer", "aov.position"}, {"gbuffer", "aov.position"}},
      {{Output::normal}, F::exr, {"gbuffer", "aov.normal"}, {"gbuffer", "aov.normal"}},
      {{Output::albedo, Output::emission, Output::roughness, Output::metallic}, F::exr, {"gbuffer"}, {"gbuffer"}},
      {{Output::diffuse}, F::exr, test::cat({{"gbuffer", "ao.linearize", "ao.gtao", "ao.blur", "bounce.probes"}, test::studio_shadow_passes(), test::probe_capture_passes(), {"lighting"}}), {"gbuffer", "lighting"}},
      {{Output::specular}, F::exr, test::cat({{"gbuffer", "ao.linearize", "ao.gtao", "ao.blur", "bounce.probes"}, test::studio_shadow_passes(), test::probe_capture_passes(), {"lighting"}}), {"gbuffer", "lighting"}},
      {{Output::node_id}, F::exr, {"gbuffer", "ids"}, {"gbuffer", "ids"}},
      // Nothing opaque, nothing to occlude: the AO effect is not called for and ao is all 1.
      {{output_named("ao")}, F::exr, {"gbuffer", "ao.linearize", "ao.gtao", "ao.blur", "ao.upsample"}, {"ao.unoccluded"}},
      {{Output::material_id, Output::depth}, F::exr, {"gbuffer", "ids", "aov.depth"}, {"gbuffer", "ids", "aov.depth"}},
      {kAll, F::exr, test::cat({{"gbuffer", "ao.linearize", "ao.gtao", "ao.blur", "ao.upsample", "bounce.probes"}, test::studio_shadow_passes(), test::probe_capture_passes(), {"lighting", "combine", "ids", "aov.depth", "aov.position", "aov.normal"}}),
       {"gbuffer", "lighting", "combine", "forward_blend", "ids", "aov.depth", "aov.position", "aov.normal", "ao.unoccluded"}},
  };
  for (auto& c : cases) {
    std::string label;
    for (Output o : c.outputs) label += std::string(protocol::to_string(o)) + " ";
    EXPECT_EQ(runs(explain(opaque, c.outputs, c.format)), c.opaque) << label;
    EXPECT_EQ(runs(explain(glass, c.outputs, c.format)), c.blend) << label << "(blend)";
  }
  // A culled pass says why.
  auto j = explain(opaque, {Output::depth}, F::exr);
  for (auto& p : j["passes"])
    if (!p["runs"]) EXPECT_NE(p["why"].get<std::string>().find("culled"), std::string::npos);
}

// Transient images share memory when their lifetimes allow; no two images alive at once overlap.
TEST(Aovs, TransientImagesAliasWithoutConflicts) {
  auto s = scene::import_gltf(test::quad_scene().glb(), scene::Bundle{}, {});
  for (auto outputs : {std::vector<Output>{Output::color}, kAll}) {
    auto j = explain(s, outputs, outputs.size() == 1 ? protocol::ImageFormat::png : protocol::ImageFormat::exr);
    uint64_t heap = j["memory"]["heap_bytes"], unaliased = j["memory"]["unaliased_bytes"];
    // Colour alone: G-buffer targets die after combine and hdr/colour reuse them. All outputs:
    // every image but AO's intermediates (dead after its upsampling) is an output, alive to the readback.
    EXPECT_LT(heap, unaliased);
    struct Span {
      uint64_t lo, hi;
      int first, last;
    };
    std::vector<Span> spans;
    for (auto& img : j["images"])
      if (img.contains("memory"))
        spans.push_back({img["memory"]["offset"], uint64_t(img["memory"]["offset"]) + uint64_t(img["memory"]["bytes"]),
                         img["lifetime"][0], img["lifetime"][1]});
    for (size_t a = 0; a < spans.size(); ++a)
      for (size_t b = a + 1; b < spans.size(); ++b) {
        bool time = spans[a].first <= spans[b].last && spans[b].first <= spans[a].last;
        bool mem = spans[a].lo < spans[b].hi && spans[b].lo < spans[a].hi;
        EXPECT_FALSE(time && mem) << a << " and " << b;
        EXPECT_LE(spans[a].hi, heap);
      }
  }
  // Rendering with an aliased heap still gives the right picture (another request shape first,
  // so the pool switches heaps).
  auto gpu = renderer().upload(s);
  protocol::RenderParams p;
  p.width = p.height = 32;
  p.format = protocol::ImageFormat::exr;
  p.outputs = kAll;
  renderer().render(*gpu, p.frame_settings());
  p.outputs = {Output::albedo};
  auto r = renderer().render(*gpu, p.frame_settings());
  EXPECT_NEAR(r.layers.at(0).data[(16 * 32 + 16) * 3], 1.0f, 4e-3f);  // default material: white
  EXPECT_EQ(renderer().context().validation_messages(), 0u);
}

TEST(Aovs, NoNonFiniteValues) { EXPECT_EQ(test::renderer().nonfinite_values(), 0u); }

// EXR colour is the HDR target's half float, written as 32-bit float channels: past 65504 it
// stops there (finite), as the format's documentation says (the README called it 32-bit float
// without saying the colour's precision). An emitter of 1e6 shows 65504, not 1e6 and not Inf.
TEST(Aovs, ExrColourStopsAtTheHalfFloatLimitAsDocumented) {
  auto b = plane_scene(1.0f, 3.0f, perspective(0.8f, 0.1f, 100.0f));
  b.j["materials"][0]["emissiveFactor"] = {1.0, 1.0, 1.0};
  b.j["materials"][0]["extensions"] = {{"KHR_materials_emissive_strength", {{"emissiveStrength", 1e6}}}};
  b.j["extensionsUsed"] = {"KHR_materials_emissive_strength"};
  RenderResult r = render(b, {Output::color});
  const float* c = at(r, Output::color, kSize / 2, kSize / 2);
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(std::isfinite(c[k]));
    EXPECT_EQ(c[k], 65504.0f);
  }
  auto help = protocol::find_option("format")->help;
  EXPECT_NE(help.find("65504"), std::string::npos) << help;
  EXPECT_EQ(renderer().nonfinite_values(), 0u);
}
