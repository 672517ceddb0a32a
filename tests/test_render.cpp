// Real Vulkan (lavapipe here) under the validation layer: renders checked with metrics and
// analytic expectations, never byte-exact goldens.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "camera.h"
#include "gltf_builder.h"
#include "pass_names.h"
#include "image_encode.h"
#include "problem.h"
#include "render_params.h"
#include "renderer.h"
#include "graph_pool.h"
#include "validated_renderer.h"
#include "vk/pipeline.h"
#include "scene/default_scene.h"
#include "scene/gltf_import.h"
#include "traced_pick.h"
#include <nlohmann/json.hpp>

using namespace showroom;

namespace {
using test::renderer;

struct Stats {
  double mean = 0, stddev = 0;
  bool all_finite = true;
};
Stats stats_rgba8(const RenderResult& r) {
  Stats s;
  double sum = 0, sum2 = 0;
  size_t n = size_t(r.width) * r.height;
  for (size_t i = 0; i < n; ++i) {
    double l = (r.rgba8[i * 4] + r.rgba8[i * 4 + 1] + r.rgba8[i * 4 + 2]) / (3.0 * 255.0);
    sum += l;
    sum2 += l * l;
  }
  s.mean = sum / n;
  s.stddev = std::sqrt(std::max(0.0, sum2 / n - s.mean * s.mean));
  return s;
}

protocol::RenderParams params(int w, int h, protocol::ImageFormat f = protocol::ImageFormat::png) {
  protocol::RenderParams p;
  p.width = w;
  p.height = h;
  p.format = f;
  return p;
}

std::vector<std::string> names(const RenderResult& r) {
  std::vector<std::string> n;
  for (auto& p : r.passes) n.push_back(p.name);
  return n;
}
}  // namespace

TEST(Render, DefaultSceneShowsTheShading) {
  scene::Scene s = scene::default_scene();
  auto gpu = renderer().upload(s);
  auto r = renderer().render(*gpu, params(160, 120).frame_settings());
  ASSERT_EQ(r.rgba8.size(), 160u * 120u * 4u);
  Stats st = stats_rgba8(r);
  EXPECT_GT(st.mean, 0.1);   // not black
  EXPECT_LT(st.mean, 0.9);   // not blown out
  EXPECT_GT(st.stddev, 0.05);  // not flat: lit, shaded spheres over a backdrop
  // It stands on the stage (issue 39), and the display image is anti-aliased (FXAA at balanced).
  EXPECT_EQ(names(r), test::cat({{"gbuffer", "stage", "ao.linearize", "ao.gtao", "ao.blur", "bounce.probes"}, test::studio_shadow_passes(), test::probe_capture_passes(),
                                  {"lighting", "combine", "forward_blend", "tonemap", "aa.fxaa"}}));
  for (auto& p : r.passes) EXPECT_GE(p.gpu_ms, 0.0);
  auto png = encode_image(r);
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png[1], 'P');
  EXPECT_EQ(renderer().context().validation_messages(), 0u);
}

TEST(Render, ExrIsFiniteLinearHdrAndSkipsTonemapping) {
  scene::Scene s = scene::default_scene();
  auto gpu = renderer().upload(s);
  auto r = renderer().render(*gpu, params(96, 64, protocol::ImageFormat::exr).frame_settings());
  ASSERT_EQ(r.layers.at(0).data.size(), 96u * 64u * 4u);
  float max = 0;
  for (float v : r.layers.at(0).data) {
    ASSERT_TRUE(std::isfinite(v));
    max = std::max(max, v);
  }
  EXPECT_GT(max, 1.0f);  // the glow sphere is brighter than display white
  for (auto& n : names(r)) EXPECT_NE(n, "tonemap");
  auto exr = encode_image(r);
  EXPECT_EQ(exr[0], 0x76);  // OpenEXR magic
  EXPECT_EQ(renderer().context().validation_messages(), 0u);
}

TEST(Render, OpaqueSceneHasNoBlendPass) {
  auto b = test::quad_scene();
  auto s = scene::import_gltf(b.glb(), scene::Bundle{}, {});
  auto gpu = renderer().upload(s);
  auto r = renderer().render(*gpu, params(64, 64).frame_settings());
  // A quad has no floor of its own: stage=auto puts one under it. With nothing blended and no
  // post effect, the lighting and combine tone-map the display image themselves; FXAA follows.
  EXPECT_EQ(names(r), test::cat({{"gbuffer", "stage", "ao.linearize", "ao.gtao", "ao.blur", "bounce.probes"}, test::studio_shadow_passes(), test::probe_capture_passes(),
                                  {"lighting", "combine", "aa.fxaa"}}));
}

// A plane facing the camera under one directional light along the view axis: Lambert says the
// HDR value is albedo * E / pi * (1 - F) + specular; with roughness 1 the specular lobe is broad
// and small, so the centre must be close to the diffuse term and uniform across the plane.
TEST(Render, LambertPlaneMatchesTheFormula) {
  auto b = test::quad_scene(0.0f, 10.0f);
  b.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorFactor", {0.5, 0.5, 0.5, 1}}, {"metallicFactor", 0}, {"roughnessFactor", 1}}}}};
  b.j["meshes"][0]["primitives"][0]["material"] = 0;
  b.j["extensions"] = {{"KHR_lights_punctual", {{"lights", {{{"type", "directional"}, {"intensity", 3.14159265}}}}}}};
  int l = b.node({{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});  // default points along -Z
  b.j["scenes"][0]["nodes"].push_back(l);
  auto s = scene::import_gltf(b.glb(), scene::Bundle{}, {});
  auto gpu = renderer().upload(s);
  auto p = params(64, 64, protocol::ImageFormat::exr);
  p.eye = std::array<float, 3>{0, 0, 5};
  p.target = std::array<float, 3>{0, 0, 0};
  auto r = renderer().render(*gpu, p.frame_settings());
  auto px = [&](int x, int y) { return r.layers.at(0).data[(size_t(y) * 64 + x) * 4]; };
  // E/pi = 1; diffuse = albedo * (1 - F0) with F0 = 0.04, plus a dim ambient (scene has lights).
  float c = px(32, 32);
  EXPECT_GT(c, 0.5f * 0.96f);
  EXPECT_LT(c, 0.5f * 0.96f + 0.12f);
  EXPECT_NEAR(px(8, 8), px(56, 56), 0.02f);
  EXPECT_EQ(renderer().context().validation_messages(), 0u);
}

// Position reconstruction: the depth buffer and corner rays must give back z_view of a plane at
// a known distance, for perspective with a huge near/far ratio and for orthographic cameras.
TEST(Render, DepthReconstructionPerspectiveAndOrthographic) {
  for (bool ortho : {false, true}) {
    View v;
    float znear = 1e-3f, plane = 7.5f;
    v.view = glm::mat4(1.0f);
    v.orthographic = ortho;
    // Perspective: near/far ratio unbounded (infinite far plane), reversed-Z keeps z_view exact
    // to 1e-5 relative. Orthographic depth is linear, so its error is the float step over the range.
    v.proj = ortho ? reversed_orthographic(2.0f, 2.0f, znear, 100.0f) : reversed_perspective(0.8f, 1.0f, znear, 0.0f);
    auto u = frame_uniforms(v, 64, 64);
    // Project a point on the plane, then reconstruct it the way reconstruct.glsl does.
    glm::vec4 clip = v.proj * glm::vec4(0.3f, -0.2f, -plane, 1.0f);
    float depth = clip.z / clip.w;
    glm::vec2 ndc = glm::vec2(clip) / clip.w;
    glm::vec2 uv = ndc * 0.5f + 0.5f;
    float zv = (u.depth_params.y - depth * u.depth_params.w) / (depth * u.depth_params.z - u.depth_params.x);
    EXPECT_NEAR(zv, -plane, ortho ? 1e-4f : plane * 1e-5f) << (ortho ? "ortho" : "persp");
    auto lerp = [](glm::vec4 a, glm::vec4 b, float t) { return a + (b - a) * t; };
    glm::vec4 o = lerp(lerp(u.ray_origin[0], u.ray_origin[1], uv.x), lerp(u.ray_origin[3], u.ray_origin[2], uv.x), uv.y);
    glm::vec4 d = lerp(lerp(u.ray_dir[0], u.ray_dir[1], uv.x), lerp(u.ray_dir[3], u.ray_dir[2], uv.x), uv.y);
    glm::vec3 p = glm::vec3(o) + zv * glm::vec3(d);
    EXPECT_NEAR(p.x, 0.3f, 1e-4f);
    EXPECT_NEAR(p.y, -0.2f, 1e-4f);
    EXPECT_NEAR(p.z, -plane, 1e-3f);
  }
}

// Hard cases: zero roughness, grazing view, a tiny and a huge scene; no NaN or Inf may appear.
TEST(Render, HardCasesStayFinite) {
  for (float scale : {1e-4f, 1.0f, 1e5f}) {
    for (float roughness : {0.0f, 1.0f}) {
      auto b = test::quad_scene(0.0f, scale);
      b.j["materials"] = {{{"pbrMetallicRoughness", {{"metallicFactor", 1}, {"roughnessFactor", roughness}}}}};
      b.j["meshes"][0]["primitives"][0]["material"] = 0;
      auto s = scene::import_gltf(b.glb(), scene::Bundle{}, {});
      auto gpu = renderer().upload(s);
      auto p = params(48, 48, protocol::ImageFormat::exr);
      p.eye = std::array<float, 3>{0, 0.001f * scale, 3 * scale};  // nearly edge-on
      p.target = std::array<float, 3>{0, 0, 0};
      p.eye = std::array<float, 3>{0, 3 * scale, 0.01f * scale};
      auto r = renderer().render(*gpu, p.frame_settings());
      for (float v : r.layers.at(0).data) ASSERT_TRUE(std::isfinite(v)) << "scale " << scale << " roughness " << roughness;
    }
  }
  EXPECT_EQ(renderer().context().validation_messages(), 0u);
}

TEST(Render, BadCameraIndexIsAProblem) {
  scene::Scene s = scene::default_scene();
  auto gpu = renderer().upload(s);
  auto p = params(32, 32);
  p.camera = 3;
  EXPECT_THROW(renderer().render(*gpu, p.frame_settings()), RenderError);
}

namespace {
// A 4x4 PNG of one colour, encoded with OpenImageIO.
std::vector<uint8_t> solid_png(uint8_t r, uint8_t g, uint8_t b, int size = 4) {
  RenderResult img;
  img.format = protocol::ImageFormat::png;
  img.width = img.height = uint32_t(size);
  for (int i = 0; i < size * size; ++i) img.rgba8.insert(img.rgba8.end(), {r, g, b, 255});
  return encode_image(img);
}
}  // namespace

// A base colour texture (sRGB, mipmapped, with a sampler and KHR_texture_transform) must reach
// the frame: an unlit-looking red plane renders red, and the upload raises no validation message.
TEST(Render, BaseColorTextureIsSampled) {
  auto b = test::quad_scene(0.0f, 10.0f);
  nlohmann::json uv = {{"offset", {0.5, 0.5}}, {"scale", {0.5, 0.5}}, {"rotation", 0.3}};
  b.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}, {"extensions", {{"KHR_texture_transform", uv}}}}},
                                                 {"metallicFactor", 0}, {"roughnessFactor", 1}}}}};
  b.j["meshes"][0]["primitives"][0]["material"] = 0;
  int uvs = b.floats({0, 0, 1, 0, 1, 1, 0, 1}, "VEC2", 2);
  b.j["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = uvs;
  b.j["textures"] = {{{"source", 0}, {"sampler", 0}}};
  b.j["samplers"] = {{{"magFilter", 9729}, {"minFilter", 9987}, {"wrapS", 33071}, {"wrapT", 10497}}};
  b.j["images"] = {{{"uri", "data:image/png;base64," + test::base64(solid_png(230, 20, 20))}}};
  auto s = scene::import_gltf(b.glb(), scene::Bundle{}, {});
  auto gpu = renderer().upload(s);
  auto p = params(32, 32);
  p.eye = std::array<float, 3>{0, 0, 5};
  p.target = std::array<float, 3>{0, 0, 0};
  auto r = renderer().render(*gpu, p.frame_settings());
  const uint8_t* c = &r.rgba8[(16 * 32 + 16) * 4];
  EXPECT_GT(c[0], 2 * c[1]) << int(c[0]) << "," << int(c[1]) << "," << int(c[2]);
  EXPECT_GT(c[0], 2 * c[2]);
  EXPECT_EQ(renderer().context().validation_messages(), 0u);

  protocol::Limits small;
  small.max_texture_size = 2;
  try {
    scene::import_gltf(b.glb(), scene::Bundle{}, small);
    FAIL() << "texture over the limit accepted";
  } catch (const RenderError& err) {
    auto e = protocol::to_problem(err);
    EXPECT_EQ(e.status, 422);
    EXPECT_NE(std::string(e.what()).find("max-texture-size"), std::string::npos) << e.what();
  }
}

// Texture reads sit in branches on the material's slots, where implicit derivatives are
// undefined: lavapipe gave the quads along a triangle edge the smallest mip, so every textured
// face showed a seam of the texture's average colour along its diagonal. A 2x2 texture, red on
// the diagonal that the quad's two triangles share, blue off it, magnified with nearest
// filtering: the shared edge must stay red.
TEST(Render, TexturesHaveNoSeamAlongTriangleEdges) {
  RenderResult img;
  img.format = protocol::ImageFormat::png;
  img.width = img.height = 2;
  img.rgba8 = {255, 0, 0, 255, 0, 0, 255, 255, 0, 0, 255, 255, 255, 0, 0, 255};
  auto b = test::quad_scene(0.0f, 1.0f);
  b.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}, {"metallicFactor", 0}}}}};
  b.j["meshes"][0]["primitives"][0]["material"] = 0;
  b.j["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = b.floats({0, 0, 1, 0, 1, 1, 0, 1}, "VEC2", 2);
  b.j["textures"] = {{{"source", 0}, {"sampler", 0}}};
  b.j["samplers"] = {{{"magFilter", 9728}, {"minFilter", 9986}}};  // nearest; nearest texel, mips linearly
  b.j["images"] = {{{"uri", "data:image/png;base64," + test::base64(encode_image(img))}}};
  auto s = scene::import_gltf(b.glb(), scene::Bundle{}, {});
  auto gpu = renderer().upload(s);  // it keeps a reference to the scene
  auto p = params(128, 128, protocol::ImageFormat::exr);
  p.outputs = {protocol::Output::albedo};
  p.eye = std::array<float, 3>{0, 0, 3};
  p.target = std::array<float, 3>{0, 0, 0};
  auto r = renderer().render(*gpu, p.frame_settings());
  const OutputLayer* albedo = r.layer(protocol::Output::albedo);
  ASSERT_TRUE(albedo);
  ASSERT_EQ(albedo->channels.size(), 3u);
  // The edge from (-1,-1) to (1,1) runs up and to the right through the centre, on it and on the
  // pixels either side; away from the centre, where the four texels meet.
  int checked = 0;
  for (int t = -40; t <= 40; ++t) {
    if (std::abs(t) < 6) continue;
    for (int side = -1; side <= 1; ++side) {
      int x = 64 + t + side, y = 63 - t;
      const float* c = &albedo->data[(size_t(y) * 128 + x) * 3];
      EXPECT_GT(c[0], 0.9f) << "pixel " << x << "," << y << ": " << c[0] << " " << c[1] << " " << c[2];
      EXPECT_LT(c[2], 0.05f) << "pixel " << x << "," << y;
      ++checked;
    }
  }
  EXPECT_GT(checked, 200);
}

// Lights that reach nothing the view sees cost the light loop nothing: a point light whose range
// lies behind the camera and one that emits nothing are dropped (explain's "lights"), and the
// frame is the same without them; a light without a range, however far, and ones whose range
// reaches into the view stay.
TEST(Render, LightsOutOfViewAreCulled) {
  auto scene_with = [](bool extra) {
    auto b = test::quad_scene(0.0f, 1.0f);
    nlohmann::json lights = {{{"type", "point"}, {"intensity", 5.0}, {"range", 3.0}},
                             {{"type", "point"}, {"intensity", 5.0}},
                             {{"type", "point"}, {"intensity", 2.0}, {"range", 1.0}}};
    auto at = [&](double x, double z, int light) {
      return b.node({{"translation", {x, 0.0, z}}, {"extensions", {{"KHR_lights_punctual", {{"light", light}}}}}});
    };
    std::vector<int> roots{0, at(0.0, 1.0, 0), at(40.0, 1.0, 1), at(0.5, 0.5, 2)};
    if (extra) {
      lights.push_back({{"type", "point"}, {"intensity", 50.0}, {"range", 2.0}});  // behind the camera
      lights.push_back({{"type", "spot"}, {"intensity", 0.0}, {"spot", nlohmann::json::object()}});  // emits nothing
      roots.push_back(at(0.0, 9.0, 3));
      roots.push_back(at(0.0, 1.0, 4));
    }
    b.j["extensionsUsed"] = {"KHR_lights_punctual"};
    b.j["extensions"] = {{"KHR_lights_punctual", {{"lights", lights}}}};
    b.j["scenes"] = {{{"nodes", roots}}};
    return scene::import_gltf(b.glb(), scene::Bundle{}, {});
  };
  scene::Scene with = scene_with(true), without = scene_with(false);
  ASSERT_EQ(with.lights.size(), 5u);
  auto p = params(64, 64);
  p.eye = std::array<float, 3>{0, 0, 5};
  p.target = std::array<float, 3>{0, 0, 0};
  auto gw = renderer().upload(with), go = renderer().upload(without);
  nlohmann::json j = renderer().explain(*gw, p.frame_settings());
  EXPECT_EQ(j["lights"]["scene"], 5);
  EXPECT_EQ(j["lights"]["shaded"], 3);
  EXPECT_EQ(renderer().explain(*go, p.frame_settings())["lights"]["shaded"], 3);
  auto a = renderer().render(*gw, p.frame_settings()), b = renderer().render(*go, p.frame_settings());
  EXPECT_EQ(a.rgba8, b.rgba8);
}

// The per-frame descriptor arena was one pool of 64 sets: running out was a 500. It grows now.
// A frame that does not read the light apart has it combined in the lighting pass
// (shaders/lighting_combined.frag), and tone-mapped there too when nothing reads the HDR image;
// asking for the diffuse AOV too keeps the two light targets and combine.frag. The colour must be
// the same either way, up to the half-float rounding of the targets, for every stage and backdrop
// the combine handles, with and without the effects.
TEST(Render, CombinedLightingMatchesTheLightKeptApart) {
  auto pass_writes = [](const nlohmann::json& explain, const std::string& pass) {
    std::vector<std::string> out;
    for (auto& p : explain["passes"])
      if (p["name"] == pass && p["runs"])
        for (auto& w : p["writes"]) out.push_back(w["image"]);
    return out;
  };
  // The default scene has glass, forward-blended over the HDR image (so it keeps its tonemap
  // pass); the quad has nothing blended.
  struct Case {
    scene::Scene scene;
    bool blended;
  };
  std::vector<Case> scenes;
  scenes.push_back({scene::default_scene(), true});
  scenes.push_back({scene::import_gltf(test::quad_scene().glb(), scene::Bundle{}, {}), false});
  for (auto& [sc, blended] : scenes) {
  auto gpu = renderer().upload(sc);
  for (std::string q : {"quality=off", "quality=balanced", "stage=shadow-catcher&background=transparent",
                        "stage=shadow-catcher&background=color", "stage=none&background=color", "background=transparent",
                        "specular=blinn-phong&quality=off"}) {
    std::map<std::string, std::string> query = protocol::parse_query_string(q + "&width=64&height=48&format=exr");
    auto combined = protocol::RenderParams::from_query(query, protocol::Limits{});
    query["output"] = "color,diffuse";
    auto apart = protocol::RenderParams::from_query(query, protocol::Limits{});
    // Which form ran: the lighting pass writes the HDR image itself, or the two light targets.
    auto explained = [&](protocol::RenderParams p) {
      return renderer().explain(*gpu, p.frame_settings());
    };
    EXPECT_EQ(pass_writes(explained(combined), "lighting"), (std::vector<std::string>{"hdr"})) << q;
    EXPECT_EQ(pass_writes(explained(apart), "lighting"), (std::vector<std::string>{"light.diffuse", "light.specular"})) << q;
    auto a = renderer().render(*gpu, combined.frame_settings());
    auto b = renderer().render(*gpu, apart.frame_settings());
    const OutputLayer *ca = a.layer(protocol::Output::color), *cb = b.layer(protocol::Output::color);
    ASSERT_TRUE(ca && cb) << q;
    ASSERT_EQ(ca->data.size(), cb->data.size());
    double worst = 0, sum = 0;
    for (size_t i = 0; i < ca->data.size(); ++i) {
      ASSERT_TRUE(std::isfinite(ca->data[i])) << q;
      double d = std::abs(double(ca->data[i]) - cb->data[i]) / std::max(1.0, std::abs(double(cb->data[i])));
      worst = std::max(worst, d);
      sum += cb->data[i];
    }
    EXPECT_GT(sum, 0.0) << q;       // something was drawn
    EXPECT_LT(worst, 4e-3) << q;  // half floats keep 11 bits: 2^-11 of each of the two light terms

    // A display colour is tone-mapped in the same pass; a post effect (none:copy, which copies the
    // HDR image) keeps the HDR image and the tonemap pass. Within 1/255 of each other, before
    // anti-aliasing: FXAA's edge test would turn a rounding step into a blend.
    query = protocol::parse_query_string(q + "&width=64&height=48&format=png&effects=aa:none");
    auto display = protocol::RenderParams::from_query(query, protocol::Limits{});
    query["effects"] = "none:copy,aa:none";
    auto tonemapped = protocol::RenderParams::from_query(query, protocol::Limits{});
    EXPECT_EQ(pass_writes(explained(display), "lighting"), (std::vector<std::string>{blended ? "hdr" : "color"})) << q;
    EXPECT_EQ(pass_writes(explained(tonemapped), "tonemap"), (std::vector<std::string>{"color"})) << q;
    auto c = renderer().render(*gpu, display.frame_settings());
    auto d = renderer().render(*gpu, tonemapped.frame_settings());
    ASSERT_EQ(c.rgba8.size(), d.rgba8.size());
    int worst8 = 0;
    for (size_t i = 0; i < c.rgba8.size(); ++i) worst8 = std::max(worst8, std::abs(int(c.rgba8[i]) - int(d.rgba8[i])));
    EXPECT_LE(worst8, 1) << q;
  }
  }
  EXPECT_EQ(renderer().context().validation_messages(), 0u);
}

TEST(Render, DescriptorArenaGrowsPastOnePool) {
  VkDevice dev = test::renderer().context().device();
  VkDescriptorSetLayout layout = vk::create_sampler_set_layout(dev, 4);
  {
    passes::DescriptorArena arena(dev);
    for (int i = 0; i < 300; ++i) ASSERT_NE(arena.allocate(layout), VK_NULL_HANDLE);
    EXPECT_GT(arena.pool_count(), 1u);
    size_t pools = arena.pool_count();
    arena.reset();  // reused, not grown again
    for (int i = 0; i < 300; ++i) ASSERT_NE(arena.allocate(layout), VK_NULL_HANDLE);
    EXPECT_EQ(arena.pool_count(), pools);
  }
  vkDestroyDescriptorSetLayout(dev, layout, nullptr);
  EXPECT_EQ(test::renderer().context().validation_messages(), 0u);
}

// The debug check under validation: every float image a frame writes is copied after its last
// use and its NaN and Inf values are counted; the tests require none.
TEST(Render, NonFiniteValuesAreCountedInEveryFloatImage) {
  uint16_t half[8] = {0x3C00, 0x7BFF, 0x7C00, 0xFC00, 0x7E00, 0x0001, 0x8000, 0x7D00};  // 1, max, +Inf, -Inf, NaN, denormal, -0, NaN
  EXPECT_EQ(count_nonfinite(VK_FORMAT_R16G16B16A16_SFLOAT, half, 2), 4u);
  uint32_t f[4] = {0x3F800000u, 0x7F800000u, 0x7FC00000u, 0x7F7FFFFFu};  // 1, +Inf, NaN, max
  EXPECT_EQ(count_nonfinite(VK_FORMAT_R32G32B32A32_SFLOAT, f, 1), 2u);
  EXPECT_EQ(count_nonfinite(VK_FORMAT_R32_SFLOAT, f, 4), 2u);
  EXPECT_EQ(count_nonfinite(VK_FORMAT_R8G8B8A8_UNORM, f, 4), 0u);  // not a float format

  auto& r = test::renderer();
  auto s = scene::default_scene();
  auto gpu = r.upload(s);
  protocol::RenderParams p;
  p.width = 48;
  p.height = 32;
  p.format = protocol::ImageFormat::exr;
  using protocol::Output;
  p.outputs = {Output::color, Output::depth, Output::position, Output::normal, Output::diffuse, Output::specular, Output::emission};
  r.render(*gpu, p.frame_settings());
  // G-buffer depth, normal and emission, diffuse, specular, HDR, AOV depth, position, normal.
  EXPECT_GE(r.inspected_images_last_frame(), 9u);
  EXPECT_EQ(r.nonfinite_values(), 0u);
}

TEST(Render, NoNonFiniteValues) { EXPECT_EQ(test::renderer().nonfinite_values(), 0u); }

// Picks by ray (trace_pick, the daemon's) against picks by render (Renderer::pick, the ids pass
// and depth unprojected) on a grid over the default scene, from two views and under a variant:
// they agree on hit or miss, node and material at nearly every pixel (a pixel centre within a
// rounding error of an edge may go either way), and on the position; the traced normal is unit
// and faces the camera.
TEST(Render, TracedPicksAgreeWithTheGpuPicker) {
  scene::Scene s = scene::default_scene();
  auto gpu = renderer().upload(s);
  for (int view = 0; view < 3; ++view) {
    protocol::RenderParams p = params(64, 48);
    if (view == 1) p.eye = std::array<float, 3>{3.0f, 1.2f, 4.0f}, p.target = std::array<float, 3>{0.0f, 0.5f, 0.0f};
    if (view == 2) p.variant = s.variants.at(0);
    FrameSettings fs = p.frame_settings();
    int compared = 0, differ = 0, hits = 0;
    for (uint32_t y = 1; y < 48; y += 3)
      for (uint32_t x = 1; x < 64; x += 3) {
        PickHit g = renderer().pick(*gpu, fs, x, y);
        TracedPick t = trace_pick(*gpu, fs, x, y);
        ++compared;
        if (g.hit != t.hit || (g.hit && (g.node != t.node || g.material != t.material))) {
          ++differ;
          continue;
        }
        if (!g.hit) continue;
        ++hits;
        EXPECT_LT(glm::length(g.position - t.position), 2e-3f * s.bounds.radius()) << x << "," << y;
        EXPECT_NEAR(glm::length(t.normal), 1.0f, 1e-4f);
      }
    std::printf("view %d: %d pixels, %d hits agree, %d disagree\n", view, compared, hits, differ);
    EXPECT_GT(hits, compared / 12) << "view " << view << ": the grid covers the spheres";  // the stage is not the scene's
    EXPECT_LE(differ, compared / 50) << "view " << view << ": " << differ << " of " << compared << " pixels disagree";
  }
  // The normal faces the camera: from the default view, the sphere under the centre faces back.
  FrameSettings fs = params(64, 48).frame_settings();
  TracedPick c = trace_pick(*gpu, fs, 32, 24);
  View v = make_view(s, fs);
  if (c.hit) EXPECT_GT(glm::dot(c.normal, glm::normalize(v.eye - c.position)), 0.0f);
  EXPECT_THROW(trace_pick(*gpu, fs, 64, 0), RenderError);
  EXPECT_EQ(renderer().context().validation_messages(), 0u);
}

// Memory a frame held is given back when the render thread has nothing queued (the daemon calls
// idle() then): after streams of 4096^2 frames had closed, 2.4 GB of Vulkan memory stayed held by
// the frame graph's heaps. Here the threshold is 0, so even this frame's heap goes; the next
// frame makes it again and looks the same.
TEST(Render, IdleGivesBackWhatTheFramesHeld) {
  auto scene = scene::default_scene();
  auto gpu = renderer().upload(scene);
  FrameSettings s;
  s.width = s.height = 128;
  RenderResult first = renderer().render(*gpu, s);
  uint64_t heaps = renderer().device().graph_pool().heap_bytes(), before = vk::memory_stats().bytes;
  ASSERT_GT(heaps, 0u);
  renderer().idle(0);
  EXPECT_EQ(renderer().device().graph_pool().heap_bytes(), 0u);
  EXPECT_LE(vk::memory_stats().bytes + heaps, before) << "the heaps' memory was not freed";
  RenderResult again = renderer().render(*gpu, s);
  EXPECT_EQ(again.rgba8, first.rgba8);
  EXPECT_EQ(renderer().context().validation_messages(), 0u);
}

namespace {
// Khronos PBR Neutral as its specification writes it (KhronosGroup/ToneMapping, PBR_Neutral),
// independently of shaders/include/tonemap.glsl: the values the shader must reproduce.
glm::vec3 khronos_pbr_neutral(glm::vec3 c) {
  const float start = 0.8f - 0.04f, desaturation = 0.15f;
  const float x = std::min({c.r, c.g, c.b});
  const float offset = x < 0.08f ? x - 6.25f * x * x : 0.04f;
  c -= offset;
  const float peak = std::max({c.r, c.g, c.b});
  if (peak < start) return c;
  const float d = 1.0f - start;
  const float new_peak = 1.0f - d * d / (peak + d - start);
  c *= new_peak / peak;
  const float g = 1.0f - 1.0f / (desaturation * (peak - new_peak) + 1.0f);
  return glm::mix(c, glm::vec3(new_peak), g);
}
float srgb_encode(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}
}  // namespace

// The default tone mapper is Khronos PBR Neutral (issue 39). A backdrop of one colour (nothing of
// the scene in view, quality=off) is the operator's input, pixel for pixel: a base colour c below
// the compression start, lit by a white furnace with a dielectric's 4% Fresnel on top (c + 0.04),
// comes back as c within 1/255 in the PNG; colours past the start (highlights, a saturated red at
// 0.9) as the specification's formula gives them. The default of the option says pbr-neutral.
TEST(Render, DefaultToneMapperIsKhronosPbrNeutral) {
  auto s = scene::import_gltf(test::quad_scene().glb(), scene::Bundle{}, {});
  auto gpu = renderer().upload(s);
  struct Case {
    glm::vec3 input, expected;
  };
  std::vector<Case> cases;
  for (glm::vec3 c : {glm::vec3(0.2f, 0.4f, 0.6f), glm::vec3(0.7f, 0.1f, 0.3f), glm::vec3(0.05f, 0.3f, 0.72f), glm::vec3(0.5f)})
    cases.push_back({c + 0.04f, c});  // the base colour as picked
  for (glm::vec3 c : {glm::vec3(0.9f, 0.2f, 0.1f), glm::vec3(2.0f, 1.0f, 0.5f), glm::vec3(5.0f), glm::vec3(0.03f, 0.02f, 0.01f)})
    cases.push_back({c, khronos_pbr_neutral(c)});
  for (const Case& c : cases) {
    protocol::RenderParams p = params(16, 16);
    p.quality = Quality::off;
    p.environment.background = Background::color;
    p.environment.background_color = std::array<float, 3>{c.input.r, c.input.g, c.input.b};
    p.eye = std::array<float, 3>{0.0f, 50.0f, 0.0f};  // looking away from the quad, into the backdrop
    p.target = std::array<float, 3>{0.0f, 100.0f, 0.0f};
    p.up = std::array<float, 3>{0.0f, 0.0f, 1.0f};
    p.stage = StageKind::none;
    p.exposure = 1.0f;  // the operator's input as given (exposure=auto would scale it by the light)
    FrameSettings f = p.frame_settings();
    EXPECT_EQ(f.tonemap, Tonemap::pbr_neutral);
    RenderResult r = renderer().render(*gpu, f);
    ASSERT_EQ(r.rgba8.size(), 16u * 16u * 4u);
    const size_t centre = (8 * 16 + 8) * 4;
    for (int ch = 0; ch < 3; ++ch)
      EXPECT_NEAR(r.rgba8[centre + ch] / 255.0, srgb_encode(c.expected[ch]), 1.0 / 255.0 + 1e-6)
          << "input " << c.input.r << "," << c.input.g << "," << c.input.b << " channel " << ch;
  }
  EXPECT_EQ(renderer().context().validation_messages(), 0u);
}

// The default view frames the bounds' projected corners (issue 39): a 10:1:1 box turned to 8
// headings about +Y spans 88-92% of the frame's limiting side, at 16:9 and 3:4; fit=sphere
// keeps the bounding sphere's distance, which leaves it smaller.
TEST(Render, DefaultViewFitsTheBoundsCorners) {
  for (int heading = 0; heading < 8; ++heading)
    for (auto [w, h] : {std::pair{1024, 576}, std::pair{480, 640}}) {
      const float a = glm::radians(45.0f * heading);
      const glm::vec3 axis(std::cos(a), 0.0f, std::sin(a)), side(-std::sin(a), 0.0f, std::cos(a));
      scene::Scene s;
      glm::vec3 corners[8];
      for (int i = 0; i < 8; ++i) {
        corners[i] = glm::vec3(3.0f, 1.0f, -2.0f) + axis * (i & 1 ? 5.0f : -5.0f) + side * (i & 2 ? 0.5f : -0.5f) +
                     glm::vec3(0.0f, i & 4 ? 0.5f : -0.5f, 0.0f);
        s.bounds.add(corners[i]);
      }
      auto span = [&](bool sphere) {
        protocol::RenderParams p = params(w, h);
        p.fit_sphere = sphere;
        View v = make_view(s, p.frame_settings());
        glm::vec2 lo(1e30f), hi(-1e30f);
        // The bounds' box (axis-aligned around the turned box): what the view frames.
        for (int i = 0; i < 8; ++i) {
          glm::vec3 c(i & 1 ? s.bounds.max.x : s.bounds.min.x, i & 2 ? s.bounds.max.y : s.bounds.min.y, i & 4 ? s.bounds.max.z : s.bounds.min.z);
          glm::vec4 q = v.proj * v.view * glm::vec4(c, 1.0f);
          EXPECT_GT(q.w, 0.0f);
          glm::vec2 ndc = glm::vec2(q) / q.w;
          lo = glm::min(lo, ndc), hi = glm::max(hi, ndc);
        }
        EXPECT_GE(lo.x, -1.0f);  // all in the frame
        EXPECT_LE(hi.x, 1.0f);
        EXPECT_GE(lo.y, -1.0f);
        EXPECT_LE(hi.y, 1.0f);
        return std::max(hi.x - lo.x, hi.y - lo.y) * 0.5f;
      };
      const float box = span(false), sphere = span(true);
      EXPECT_GE(box, 0.88f) << "heading " << heading * 45 << ", " << w << "x" << h;
      EXPECT_LE(box, 0.92f) << "heading " << heading * 45 << ", " << w << "x" << h;
      if (heading % 2 == 1) EXPECT_LT(sphere, box) << "heading " << heading * 45;  // seen along a diagonal, the sphere wastes most
      if (heading == 1 && w == 1024) std::printf("10:1:1 box at 45 degrees, 1024x576: fit=box spans %.3f, fit=sphere %.3f\n", box, sphere);
    }
}
