// The probes effect (renderer/effects/probes.cpp) and the ibl effect's box projection: a red
// panel on a probe box's back face shows in a mirror floor exactly where a true mirror puts it
// (the parallax correction is exact for what lies on the box), and nowhere a lookup by direction
// alone would put it; the floor outside the box keeps the environment; `static` captures once
// per scene state, again when a material changes, and `reference` every frame; bad probes are
// refused; tiny and huge boxes stay finite; a scene without boxes gets one of its own at the
// `scene` rung, whose floor is the stage. Real Vulkan under the validation layer.
#include <gtest/gtest.h>

#include <cmath>

#include "camera.h"
#include "gltf_builder.h"
#include "render_params.h"
#include "renderer.h"
#include "environment/environment.h"
#include "scene/gltf_import.h"
#include "scene_shapes.h"
#include "validated_renderer.h"

using namespace showroom;
using nlohmann::json;

namespace {
constexpr int kSize = 96;

// A mirror floor (white metal, roughness 0) at y = 0 over x in [-4s, 4s], z in [-2s, 2s]; a red
// emitter on the plane z = -2s over x in [0.5s, 1.5s], y in [s, 1.5s] facing +Z; and a probe box
// [-s, 2s] x [0, 4s] x [-2s, 2s] (its back face holds the emitter; the floor's left lies outside),
// or several nested ones of which that box is the smallest.
scene::Scene scene_of(float s = 1.0f, json probe = json::object(), int probes = 1) {
  test::GltfBuilder b;
  b.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorFactor", {1, 1, 1, 1}}, {"metallicFactor", 1.0}, {"roughnessFactor", 0.0}}}},
                      {{"pbrMetallicRoughness", {{"baseColorFactor", {0, 0, 0, 1}}, {"metallicFactor", 0.0}}},
                       {"emissiveFactor", {1, 0, 0}},
                       {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4.0}}}}}}};
  b.j["extensionsUsed"] = {"KHR_materials_emissive_strength", "SHOWROOM_reflection_probe"};
  auto quad = [&](std::vector<float> p, std::vector<float> n, int material) {
    int pa = b.floats(p, "VEC3", 3);
    int na = b.floats({n[0], n[1], n[2], n[0], n[1], n[2], n[0], n[1], n[2], n[0], n[1], n[2]}, "VEC3", 3);
    int i = b.indices({0, 1, 2, 0, 2, 3});
    b.node({{"mesh", b.mesh(pa, na, i, material)}});
  };
  quad({-4 * s, 0, 2 * s, 4 * s, 0, 2 * s, 4 * s, 0, -2 * s, -4 * s, 0, -2 * s}, {0, 1, 0}, 0);
  quad({0.5f * s, s, -2 * s, 1.5f * s, s, -2 * s, 1.5f * s, 1.5f * s, -2 * s, 0.5f * s, 1.5f * s, -2 * s}, {0, 0, 1}, 1);
  if (probe.empty()) probe = {{"extents", {1.5f * s, 2 * s, 2 * s}}, {"center", {0.5f * s, 2 * s, 0}}};
  std::vector<int> nodes{0, 1};
  for (int i = 0; i < probes; ++i) {
    // Several: nested about the same centre, the last the smallest (the one a point in all picks).
    json p = probe;
    if (probes > 1)
      for (auto& e : p["extents"]) e = e.get<double>() * (1.0 + 0.25 * (probes - 1 - i));
    b.node({{"extensions", {{"SHOWROOM_reflection_probe", p}}}});
    nodes.push_back(2 + i);
  }
  b.scene(nodes);
  return scene::import_gltf(b.glb(), scene::Bundle{}, {});
}

std::string query(const std::string& extra, float s) {
  auto v = [s](float x, float y, float z) {
    return std::to_string(x * s) + "," + std::to_string(y * s) + "," + std::to_string(z * s);
  };
  return "width=96&height=96&eye=" + v(0, 1.2f, 3.5f) + "&target=" + v(0, 0.3f, 0) +
         "&yfov=60&env=studio&env_intensity=0.2&stage=none&format=exr&background=color&background_color=0,0,0" +
         (extra.empty() ? "" : "&" + extra);
}
FrameSettings frame(const std::string& extra, float s = 1.0f) {
  return protocol::RenderParams::from_query(protocol::parse_query_string(query(extra, s)), protocol::Limits{}).frame_settings();
}

// Red less green per pixel: the emitter's light, not the grey environment's.
std::vector<float> red(const RenderResult& r, bool* finite = nullptr) {
  std::vector<float> out;
  const OutputLayer* l = r.layer(protocol::Output::color);
  EXPECT_TRUE(l);
  if (!l) return out;
  size_t nc = l->channels.size();
  for (size_t i = 0; i < l->data.size() / nc; ++i) {
    out.push_back(l->data[i * nc] - l->data[i * nc + 1]);
    if (finite) *finite = *finite && std::isfinite(l->data[i * nc]) && std::isfinite(l->data[i * nc + 1]) && std::isfinite(l->data[i * nc + 2]);
  }
  return out;
}

// The pixel the frame's camera puts world point p on.
glm::ivec2 pixel_of(const scene::Scene& s, const FrameSettings& f, glm::vec3 p) {
  View v = make_view(s, f);
  glm::vec4 c = v.proj * v.view * glm::vec4(p, 1.0f);
  glm::vec2 ndc = glm::vec2(c) / c.w;
  return glm::ivec2(glm::floor((ndc * 0.5f + 0.5f) * float(kSize)));
}
float at(const std::vector<float>& im, glm::ivec2 p) {
  EXPECT_TRUE(p.x >= 0 && p.y >= 0 && p.x < kSize && p.y < kSize) << p.x << "," << p.y;
  if (!(p.x >= 0 && p.y >= 0 && p.x < kSize && p.y < kSize)) return 0.0f;
  return im[size_t(p.y) * kSize + size_t(p.x)];
}

bool ran(const RenderResult& r, const std::string& pass) {
  for (auto& p : r.passes)
    if (p.name == pass) return true;
  return false;
}
const effects::EffectRun* run_of(const RenderResult& r, const std::string& effect) {
  for (auto& e : r.effects)
    if (e.name == effect) return &e;
  return nullptr;
}
}  // namespace

// A true mirror shows the emitter's mirror image (y negated) through the floor. The probe's cube
// is captured from the box's centre, 2 above the floor and above the emitter: looked up by the
// reflection's direction alone, the floor's rays (all upwards) would never see the emitter.
// Box-projected, its reflection lands on the mirror image's pixels and not beside them; without
// probes, nothing red.
TEST(Probes, BoxProjectionPutsTheReflectionWhereAMirrorWould) {
  auto& r = test::renderer();
  scene::Scene s = scene_of();
  auto gpu = r.upload(s);
  // The ibl's lookup inside the lighting (its default here) and in its own pass reflect the same.
  std::vector<float> fused_red;
  for (const char* fuse : {"&ibl_fuse=0", ""}) {
    RenderResult look = r.render(*gpu, frame(std::string("effects=probes:static") + fuse));
    ASSERT_TRUE(ran(look, "probes.prefilter0") || *fuse == 0);  // captured by the first frame
    ASSERT_EQ(ran(look, "ibl.prefiltered"), *fuse != 0) << fuse;
    fused_red = red(look);
  }
  FrameSettings on_settings = frame("effects=probes:static");
  RenderResult on = r.render(*gpu, on_settings);
  std::vector<float> m = red(on), off = red(r.render(*gpu, frame("effects=probes:off")));
  std::vector<float> apart = red(r.render(*gpu, frame("effects=probes:static&ibl_fuse=0")));
  for (glm::vec3 p : {glm::vec3(1.0f, -1.25f, -2.0f), glm::vec3(0.7f, -1.1f, -2.0f), glm::vec3(1.3f, -1.4f, -2.0f)}) {
    glm::ivec2 px = pixel_of(s, on_settings, p);
    EXPECT_GT(at(m, px), 2.0f) << "mirror image of " << p.y << " at " << px.x << "," << px.y;  // 4 x white metal's Fresnel
    EXPECT_NEAR(at(apart, px), at(m, px), 2e-3f * at(m, px)) << "its own pass against the lighting's lookup";
    EXPECT_NEAR(at(fused_red, px), at(m, px), 1e-4f);
    EXPECT_LT(std::abs(at(off, px)), 0.05f);
  }
  // Beside the mirror image: left of it, and between it and the floor's horizon.
  for (glm::vec3 p : {glm::vec3(0.2f, -1.25f, -2.0f), glm::vec3(1.0f, -0.6f, -2.0f), glm::vec3(1.0f, -1.9f, -2.0f)})
    EXPECT_LT(std::abs(at(m, pixel_of(s, on_settings, p))), 0.1f) << p.x << "," << p.y;
  // The floor left of the box keeps the environment: as without probes.
  glm::ivec2 outside = pixel_of(s, on_settings, {-1.8f, 0.0f, -0.5f});
  const OutputLayer* a = on.layer(protocol::Output::color);
  RenderResult plain = r.render(*gpu, frame("effects=probes:off"));
  const OutputLayer* b = plain.layer(protocol::Output::color);
  size_t i = (size_t(outside.y) * kSize + size_t(outside.x)) * a->channels.size();
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(a->data[i + c], b->data[i + c], 1e-4f);
  EXPECT_GT(a->data[i + 1], 1e-3f);  // the environment's light is there
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// static captures once per scene state: the second frame of the same state captures nothing and
// looks the same; a material override (the emitter turned green) captures again, and the red
// leaves the reflection; reference captures every frame. Each says so in explain's note.
TEST(Probes, StaticCapturesOncePerSceneStateAndReferenceEveryFrame) {
  auto& r = test::renderer();
  scene::Scene s = scene_of();
  auto gpu = r.upload(s);
  FrameSettings f = frame("effects=probes:static");
  glm::ivec2 px = pixel_of(s, f, {1.0f, -1.25f, -2.0f});
  RenderResult first = r.render(*gpu, f);
  RenderResult second = r.render(*gpu, f);
  EXPECT_TRUE(ran(first, "probes.prefilter0"));
  EXPECT_TRUE(ran(first, "probes.capture0.-z"));
  EXPECT_FALSE(ran(second, "probes.prefilter0"));
  EXPECT_FALSE(ran(second, "probes.sky0"));
  ASSERT_FALSE(ran(second, "ibl.prefiltered"));  // inside the lighting
  ASSERT_TRUE(run_of(second, "ibl") && run_of(second, "ibl")->added);
  std::vector<float> a = red(first), b = red(second);
  EXPECT_GT(at(b, px), 2.0f);
  EXPECT_NEAR(at(a, px), at(b, px), 1e-4f);

  FrameSettings green = f;
  MaterialOverride o;
  o.material = 1;
  o.emissive = std::array<float, 3>{0.0f, 1.0f, 0.0f};
  green.materials = {o};
  RenderResult changed = r.render(*gpu, green);
  EXPECT_TRUE(ran(changed, "probes.prefilter0"));
  EXPECT_LT(at(red(changed), px), 0.0f);  // green now
  EXPECT_FALSE(ran(r.render(*gpu, green), "probes.prefilter0"));

  FrameSettings ref = frame("effects=probes:reference");
  for (int k = 0; k < 2; ++k) {
    RenderResult rr = r.render(*gpu, ref);
    EXPECT_TRUE(ran(rr, "probes.prefilter0")) << k;
    EXPECT_GT(at(red(rr), px), 2.0f);
  }
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Nothing runs where nothing calls for it: a scene without probes, env=none, a preset that runs
// no split-sum ibl (the probes' passes are culled: nothing reads them), quality=off.
TEST(Probes, NoPassWhereNothingCallsForIt) {
  auto& r = test::renderer();
  scene::Scene s = scene_of();
  auto gpu = r.upload(s);
  auto any_probe_pass = [](const RenderResult& res) {
    for (auto& p : res.passes)
      if (p.name.rfind("probes.", 0) == 0) return true;
    return false;
  };
  FrameSettings no_env = frame("effects=probes:static");
  no_env.environment.id = "none";
  RenderResult none = r.render(*gpu, no_env);
  EXPECT_FALSE(any_probe_pass(none));
  const effects::EffectRun* e = run_of(none, "probes");
  ASSERT_TRUE(e);
  EXPECT_FALSE(e->added);
  EXPECT_NE(e->why.find("environment"), std::string::npos) << e->why;
  EXPECT_FALSE(any_probe_pass(r.render(*gpu, frame("effects=probes:static,ibl:hemisphere"))));
  // Nor the scene's own probe, which the hemisphere would not reflect: and it says why.
  RenderResult hemisphere = r.render(*gpu, frame("effects=probes:scene,ibl:hemisphere"));
  EXPECT_FALSE(any_probe_pass(hemisphere));
  ASSERT_TRUE(run_of(hemisphere, "probes"));
  EXPECT_FALSE(run_of(hemisphere, "probes")->added);
  EXPECT_NE(run_of(hemisphere, "probes")->why.find("hemisphere"), std::string::npos) << run_of(hemisphere, "probes")->why;
  EXPECT_FALSE(any_probe_pass(r.render(*gpu, frame("quality=off"))));
  // The environment's rotation is part of the state: a new one captures, its second frame not.
  EXPECT_TRUE(any_probe_pass(r.render(*gpu, frame("quality=high&env_rotation=10"))));
  EXPECT_FALSE(any_probe_pass(r.render(*gpu, frame("quality=high&env_rotation=10"))));
  EXPECT_TRUE(any_probe_pass(r.render(*gpu, frame("quality=high&env_rotation=20"))));

  scene::Scene plain = scene::import_gltf(
      [] {
        test::GltfBuilder b;
        int pa = b.floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3", 3);
        b.node({{"mesh", b.mesh(pa, -1, -1, -1)}});
        b.scene({0});
        return b.glb();
      }(),
      scene::Bundle{}, {});
  auto gpu2 = r.upload(plain);
  RenderResult without = r.render(*gpu2, frame("effects=probes:static"));
  EXPECT_FALSE(any_probe_pass(without));
  ASSERT_TRUE(run_of(without, "probes"));
  EXPECT_NE(run_of(without, "probes")->why.find("SHOWROOM_reflection_probe"), std::string::npos);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// SHOWROOM_reflection_probe is ours and strict: a box of zero or negative extent, no extents,
// an unknown key, a non-number, more probes than the renderer draws: all refused (a 422).
TEST(Probes, BadProbesAreRefused) {
  for (json bad : {json{{"extents", {0, 1, 1}}}, json{{"extents", {1, -1, 1}}}, json{{"center", {0, 0, 0}}},
                   json{{"extents", {1, 1, 1}}, {"radius", 1}}, json{{"extents", {1, "a", 1}}}, json{{"extents", {1, 1}}},
                   json{{"extents", {1, 1, 1e30}}}, json{{"extents", {1, 1, 1}}, {"center", {1e10, 0, 0}}}, json(5),
                   json{{"extents", {1e-30, 1, 1}}}})
    EXPECT_THROW(scene_of(1.0f, bad), RenderError) << bad.dump();
  EXPECT_THROW(scene_of(1.0f, json::object(), int(scene::kMaxReflectionProbes) + 1), RenderError);
  EXPECT_NO_THROW(scene_of(1.0f, json::object(), int(scene::kMaxReflectionProbes)));
}

// A box a thousandth of a unit across and one of ten thousand, four nested probes (the smallest,
// the last, is the one whose cube shows), and reflection rays that start on the box's faces (the
// floor lies on its bottom): finite, and the reflection still lands on the mirror image.
TEST(Probes, TinyAndHugeBoxesStayFinite) {
  auto& r = test::renderer();
  uint64_t before = r.nonfinite_values();
  for (float s : {1e-3f, 1e4f}) {
    scene::Scene sc = scene_of(s, json::object(), int(scene::kMaxReflectionProbes));
    auto gpu = r.upload(sc);
    FrameSettings f = frame("effects=probes:static", s);
    RenderResult res = r.render(*gpu, f);
    EXPECT_TRUE(ran(res, "probes.prefilter3")) << s;
    bool finite = true;
    std::vector<float> m = red(res, &finite);
    EXPECT_TRUE(finite) << s;
    EXPECT_GT(at(m, pixel_of(sc, f, glm::vec3(1.0f, -1.25f, -2.0f) * s)), 2.0f) << s;
  }
  EXPECT_EQ(r.nonfinite_values(), before);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// The scene rung's own probe (issue 38): a mirror sphere standing on the stage in a uniform
// environment of radiance 1, no lights. Its lower half reflects the floor, which is the stage
// (albedo 0.8, roughness 0.85: about 0.8 under that sky), where `static` (no boxes, so no
// probe) reflects the environment's 1. Its upper half reflects the sky under both. With no
// stage and no floor of its own, the probe's box has no floor: the lower half keeps the sky.
TEST(Probes, TheScenesOwnProbeReflectsTheStageInAMetal) {
  auto& r = test::renderer();
  r.add_environment("probes-uniform", environment::uniform(glm::vec3(1.0f)));
  scene::Scene s;
  scene::Material mirror;
  mirror.base_color = glm::vec4(1.0f);
  mirror.metallic = 1.0f;
  mirror.roughness = 0.0f;
  s.materials = {mirror};
  test::add_sphere(s, {0, 1, 0}, 1.0f, 0, 96);
  // From its centre, the capture sees out through the sphere's back faces, culled.
  auto gpu = r.upload(s);
  const uint64_t before = r.nonfinite_values();
  auto render = [&](const std::string& rung, const std::string& stage) {
    FrameSettings f = protocol::RenderParams::from_query(
                          protocol::parse_query_string("width=96&height=96&eye=0,1,5&target=0,1,0&yfov=30&env=probes-uniform&lights=none"
                                                       "&tonemap=linear&format=exr&output=color,position,depth&quality=off&floor_color=0.8,0.8,0.8&effects=ibl:prefiltered,probes:" +
                                                       rung + "&stage=" + stage),
                          protocol::Limits{})
                          .frame_settings();
    return r.render(*gpu, f);
  };
  // The sphere's mean colour (green) below y 0.6 and above y 1.4.
  auto halves = [](const RenderResult& res) {
    const OutputLayer* c = res.layer(protocol::Output::color);
    const OutputLayer* p = res.layer(protocol::Output::position);
    const OutputLayer* d = res.layer(protocol::Output::depth);
    EXPECT_TRUE(c && p && d);
    double sum[2] = {0, 0};
    int n[2] = {0, 0};
    const size_t nc = c->channels.size(), np = p->channels.size();
    for (size_t i = 0; i < d->data.size(); ++i) {
      const float y = p->data[i * np + 1];
      if (!(d->data[i] > 0.0f) || y < 0.05f) continue;  // the background, the floor
      const int k = y < 0.6f ? 0 : y > 1.4f ? 1 : -1;
      if (k >= 0) sum[k] += c->data[i * nc + 1], ++n[k];
    }
    EXPECT_GT(n[0], 100);
    EXPECT_GT(n[1], 100);
    return std::array<double, 2>{sum[0] / std::max(n[0], 1), sum[1] / std::max(n[1], 1)};
  };
  RenderResult plain = render("static", "floor"), own = render("scene", "floor"), floating = render("scene", "none");
  const effects::EffectRun* off = run_of(plain, "probes");
  ASSERT_TRUE(off);
  EXPECT_FALSE(off->added);
  ASSERT_TRUE(ran(own, "probes.prefilter0"));
  ASSERT_TRUE(ran(floating, "probes.prefilter0"));
  auto a = halves(plain), b = halves(own), c = halves(floating);
  std::printf("mirror sphere, lower / upper half: no probe %.3f / %.3f, the scene's probe %.3f / %.3f, without a stage %.3f / %.3f\n", a[0], a[1],
              b[0], b[1], c[0], c[1]);
  EXPECT_NEAR(a[0], 1.0, 0.05);
  EXPECT_NEAR(b[0] / a[0], 0.8, 0.08);  // the stage's light, not the sky's
  EXPECT_NEAR(b[1] / a[1], 1.0, 0.03);
  EXPECT_NEAR(c[0] / a[0], 1.0, 0.03);
  EXPECT_NEAR(c[1] / a[1], 1.0, 0.03);
  EXPECT_EQ(r.nonfinite_values(), before);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}
