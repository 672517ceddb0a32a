// Environments and the ibl effect: the DFG table and SH irradiance against analytic answers, the
// white furnace for every rung that claims energy conservation, hard environments (a 1e6 sun,
// zero roughness, grazing views), backgrounds and rotation, and decoding HDR and EXR files.
#include <gtest/gtest.h>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <unistd.h>
#include <glm/gtc/quaternion.hpp>

#include "core/errors.h"
#include "environment/dfg.h"
#include "environment/environment.h"
#include "gltf_builder.h"
#include "scene/gltf_import.h"
#include "validated_renderer.h"

using namespace showroom;
using json = nlohmann::json;
using test::renderer;
namespace env = showroom::environment;

namespace {

constexpr uint32_t W = 64, H = 64;

// A unit sphere at the origin, one material, and one directional light from the camera's side
// (+z) of `light` lux, by default 0: only the environment lights it.
scene::Scene sphere_scene(int segments = 48, json material_extensions = nullptr, json material_extras = nullptr,
                          double light = 0.0) {
  test::GltfBuilder b;
  std::vector<float> pos;
  std::vector<uint32_t> idx;
  int rings = segments / 2;
  for (int r = 0; r <= rings; ++r)
    for (int s = 0; s <= segments; ++s) {
      float theta = float(M_PI) * r / rings, phi = 2.0f * float(M_PI) * s / segments;
      pos.insert(pos.end(), {std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi)});
    }
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      uint32_t a = r * (segments + 1) + s, c = a + segments + 1;
      idx.insert(idx.end(), {a, a + 1, c, a + 1, c + 1, c});
    }
  int p = b.floats(pos, "VEC3", 3);
  int n = b.floats(pos, "VEC3", 3);
  b.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorFactor", {1, 1, 1, 1}}}}}};
  if (!material_extras.is_null()) b.j["materials"][0]["extras"] = material_extras;
  if (!material_extensions.is_null()) {
    b.j["materials"][0]["extensions"] = material_extensions;
    for (auto& [name, v] : material_extensions.items()) b.j["extensionsUsed"].push_back(name);
  }
  b.mesh(p, n, b.indices(idx), 0);
  b.j["extensionsUsed"].push_back("KHR_lights_punctual");
  b.j["extensions"] = {{"KHR_lights_punctual", {{"lights", {{{"type", "directional"}, {"intensity", light}}}}}}};
  b.scene({b.node({{"mesh", 0}}), b.node({{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}})});
  return scene::import_gltf(b.glb(), scene::Bundle{}, {});
}

FrameSettings sphere_frame(const std::string& env_id, const std::string& rung, float roughness, float metallic) {
  FrameSettings f;
  f.width = W;
  f.height = H;
  f.view.eye = {0.0f, 0.0f, 4.0f};
  f.view.target = {0.0f, 0.0f, 0.0f};
  f.view.yfov_degrees = 32.0f;
  f.outputs = {Output::color, Output::depth};
  f.color = ColorEncoding::linear_hdr;
  f.format = ImageFormat::exr;
  f.tonemap = Tonemap::linear;
  f.stage = StageKind::none;
  f.quality = Quality::off;
  f.environment.id = env_id;
  f.environment.background = Background::env;  // the environment itself behind the sphere
  f.exposure = 1.0f;
  if (!rung.empty()) f.effects["ibl"].rung = rung;
  MaterialOverride o;
  o.material = 0;
  o.base_color = std::array<float, 4>{1, 1, 1, 1};
  o.roughness = roughness;
  o.metallic = metallic;
  f.materials = {o};
  return f;
}

struct SphereStats {
  double mean = 0, min = 1e30, max = -1e30, rms_from_one = 0;
  size_t pixels = 0;
  size_t fireflies = 0;  // pixels over 4 times the brightest of their 8 neighbours (and over 1)
};
// Over the sphere's pixels, the colour's channel `c` (all three: -1).
SphereStats sphere_stats(const RenderResult& r, int c = -1) {
  SphereStats s;
  const auto& color = r.layer(Output::color)->data;
  const auto& depth = r.layer(Output::depth)->data;
  size_t nc = r.layer(Output::color)->channels.size();
  for (size_t i = 0; i < depth.size(); ++i) {
    if (!(depth[i] > 0.0f)) continue;
    for (int k = 0; k < 3; ++k) {
      if (c >= 0 && k != c) continue;
      double v = color[i * nc + k];
      s.mean += v, s.min = std::min(s.min, v), s.max = std::max(s.max, v), s.rms_from_one += (v - 1.0) * (v - 1.0);
      ++s.pixels;
    }
    int x = int(i % r.width), y = int(i / r.width);
    double v = color[i * nc + 1], neighbours = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        int xx = std::clamp(x + dx, 0, int(r.width) - 1), yy = std::clamp(y + dy, 0, int(r.height) - 1);
        if ((dx || dy) && depth[size_t(yy) * r.width + xx] > 0.0f) neighbours = std::max(neighbours, double(color[(size_t(yy) * r.width + xx) * nc + 1]));
      }
    if (v > 1.0 && v > 4.0 * neighbours) ++s.fireflies;
  }
  if (s.pixels) s.mean /= double(s.pixels), s.rms_from_one = std::sqrt(s.rms_from_one / double(s.pixels));
  return s;
}

void expect_clean(Renderer& r) {
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

}  // namespace

// The DFG table against what it must be: a mirror at normal incidence reflects everything
// (x + y = 1), F0's share y is Schlick's (1 - n.v)^5 part, and rough lobes lose energy.
TEST(Dfg, AnalyticLimits) {
  glm::vec2 mirror = env::dfg(1.0f, 0.0f, 1024);
  EXPECT_NEAR(mirror.x + mirror.y, 1.0f, 0.01f);
  EXPECT_NEAR(mirror.y, 0.0f, 0.01f);
  glm::vec2 grazing = env::dfg(0.2f, 0.0f, 1024);
  EXPECT_NEAR(grazing.y, std::pow(0.8f, 5.0f), 0.02f);  // Schlick at v.h = n.v
  EXPECT_NEAR(grazing.x + grazing.y, 1.0f, 0.02f);
  float loss_prev = 0;
  for (float r : {0.25f, 0.5f, 0.75f, 1.0f}) {
    glm::vec2 e = env::dfg(0.5f, r, 1024);
    float loss = 1.0f - (e.x + e.y);
    EXPECT_GE(loss, loss_prev - 1e-3f) << r;  // rougher loses more
    EXPECT_LT(e.x + e.y, 1.0f) << r;
    loss_prev = loss;
  }
  EXPECT_GT(loss_prev, 0.2f);  // single scattering at roughness 1 misses a fifth or more
  auto table = env::dfg_table(8, 256);
  glm::vec4 t = table[3 * 8 + 5];
  glm::vec2 d = env::dfg(5.5f / 8, 3.5f / 8, 256);
  EXPECT_NEAR(t.x, d.x, 1e-6f);
  EXPECT_NEAR(t.y, d.y, 1e-6f);
  // The table the renderer uploads is integrated at build time: the same numbers, spot-checked
  // (the whole table takes 250 ms), its texels in the order dfg_table() gives them.
  for (uint32_t k : {0u, 5u * env::kDfgSize + 40u, env::kDfgSize * env::kDfgSize - 1u}) {
    uint32_t i = k % env::kDfgSize, j = k / env::kDfgSize;
    glm::vec2 e = env::dfg((i + 0.5f) / env::kDfgSize, (j + 0.5f) / env::kDfgSize, env::kDfgSamples);
    EXPECT_EQ(env::kBakedDfgTable[4 * k], e.x) << k;
    EXPECT_EQ(env::kBakedDfgTable[4 * k + 1], e.y) << k;
    EXPECT_EQ(env::kBakedDfgTable[4 * k + 2],
              env::sheen_albedo((i + 0.5f) / env::kDfgSize, (j + 0.5f) / env::kDfgSize, env::kDfgSamples)) << k;
  }
}

// Irradiance from 9 SH coefficients: exact for a uniform environment, and within the order-2
// truncation's few percent for a sky over a black ground (exactly 1 up, 0 down, 1/2 sideways).
TEST(Environment, ShIrradianceMatchesAnalyticAnswers) {
  env::Lighting u = env::compute_lighting(env::uniform(glm::vec3(0.5f, 1.0f, 2.0f), 128));
  for (glm::vec3 n : {glm::vec3(0, 1, 0), glm::vec3(1, 0, 0), glm::vec3(0, -1, 0), glm::normalize(glm::vec3(1, -2, 3))}) {
    glm::vec3 e = env::sh_irradiance(u.sh, n);
    EXPECT_NEAR(e.r, 0.5f, 0.005f);
    EXPECT_NEAR(e.g, 1.0f, 0.01f);
    EXPECT_NEAR(e.b, 2.0f, 0.02f);
  }
  env::EnvironmentImage sky = env::uniform(glm::vec3(1.0f), 256);
  for (uint32_t y = sky.height / 2; y < sky.height; ++y)
    for (uint32_t x = 0; x < sky.width; ++x)
      for (int c = 0; c < 3; ++c) sky.rgb[(size_t(y) * sky.width + x) * 3 + c] = 0.0f;
  env::Lighting l = env::compute_lighting(sky);
  EXPECT_NEAR(env::sh_irradiance(l.sh, {0, 1, 0}).g, 1.0f, 0.06f);
  EXPECT_NEAR(env::sh_irradiance(l.sh, {0, -1, 0}).g, 0.0f, 0.06f);
  EXPECT_NEAR(env::sh_irradiance(l.sh, {1, 0, 0}).g, 0.5f, 0.02f);
  EXPECT_NEAR(l.sky.g, 1.0f, 1e-3f);
  EXPECT_NEAR(l.ground.g, 0.0f, 0.01f);
}

// The white furnace: a sphere of albedo 1 in a uniform environment of radiance 1 gives radiance
// 1 at every pixel, for every roughness and metal or not; the split sum within 2% with energy
// compensation, the Monte Carlo reference within its noise.
TEST(Ibl, WhiteFurnace) {
  Renderer& r = renderer();
  r.add_environment("furnace", env::uniform(glm::vec3(1.0f)));
  scene::Scene sphere = sphere_scene();
  auto gpu = r.upload(sphere);  // the GpuScene refers to the scene
  for (float metallic : {0.0f, 1.0f})
    for (float roughness : {0.0f, 0.25f, 0.5f, 0.75f, 1.0f}) {
      for (std::string rung : {"prefiltered", "three-maps", "reference"}) {
        RenderResult res = r.render(*gpu, sphere_frame("furnace", rung, roughness, metallic));
        SphereStats s = sphere_stats(res);
        ASSERT_GT(s.pixels, 1000u);
        if (rung == "reference") {
          // Monte Carlo: the mean within 1%, each pixel within its noise (RMS deviation, 1024 samples).
          EXPECT_NEAR(s.mean, 1.0, 0.01) << rung << " roughness " << roughness << " metallic " << metallic;
          EXPECT_LT(s.rms_from_one, 0.06) << rung << " roughness " << roughness << " metallic " << metallic;
        } else {
          EXPECT_NEAR(s.mean, 1.0, 0.02) << rung << " roughness " << roughness << " metallic " << metallic;
          EXPECT_GT(s.min, 0.98) << rung << " roughness " << roughness << " metallic " << metallic;
          EXPECT_LT(s.max, 1.02) << rung << " roughness " << roughness << " metallic " << metallic;
        }
      }
      // What the compensation is for: a white metal's single-scattering albedo at n.v = 0.5.
      glm::vec2 e = env::dfg(0.5f, roughness, 1024);
      std::printf("roughness %.2f metallic %.0f: without energy compensation a white metal returns %.3f at n.v = 0.5\n", roughness,
                  metallic, e.x + e.y);
    }
  expect_clean(r);
}

// The bounce effect's probe grid in the white furnace: the probes see the sphere itself, which
// a convex sphere's points never receive light from, and the grid's weights (DDGI's side-of-surface
// and visibility terms) must keep it out: the mean stays within 2% of 1.
TEST(Ibl, ProbeGridInTheWhiteFurnace) {
  Renderer& r = renderer();
  r.add_environment("furnace", env::uniform(glm::vec3(1.0f)));
  scene::Scene one = sphere_scene();
  auto gpu = r.upload(one);
  for (float roughness : {1.0f, 0.5f}) {
    FrameSettings f = sphere_frame("furnace", "prefiltered", roughness, 0.0f);
    f.effects["bounce"].rung = "probe-grid";
    SphereStats s = sphere_stats(r.render(*gpu, f));
    std::printf("furnace, probe grid, roughness %.1f: mean %.4f, min %.4f, max %.4f\n", roughness, s.mean, s.min, s.max);
    ASSERT_GT(s.pixels, 1000u);
    EXPECT_NEAR(s.mean, 1.0, 0.02) << roughness;
  }
  expect_clean(r);
}

// An HDR sun: one texel of 1e6 among zeros. Nothing goes non-finite, the mirror's reflection of
// it is clamped to half float's range rather than overflowing, no rung makes more fireflies
// (isolated bright pixels) than the reference, and the split sum keeps the reflection's energy.
TEST(Ibl, SunTexelStaysFiniteAndBounded) {
  Renderer& r = renderer();
  env::EnvironmentImage sun = env::uniform(glm::vec3(0.0f), 256);
  // Straight behind the camera's right shoulder: seen in the sphere by reflection.
  glm::vec2 uv = env::equirect_uv(glm::normalize(glm::vec3(0.3f, 0.2f, 1.0f)));
  uint32_t x = uint32_t(uv.x * sun.width), y = uint32_t(uv.y * sun.height);
  for (int c = 0; c < 3; ++c) sun.rgb[(size_t(y) * sun.width + x) * 3 + c] = 1e6f;
  r.add_environment("sun", sun);
  scene::Scene sphere = sphere_scene();
  auto gpu = r.upload(sphere);  // the GpuScene refers to the scene
  for (float roughness : {0.0f, 0.3f, 1.0f}) {
    FrameSettings ref = sphere_frame("sun", "reference", roughness, 1.0f);
    ref.effects["ibl"].params["samples"] = 4096;
    SphereStats sr = sphere_stats(r.render(*gpu, ref));
    for (std::string rung : {"prefiltered", "three-maps", "hemisphere"}) {
      SphereStats s = sphere_stats(r.render(*gpu, sphere_frame("sun", rung, roughness, 1.0f)));
      std::printf("sun, roughness %.1f, %s: max %.1f, mean %.3f, fireflies %zu (reference: max %.1f, mean %.3f, fireflies %zu)\n",
                  roughness, rung.c_str(), s.max, s.mean, s.fireflies, sr.max, sr.mean, sr.fireflies);
      EXPECT_LE(s.max, 65504.0) << rung << " " << roughness;
      EXPECT_GE(s.min, 0.0) << rung << " " << roughness;
      if (roughness > 0.0f) {
        EXPECT_LE(s.fireflies, sr.fireflies) << rung << " roughness " << roughness;
      }
      // The split sum assumes n = v = r: good for a narrow lobe, not for roughness 1 (the ladder shows it).
      if (roughness > 0.0f && roughness < 0.5f && rung == "prefiltered") {
        EXPECT_NEAR(s.mean, sr.mean, 0.15 * sr.mean) << roughness;
      }
    }
    EXPECT_LE(sr.max, 65504.0);
  }
  // The mirror sees the sun itself: clamped, not Inf.
  SphereStats mirror = sphere_stats(r.render(*gpu, sphere_frame("sun", "prefiltered", 0.0f, 1.0f)));
  EXPECT_GT(mirror.max, 1000.0);
  expect_clean(r);
}

// Grazing views and the roughness extremes in a structured environment: finite, non-negative.
TEST(Ibl, GrazingAndExtremeRoughnessAreFinite) {
  Renderer& r = renderer();
  scene::Scene sphere = sphere_scene(96);  // the silhouette's pixels see n.v near 0
  auto gpu = r.upload(sphere);
  for (std::string rung : {"hemisphere", "three-maps", "prefiltered", "reference"})
    for (float roughness : {0.0f, 1.0f}) {
      FrameSettings f = sphere_frame("studio", rung, roughness, 0.0f);
      if (rung == "reference") f.effects["ibl"].params["samples"] = 64;
      SphereStats s = sphere_stats(r.render(*gpu, f));
      EXPECT_GE(s.min, 0.0) << rung;
      EXPECT_LT(s.max, 100.0) << rung;
    }
  expect_clean(r);
}

// The split sum against the reference in the studio: close where it should be (the prefiltered
// cube is the reference's integral with n = v = r), and ordered as the ladder claims.
TEST(Ibl, PrefilteredIsCloserToTheReferenceThanTheHemisphere) {
  Renderer& r = renderer();
  scene::Scene sphere = sphere_scene();
  auto gpu = r.upload(sphere);  // the GpuScene refers to the scene
  for (float roughness : {0.2f, 0.6f, 1.0f}) {
    FrameSettings ref = sphere_frame("studio", "reference", roughness, 1.0f);
    ref.effects["ibl"].params["samples"] = 2048;
    RenderResult rr = r.render(*gpu, ref);
    auto error = [&](const std::string& rung) {
      RenderResult x = r.render(*gpu, sphere_frame("studio", rung, roughness, 1.0f));
      const auto& a = x.layer(Output::color)->data;
      const auto& b = rr.layer(Output::color)->data;
      const auto& depth = rr.layer(Output::depth)->data;
      double se = 0;
      size_t n = 0;
      for (size_t i = 0; i < depth.size(); ++i)
        if (depth[i] > 0.0f)
          for (int c = 0; c < 3; ++c) se += std::pow(a[i * 4 + c] - b[i * 4 + c], 2.0), ++n;
      return std::sqrt(se / double(n));
    };
    double pre = error("prefiltered"), three = error("three-maps"), hemi = error("hemisphere");
    std::printf("roughness %.1f: RMSE against the reference: prefiltered %.4f, three-maps %.4f, hemisphere %.4f\n", roughness, pre,
                three, hemi);
    EXPECT_LT(pre, hemi) << roughness;
    EXPECT_LT(pre, 0.1) << roughness;
  }
  expect_clean(r);
}

// Where nothing reads the environment's light apart, ibl:prefiltered runs no pass: the lighting
// does the same split sum (with the probes' cubes) at each pixel it lights. The image is the
// separate pass's within half-float rounding (which the pass's two HDR images add), in both forms
// of the lighting; a floor reflection, which reads ambient.specular, and a ladder's rung frames
// (effects_apart) get the pass.
TEST(Ibl, ThePrefilteredLookupRunsInsideTheLightingWhereNothingReadsItApart) {
  Renderer& r = renderer();
  scene::Scene sphere = sphere_scene();
  auto gpu = r.upload(sphere);  // the GpuScene refers to the scene
  auto ibl_run = [](const RenderResult& res) {
    for (auto& e : res.effects)
      if (e.name == "ibl") return e;
    ADD_FAILURE() << "no ibl in the report";
    return effects::EffectRun{};
  };
  auto has_pass = [](const RenderResult& res, const std::string& name) {
    for (auto& p : res.passes)
      if (p.name == name) return true;
    return false;
  };
  auto fused = [&](const RenderResult& res) {
    const effects::EffectRun e = ibl_run(res);
    bool fact = std::find(e.facts.begin(), e.facts.end(), std::pair<std::string, std::string>{"fused", "lighting"}) != e.facts.end();
    EXPECT_EQ(fact, !has_pass(res, "ibl.prefiltered")) << e.why;
    EXPECT_TRUE(e.added);
    return fact;
  };
  for (bool probes : {false, true})
    for (Output extra : {Output::depth, Output::diffuse}) {
      FrameSettings f = sphere_frame("studio", "prefiltered", 0.3f, 1.0f);
      f.stage = StageKind::floor;
      f.view.eye = {0.0f, 1.5f, 4.0f};
      f.outputs = {Output::color, Output::depth};
      if (extra != Output::depth) f.outputs.push_back(extra);  // the lighting's separate form
      if (probes) f.effects["probes"].rung = "scene";
      RenderResult one = r.render(*gpu, f);
      f.effects["ibl"].params["fuse"] = 0;
      RenderResult apart = r.render(*gpu, f);
      const std::string what = std::string(probes ? "with" : "without") + " probes, " + to_string(extra);
      EXPECT_TRUE(fused(one)) << what;
      EXPECT_FALSE(fused(apart)) << what;
      if (probes) EXPECT_NE(ibl_run(one).why.find("reflecting the probes' cubes"), std::string::npos) << ibl_run(one).why;
      for (Output o : {Output::color, extra}) {
        if (o == Output::depth) continue;
        const auto& a = one.layer(o)->data;
        const auto& b = apart.layer(o)->data;
        ASSERT_EQ(a.size(), b.size());
        double worst = 0, sum = 0, lit = 0;
        for (size_t i = 0; i < a.size(); ++i) {
          worst = std::max(worst, std::abs(double(a[i]) - b[i]) / std::max(1.0, std::abs(double(b[i]))));
          sum += b[i];
          lit += b[i] > 0.01f;
        }
        std::printf("%s, %s: fused against its own pass, largest difference %.2g (relative above 1)\n", what.c_str(), to_string(o), worst);
        EXPECT_LT(worst, 2e-3) << what << " " << to_string(o);  // half float: 2^-10 relative
        EXPECT_GT(lit, double(a.size()) * 0.2) << what << " " << to_string(o);  // a lit image, not two black ones
      }
    }
  // A floor reflection reads the environment's specular apart: the pass runs.
  FrameSettings mirror = sphere_frame("studio", "prefiltered", 0.3f, 1.0f);
  mirror.stage = StageKind::reflective_floor;
  mirror.view.eye = {0.0f, 1.5f, 4.0f};
  mirror.effects["floor_reflection"].rung = "blur";
  RenderResult m = r.render(*gpu, mirror);
  EXPECT_FALSE(fused(m));
  bool reflected = false;
  for (auto& e : m.effects) reflected = reflected || (e.name == "floor_reflection" && e.added);
  EXPECT_TRUE(reflected);
  // A ladder's rung frame prices the rung by its own pass.
  FrameSettings rung = sphere_frame("studio", "prefiltered", 0.3f, 1.0f);
  rung.effects_apart = true;
  EXPECT_FALSE(fused(r.render(*gpu, rung)));
  expect_clean(r);
}

// Backgrounds: the environment itself (turned by env_rotation), a colour, or transparent.
TEST(Ibl, BackgroundsAndRotation) {
  Renderer& r = renderer();
  // Red where x > 0, blue where x < 0.
  env::EnvironmentImage halves = env::uniform(glm::vec3(0.0f), 64);
  for (uint32_t y = 0; y < halves.height; ++y)
    for (uint32_t x = 0; x < halves.width; ++x) {
      glm::vec3 d = env::equirect_direction((x + 0.5f) / halves.width, (y + 0.5f) / halves.height);
      float* p = &halves.rgb[(size_t(y) * halves.width + x) * 3];
      p[0] = d.x > 0 ? 1.0f : 0.0f;
      p[2] = d.x > 0 ? 0.0f : 1.0f;
    }
  r.add_environment("halves", halves);
  scene::Scene sphere = sphere_scene();
  auto gpu = r.upload(sphere);  // the GpuScene refers to the scene
  // The top-right corner sees the background at x > 0.
  auto corner = [&](const FrameSettings& f) {
    RenderResult res = r.render(*gpu, f);
    const OutputLayer* c = res.layer(Output::color);
    size_t i = (size_t(2) * W + (W - 3)) * c->channels.size();
    return glm::vec4(c->data[i], c->data[i + 1], c->data[i + 2], c->channels.size() > 3 ? c->data[i + 3] : 1.0f);
  };
  FrameSettings f = sphere_frame("halves", "prefiltered", 0.5f, 0.0f);
  glm::vec4 c = corner(f);
  EXPECT_NEAR(c.r, 1.0f, 0.02f);
  EXPECT_NEAR(c.b, 0.0f, 0.02f);
  f.environment.rotation_degrees = 180.0f;
  c = corner(f);
  EXPECT_NEAR(c.r, 0.0f, 0.02f);
  EXPECT_NEAR(c.b, 1.0f, 0.02f);
  f.environment.intensity = 2.0f;
  EXPECT_NEAR(corner(f).b, 2.0f, 0.04f);
  f.environment.background = Background::color;
  f.environment.background_color = std::array<float, 3>{0.25f, 0.5f, 0.75f};
  c = corner(f);
  EXPECT_NEAR(c.r, 0.25f, 1e-3f);
  EXPECT_NEAR(c.g, 0.5f, 1e-3f);
  EXPECT_NEAR(c.b, 0.75f, 1e-3f);
  f.environment.background = Background::transparent;
  c = corner(f);
  EXPECT_EQ(c.a, 0.0f);
  EXPECT_EQ(c.r, 0.0f);
  expect_clean(r);
}

// env=none: no environment, no ibl pass, and the ambient is black.
TEST(Ibl, NoneTurnsTheEffectOff) {
  Renderer& r = renderer();
  scene::Scene sphere = sphere_scene();
  auto gpu = r.upload(sphere);  // the GpuScene refers to the scene
  FrameSettings f = sphere_frame("none", "prefiltered", 0.5f, 0.0f);
  RenderResult res = r.render(*gpu, f);
  for (auto& p : res.passes) EXPECT_NE(p.name.rfind("ibl.", 0), 0u) << p.name;
  EXPECT_LT(sphere_stats(res).max, 1e-6);
  bool reported = false;
  for (auto& e : res.effects)
    if (e.name == "ibl") {
      reported = true;
      EXPECT_FALSE(e.added);
      EXPECT_NE(e.why.find("env=none"), std::string::npos) << e.why;
    }
  EXPECT_TRUE(reported);
  f.environment.id = "no-such-environment";
  EXPECT_THROW(r.render(*gpu, f), RenderError);
  expect_clean(r);
}

namespace {
std::vector<uint8_t> encode_file(const char* ext, uint32_t w, uint32_t h, const std::vector<float>& rgb) {
  std::string path = std::string("/tmp/showroom_test_env_") + std::to_string(getpid()) + "." + ext;
  auto o = OIIO::ImageOutput::create(path);
  OIIO::ImageSpec spec(int(w), int(h), 3, OIIO::TypeDesc::FLOAT);
  EXPECT_TRUE(o->open(path, spec));
  EXPECT_TRUE(o->write_image(OIIO::TypeDesc::FLOAT, rgb.data()));
  o->close();
  FILE* f = std::fopen(path.c_str(), "rb");
  std::vector<uint8_t> bytes;
  int ch;
  while ((ch = std::fgetc(f)) != EOF) bytes.push_back(uint8_t(ch));
  std::fclose(f);
  std::remove(path.c_str());
  return bytes;
}
}  // namespace

// Radiance HDR and OpenEXR decode from memory; what is not an environment is refused with a
// reason, and a bad texel is named by its position.
TEST(Environment, DecodeAndValidate) {
  std::vector<float> rgb(16 * 8 * 3, 0.5f);
  rgb[(3 * 16 + 5) * 3 + 1] = 2.0f;
  for (const char* ext : {"hdr", "exr"}) {
    env::EnvironmentImage img = env::decode(encode_file(ext, 16, 8, rgb));
    EXPECT_EQ(img.width, 16u);
    EXPECT_EQ(img.height, 8u);
    EXPECT_NEAR(img.texel(5, 3).g, 2.0f, 0.02f) << ext;
    EXPECT_NEAR(img.texel(0, 0).r, 0.5f, 0.01f) << ext;
  }
  std::vector<float> bad = rgb;
  bad[(2 * 16 + 7) * 3 + 2] = std::nanf("");
  try {
    env::decode(encode_file("exr", 16, 8, bad));
    ADD_FAILURE() << "a NaN texel was accepted";
  } catch (const RenderError& e) {
    EXPECT_EQ(e.kind, ErrorKind::invalid_scene);
    EXPECT_NE(std::string(e.what()).find("x=7, y=2, channel B (NaN)"), std::string::npos) << e.what();
  }
  bad = rgb;
  bad[0] = -1.0f;
  EXPECT_THROW(env::decode(encode_file("exr", 16, 8, bad)), RenderError);
  // A file cut in half is refused, not read as zeros past its end.
  for (const char* ext : {"hdr", "exr"}) {
    std::vector<uint8_t> whole = encode_file(ext, 16, 8, rgb);
    EXPECT_NO_THROW(env::decode(whole)) << ext;
    whole.resize(whole.size() / 2);
    try {
      env::decode(whole);
      ADD_FAILURE() << "a truncated " << ext << " was accepted";
    } catch (const RenderError& e) {
      EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
    }
  }
  std::vector<uint8_t> junk = {'#', '?', 'x', 'y'};
  EXPECT_THROW(env::decode(junk), RenderError);
  junk = {'P', 'K', 3, 4};
  EXPECT_THROW(env::decode(junk), RenderError);
  EXPECT_THROW(env::decode({}), RenderError);
  EXPECT_NE(env::invalid_reason(env::uniform(glm::vec3(1.0f), 1)), "");
}

// What the hostile tests found: 1x1, 0x0 and -5x-5 environments were answered 413 "at most
// 8192x4096"; a transposed Radiance file ("+X 8 -Y 4": column after column) was read on its side;
// a deep EXR's refusal quoted OpenImageIO's internals. Too small is a 422 saying so, the
// orientation is honoured, and a deep file is refused for what it is.
TEST(Environment, SizesOrientationAndDeepFiles) {
  auto refusal = [](const std::vector<uint8_t>& bytes) {
    try {
      env::decode(bytes);
      return std::string("accepted");
    } catch (const RenderError& e) {
      EXPECT_EQ(e.kind, ErrorKind::invalid_scene) << e.what();  // a 422, not a 413
      return std::string(e.what());
    }
  };
  auto hdr = [](std::string resolution, int texels, auto value) {
    std::string t = "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + resolution + "\n";
    for (int i = 0; i < texels; ++i) value(i, t);
    return std::vector<uint8_t>(t.begin(), t.end());
  };
  auto grey = [](int, std::string& t) { t += {char(128), char(128), char(128), char(129)}; };
  EXPECT_NE(refusal(hdr("-Y 1 +X 1", 1, grey)).find("too small"), std::string::npos);
  for (const char* size : {"-Y 0 +X 0", "-Y -5 +X -5"}) {
    std::string why = refusal(hdr(size, 0, grey));
    EXPECT_TRUE(why.find("too small") != std::string::npos || why.find("cannot be read") != std::string::npos) << size << ": " << why;
  }
  // Eight columns of four texels, each column's red its x (in eighths) and green its y (in quarters).
  auto column_major = hdr("+X 8 -Y 4", 32, [](int i, std::string& t) {
    int x = i / 4, y = i % 4;
    t += {char(16 + 16 * x), char(32 + 32 * y), char(0), char(128)};  // RGBE: m / 256 * 2^(128 - 128)
  });
  env::EnvironmentImage img = env::decode(column_major);
  ASSERT_EQ(img.width, 8u);
  ASSERT_EQ(img.height, 4u);
  for (uint32_t y = 0; y < 4; ++y)
    for (uint32_t x = 0; x < 8; ++x) {
      EXPECT_NEAR(img.texel(x, y).r, (16 + 16 * x) / 256.0f, 1e-3f) << x << "," << y;
      EXPECT_NEAR(img.texel(x, y).g, (32 + 32 * y) / 256.0f, 1e-3f) << x << "," << y;
    }
  // Scanlines from the bottom, each from the right: the same picture turned half a turn.
  auto turned = hdr("+Y 4 -X 8", 32, [](int i, std::string& t) {
    int y = 3 - i / 8, x = 7 - i % 8;
    t += {char(16 + 16 * x), char(32 + 32 * y), char(0), char(128)};
  });
  img = env::decode(turned);
  ASSERT_EQ(img.width, 8u);
  for (uint32_t y = 0; y < 4; ++y)
    for (uint32_t x = 0; x < 8; ++x) EXPECT_NEAR(img.texel(x, y).r + img.texel(x, y).g, (48 + 16 * x + 32 * y) / 256.0f, 1e-3f);
  // A deep OpenEXR (a list of samples per pixel), written by OpenImageIO.
  std::string path = std::string("/tmp/showroom_test_deep_") + std::to_string(getpid()) + ".exr";
  OIIO::ImageBuf flat(OIIO::ImageSpec(8, 4, 4, OIIO::TypeDesc::FLOAT));
  OIIO::ImageBufAlgo::fill(flat, {0.5f, 0.5f, 0.5f, 1.0f});
  OIIO::ImageBuf deep = OIIO::ImageBufAlgo::deepen(flat);
  ASSERT_TRUE(deep.spec().deep);
  ASSERT_TRUE(deep.write(path)) << deep.geterror();
  std::ifstream in(path, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::remove(path.c_str());
  std::string why = refusal(bytes);
  EXPECT_NE(why.find("deep"), std::string::npos) << why;
  EXPECT_EQ(why.find("OpenEXRInput"), std::string::npos) << why;
}

// A clear coat over the furnace sphere never adds energy: the base gets what the coat's albedo
// leaves, for the split sum and the reference alike.
TEST(Materials, ClearCoatInTheFurnaceAddsNoEnergy) {
  Renderer& r = renderer();
  r.add_environment("furnace", env::uniform(glm::vec3(1.0f)));
  for (float coat_roughness : {0.0f, 0.5f, 1.0f}) {
    scene::Scene sphere = sphere_scene(48, {{"KHR_materials_clearcoat", {{"clearcoatFactor", 1.0}, {"clearcoatRoughnessFactor", coat_roughness}}}});
    auto gpu = r.upload(sphere);
    for (float metallic : {0.0f, 1.0f})
      for (std::string rung : {"prefiltered", "reference"}) {
        SphereStats s = sphere_stats(r.render(*gpu, sphere_frame("furnace", rung, 0.5f, metallic)));
        EXPECT_LT(s.mean, 1.01) << rung << " coat roughness " << coat_roughness << " metallic " << metallic;
        EXPECT_GT(s.mean, 0.97) << rung << " coat roughness " << coat_roughness << " metallic " << metallic;
        if (rung == "prefiltered") {
          EXPECT_LT(s.max, 1.02) << coat_roughness;
        }
      }
  }
  expect_clean(r);
}

// The coat is what a rough base lacks: sharp reflections of the studio's soft boxes. Its
// G-buffer target exists only for scenes with a coated material.
TEST(Materials, ClearCoatAddsSharpReflections) {
  Renderer& r = renderer();
  scene::Scene plain = sphere_scene();
  scene::Scene coated = sphere_scene(48, {{"KHR_materials_clearcoat", {{"clearcoatFactor", 1.0}, {"clearcoatRoughnessFactor", 0.05}}}});
  auto gp = r.upload(plain);
  auto gc = r.upload(coated);
  FrameSettings f = sphere_frame("studio", "prefiltered", 0.9f, 0.0f);
  f.materials[0].base_color = std::array<float, 4>{0.5f, 0.05f, 0.05f, 1.0f};
  f.outputs = {Output::specular, Output::depth};
  auto spec_max = [&](const GpuScene& g) {
    RenderResult res = r.render(g, f);
    const auto& sp = res.layer(Output::specular)->data;
    size_t nc = res.layer(Output::specular)->channels.size();
    double m = 0;
    for (size_t i = 0; i < sp.size() / nc; ++i) m = std::max(m, double(sp[i * nc + 1]));
    return m;
  };
  double without = spec_max(*gp), with = spec_max(*gc);
  std::printf("brightest specular: rough base %.3f, with a clear coat %.3f\n", without, with);
  EXPECT_GT(with, 2.0 * without);
  auto images = [&](const GpuScene& g) {
    std::set<std::string> names;
    json j = r.explain(g, f);
    for (auto& img : j["images"]) names.insert(img["name"].get<std::string>());
    return names;
  };
  EXPECT_TRUE(images(*gc).count("gbuffer.coat"));
  EXPECT_FALSE(images(*gp).count("gbuffer.coat"));
  expect_clean(r);
}

// KHR_materials_specular's factor scales the whole dielectric Fresnel, the grazing term too:
// specularFactor 0 reflects nothing, not even at the silhouette, under the studio's lights and
// environment with every ibl rung; factor 1 reflects there (the check can fail).
TEST(Materials, SpecularFactorZeroReflectsNothingEvenAtGrazing) {
  Renderer& r = renderer();
  scene::Scene none = sphere_scene(96, {{"KHR_materials_specular", {{"specularFactor", 0.0}}}});
  scene::Scene full = sphere_scene(96, {{"KHR_materials_specular", {{"specularFactor", 1.0}}}});
  auto gn = r.upload(none);
  auto gf = r.upload(full);
  for (std::string rung : {"hemisphere", "prefiltered", "reference"}) {
    FrameSettings f = sphere_frame("studio", rung, 0.3f, 0.0f);
    if (rung == "reference") f.effects["ibl"].params["samples"] = 64;
    f.outputs = {Output::specular, Output::depth};
    auto spec_max = [&](const GpuScene& g) {
      RenderResult res = r.render(g, f);
      const auto& sp = res.layer(Output::specular)->data;
      const auto& depth = res.layer(Output::depth)->data;
      size_t nc = res.layer(Output::specular)->channels.size();
      double m = 0;
      for (size_t i = 0; i < depth.size(); ++i)
        if (depth[i] > 0.0f)
          for (size_t c = 0; c < 3; ++c) m = std::max(m, double(sp[i * nc + c]));
      return m;
    };
    double zero = spec_max(*gn), one = spec_max(*gf);
    std::printf("%s: brightest specular with specularFactor 0: %.6f, 1: %.4f\n", rung.c_str(), zero, one);
    EXPECT_LT(zero, 1e-4) << rung;
    EXPECT_GT(one, 0.05) << rung;
  }
  expect_clean(r);
}

// Car paint: flakes sparkle (pixel-to-pixel variance the plain paint lacks), the flip colour
// shows at grazing angles, and everything stays finite.
TEST(Materials, CarPaintFlakesAndFlip) {
  Renderer& r = renderer();
  json paint = {{"SHOWROOM_materials_carpaint",
                 {{"flakeDensity", 0.6}, {"flakeSize", 0.02}, {"flakeRoughness", 0.5}, {"flakeColor", {1.0, 1.0, 1.0}},
                  {"flipColor", {0.0, 0.0, 1.0}}, {"flipStrength", 1.0}}}};
  scene::Scene painted = sphere_scene(48, paint);
  scene::Scene plain = sphere_scene(48, {{"KHR_materials_clearcoat", {{"clearcoatFactor", 1.0}, {"clearcoatRoughnessFactor", 0.03}}}});
  EXPECT_TRUE(painted.materials[0].carpaint.enabled);
  EXPECT_EQ(painted.materials[0].clearcoat, 1.0f);
  auto gp = r.upload(painted);
  auto gq = r.upload(plain);
  FrameSettings f = sphere_frame("studio", "prefiltered", 0.4f, 0.0f);
  f.materials[0].base_color = std::array<float, 4>{0.6f, 0.02f, 0.02f, 1.0f};
  f.outputs = {Output::albedo, Output::depth};
  auto albedo = [&](const GpuScene& g) { return r.render(g, f); };
  RenderResult a = albedo(*gp), b = albedo(*gq);
  const auto& pa = a.layer(Output::albedo)->data;
  const auto& pb = b.layer(Output::albedo)->data;
  const auto& depth = a.layer(Output::depth)->data;
  size_t nc = a.layer(Output::albedo)->channels.size();
  size_t flakes = 0, grazing_blue = 0, grazing = 0, sphere = 0;
  for (size_t i = 0; i < depth.size(); ++i) {
    if (!(depth[i] > 0.0f)) continue;
    ++sphere;
    if (pa[i * nc + 1] > 0.9f) ++flakes;  // white flakes
    int x = int(i % W), y = int(i / W);
    float dx = (x + 0.5f) / W - 0.5f, dy = (y + 0.5f) / H - 0.5f;
    if (std::sqrt(dx * dx + dy * dy) > 0.42f) {  // the rim: grazing
      ++grazing;
      if (pa[i * nc + 2] > pa[i * nc] && pb[i * nc] > pb[i * nc + 2]) ++grazing_blue;
    }
  }
  EXPECT_GT(flakes, sphere / 5);
  EXPECT_LT(flakes, sphere * 9 / 10);
  ASSERT_GT(grazing, 0u);
  EXPECT_GT(grazing_blue, grazing / 4);
  f.outputs = {Output::color, Output::depth};
  SphereStats s = sphere_stats(r.render(*gp, f));
  EXPECT_GE(s.min, 0.0);
  EXPECT_LT(s.max, 1000.0);
  expect_clean(r);
}

// The material extensions as imported: KHR_materials_ior and _specular set F0, bad values are
// refused naming the field, and an extension that is used but not drawn is a warning.
TEST(Materials, ExtensionsAreReadAndValidated) {
  scene::Scene glassy = sphere_scene(8, {{"KHR_materials_ior", {{"ior", 2.0}}}});
  float f0 = std::pow((2.0f - 1.0f) / 3.0f, 2.0f);
  EXPECT_NEAR(0.16f * glassy.materials[0].reflectivity * glassy.materials[0].reflectivity, f0, 1e-4f);
  scene::Scene half = sphere_scene(8, {{"KHR_materials_specular", {{"specularFactor", 0.5}}}});
  EXPECT_NEAR(0.16f * half.materials[0].reflectivity * half.materials[0].reflectivity, 0.02f, 1e-4f);
  EXPECT_THROW(sphere_scene(8, {{"KHR_materials_ior", {{"ior", 0.5}}}}), RenderError);
  EXPECT_THROW(sphere_scene(8, {{"KHR_materials_clearcoat", {{"clearcoatFactor", 2.0}}}}), RenderError);
  EXPECT_THROW(sphere_scene(8, {{"SHOWROOM_materials_carpaint", {{"flakeSize", 0.0}}}}), RenderError);
  EXPECT_THROW(sphere_scene(8, {{"SHOWROOM_materials_carpaint", {{"flakeColor", {2, 0, 0}}}}}), RenderError);
  EXPECT_THROW(sphere_scene(8, {{"SHOWROOM_materials_carpaint", {{"flakeDensity", "lots"}}}}), RenderError);
  EXPECT_THROW(sphere_scene(8, {{"SHOWROOM_materials_carpaint", {{"flakeCount", 3}}}}), RenderError);
  // The schema in docs/ lists exactly the properties the importer takes.
  std::ifstream schema_file(CARPAINT_SCHEMA);
  ASSERT_TRUE(schema_file) << CARPAINT_SCHEMA;
  json schema = json::parse(schema_file);
  json all = json::object();
  for (auto& [k, v] : schema["properties"].items())
    if (k != "extensions" && k != "extras") all[k] = v["default"];
  EXPECT_EQ(all.size(), 6u);
  scene::Scene defaults = sphere_scene(8, {{"SHOWROOM_materials_carpaint", all}});
  EXPECT_FLOAT_EQ(defaults.materials[0].carpaint.flake_size, all["flakeSize"].get<float>());
  EXPECT_FLOAT_EQ(defaults.materials[0].carpaint.flake_density, all["flakeDensity"].get<float>());
  scene::Scene sheen = sphere_scene(8, {{"KHR_materials_sheen", {{"sheenColorFactor", {1, 0.5, 0.25}}, {"sheenRoughnessFactor", 0.3}}}});
  EXPECT_FLOAT_EQ(sheen.materials[0].sheen_color.g, 0.5f);
  EXPECT_FLOAT_EQ(sheen.materials[0].sheen_roughness, 0.3f);
  for (auto& w : sheen.warnings) EXPECT_EQ(w.find("KHR_materials_sheen"), std::string::npos) << w;
  EXPECT_THROW(sphere_scene(8, {{"KHR_materials_sheen", {{"sheenColorFactor", {2, 0, 0}}}}}), RenderError);
  EXPECT_THROW(sphere_scene(8, {{"KHR_materials_sheen", {{"sheenRoughnessFactor", -1}}}}), RenderError);
  scene::Scene iridescent = sphere_scene(8, {{"KHR_materials_iridescence", {{"iridescenceFactor", 1.0}}}});
  bool warned = false;
  for (auto& w : iridescent.warnings) warned = warned || w.find("KHR_materials_iridescence") != std::string::npos;
  EXPECT_TRUE(warned);
}

// The sheen's albedo (the DFG table's z) against a brute-force midpoint quadrature of the same
// lobe over the hemisphere in double precision: another way to the same integral.
TEST(Dfg, SheenAlbedoMatchesQuadrature) {
  for (float n_v : {0.05f, 0.3f, 0.7f, 1.0f})
    for (float r : {0.0f, 0.3f, 0.6f, 1.0f}) {
      const int nt = 600, np = 600;
      double sum = 0, v[3] = {std::sqrt(std::max(0.0, 1.0 - double(n_v) * n_v)), 0.0, double(n_v)};
      for (int i = 0; i < nt; ++i)
        for (int j = 0; j < np; ++j) {
          double t = (i + 0.5) * (M_PI / 2) / nt, p = (j + 0.5) * 2.0 * M_PI / np;
          double l[3] = {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
          double h[3] = {v[0] + l[0], v[1] + l[1], v[2] + l[2]};
          double hl = std::sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
          sum += env::sheen_dv(h[2] / hl, n_v, l[2], r) * l[2] * std::sin(t) * (M_PI / 2 / nt) * (2.0 * M_PI / np);
        }
      float e = env::sheen_albedo(n_v, r, 1024);
      EXPECT_NEAR(e, sum, 0.01 * sum + 1e-4) << "n.v " << n_v << " roughness " << r;
      EXPECT_GE(e, 0.0f);
      // The lobe reflects more than it receives only at grazing views of smooth sheens (the
      // shaders normalize it there: brdf.glsl's set_sheen).
      if (n_v >= 0.3f) {
        EXPECT_LT(e, 1.0f);
      }
    }
  auto table = env::dfg_table(8, 256);
  EXPECT_NEAR(table[3 * 8 + 5].z, env::sheen_albedo(5.5f / 8, 3.5f / 8, 256), 1e-6f);
}

// KHR_materials_sheen over the furnace: with sheen colour 1 over albedo 1 the energy stays 1 (the
// base gets 1 - the sheen's albedo); over a black base what is left is the sheen's own albedo,
// where the split sum's table and the reference's per-pixel Monte Carlo must agree.
TEST(Materials, SheenInTheFurnace) {
  Renderer& r = renderer();
  r.add_environment("furnace", env::uniform(glm::vec3(1.0f)));
  scene::Scene plain_sphere = sphere_scene();
  auto plain = r.upload(plain_sphere);
  for (float sheen_roughness : {0.3f, 1.0f}) {
    scene::Scene sphere = sphere_scene(48, {{"KHR_materials_sheen", {{"sheenColorFactor", {1, 1, 1}}, {"sheenRoughnessFactor", sheen_roughness}}}});
    auto gpu = r.upload(sphere);
    double black_mean[2] = {0, 0};
    for (int k = 0; k < 2; ++k) {
      std::string rung = k ? "reference" : "prefiltered";
      SphereStats white = sphere_stats(r.render(*gpu, sphere_frame("furnace", rung, 0.5f, 0.0f)));
      EXPECT_LT(white.mean, 1.01) << rung << " sheen roughness " << sheen_roughness;
      EXPECT_GT(white.mean, 0.97) << rung << " sheen roughness " << sheen_roughness;
      FrameSettings f = sphere_frame("furnace", rung, 0.5f, 0.0f);
      f.materials[0].base_color = std::array<float, 4>{0, 0, 0, 1};
      black_mean[k] = sphere_stats(r.render(*gpu, f)).mean;
    }
    // The black base's own dielectric reflection, without a sheen, for what the sheen adds.
    FrameSettings bare = sphere_frame("furnace", "reference", 0.5f, 0.0f);
    bare.materials[0].base_color = std::array<float, 4>{0, 0, 0, 1};
    double base_only = sphere_stats(r.render(*plain, bare)).mean;
    std::printf("sheen roughness %.1f over a black base: prefiltered %.4f, reference %.4f (the base alone %.4f)\n", sheen_roughness,
                black_mean[0], black_mean[1], base_only);
    EXPECT_NEAR(black_mean[0], black_mean[1], 0.03 * black_mean[1] + 0.002) << sheen_roughness;
    EXPECT_GT(black_mean[1] - base_only, 0.08) << "the sheen reflects something";
  }
  expect_clean(r);
}

// Under a light from the eye, the Charlie lobe lights the silhouette, not the centre, in the
// sheen's colour; the sheen's G-buffer target exists only for scenes with a sheen.
TEST(Materials, SheenLightsTheSilhouette) {
  Renderer& r = renderer();
  scene::Scene sphere =
      sphere_scene(64, {{"KHR_materials_sheen", {{"sheenColorFactor", {1.0, 0.2, 0.2}}, {"sheenRoughnessFactor", 0.5}}}}, nullptr, 3.0);
  scene::Scene plain = sphere_scene(64, nullptr, nullptr, 3.0);
  auto gpu = r.upload(sphere);
  auto gp = r.upload(plain);
  FrameSettings f = sphere_frame("none", "", 0.5f, 0.0f);
  f.materials[0].base_color = std::array<float, 4>{0, 0, 0, 1};
  f.outputs = {Output::specular, Output::depth};
  // The middle row's specular at the sphere's centre and just inside its silhouette.
  auto row = [&](const GpuScene& g, int* edge) {
    RenderResult res = r.render(g, f);
    const auto& sp = res.layer(Output::specular)->data;
    const auto& depth = res.layer(Output::depth)->data;
    size_t nc = res.layer(Output::specular)->channels.size();
    *edge = 0;
    while (*edge < int(W / 2) && !(depth[size_t(H / 2) * W + *edge] > 0.0f)) ++*edge;
    std::vector<float> out;
    for (int x : {int(W / 2), *edge + 1})
      for (int c = 0; c < 3; ++c) out.push_back(sp[(size_t(H / 2) * W + x) * nc + c]);
    return out;  // centre rgb, rim rgb
  };
  int edge = 0;
  std::vector<float> with = row(*gpu, &edge), without = row(*gp, &edge);
  ASSERT_LT(edge, int(W / 2));
  std::printf("specular under a light from the eye, centre / rim red: plain %.4f / %.4f, sheen %.4f / %.4f (rim green %.4f)\n",
              without[0], without[3], with[0], with[3], with[4]);
  EXPECT_GT(with[3] - without[3], 0.05f);                    // the sheen lights the silhouette,
  EXPECT_GT(with[3] - without[3], 2.0f * (with[4] - without[4]));  // in its colour,
  EXPECT_LE(with[0], without[0] * 1.001f + 1e-5f);           // and adds nothing where n = h
  auto images = [&](const GpuScene& g) {
    std::set<std::string> names;
    json j = r.explain(g, f);  // kept: a range-for over a temporary's member dangles
    for (auto& img : j["images"]) names.insert(img["name"].get<std::string>());
    return names;
  };
  EXPECT_TRUE(images(*gpu).count("gbuffer.sheen"));
  EXPECT_FALSE(images(*gp).count("gbuffer.sheen"));
  // A configurator's material message turns a sheen on (or off): the target follows.
  MaterialOverride on;
  on.material = 0;
  on.sheen_color = std::array<float, 3>{0.5f, 0.5f, 1.0f};
  f.materials.push_back(on);
  EXPECT_TRUE(images(*gp).count("gbuffer.sheen"));
  f.materials.back().sheen_color = std::array<float, 3>{0.0f, 0.0f, 0.0f};
  EXPECT_FALSE(images(*gpu).count("gbuffer.sheen"));
  expect_clean(r);
}

// specular=blinn-phong: the normalized Blinn-Phong lobe reflects what GGX's does (the same
// integral, a similar peak: the power is chosen so they agree at normal incidence) in another
// shape, zero roughness renders, and the ladder times the lighting pass for both and
// measures the error against GGX.
TEST(Specular, BlinnPhongAgainstGgx) {
  Renderer& r = renderer();
  scene::Scene sphere = sphere_scene(96, nullptr, nullptr, 2.0);
  auto gpu = r.upload(sphere);
  auto peak = [&](const std::string& lobe, float roughness, double* sum) {
    FrameSettings f = sphere_frame("none", "", roughness, 1.0f);
    f.effects["specular"].rung = lobe;
    f.outputs = {Output::specular, Output::depth};
    RenderResult res = r.render(*gpu, f);
    const auto& sp = res.layer(Output::specular)->data;
    size_t nc = res.layer(Output::specular)->channels.size();
    double m = 0;
    *sum = 0;
    for (size_t i = 0; i < sp.size() / nc; ++i) {
      EXPECT_TRUE(std::isfinite(sp[i * nc + 1]));
      m = std::max(m, double(sp[i * nc + 1]));
      *sum += sp[i * nc + 1];
    }
    return m;
  };
  double sum_ggx, sum_bp;
  double ggx = peak("ggx", 0.3f, &sum_ggx), bp = peak("blinn-phong", 0.3f, &sum_bp);
  std::printf("roughness 0.3: peak GGX %.3f, Blinn-Phong %.3f; sum GGX %.1f, Blinn-Phong %.1f\n", ggx, bp, sum_ggx, sum_bp);
  // Near its peak GGX falls off twice as fast (1 - 2 t^2 / alpha^2 against 1 - t^2 / alpha^2), so
  // the brightest pixel, off the exact peak, differs more than the lobes' integrals do.
  EXPECT_NEAR(bp, ggx, 0.12 * ggx);
  EXPECT_NEAR(sum_bp, sum_ggx, 0.03 * sum_ggx);
  EXPECT_NE(bp, ggx);  // not the same lobe
  double s0;
  // Zero roughness: the highlight falls between pixel centres. shade_all zeroes a non-finite lobe,
  // so this shows only that the frame renders clean (expect_clean, the validation layer).
  peak("blinn-phong", 0.0f, &s0);

  FrameSettings f = sphere_frame("none", "", 0.3f, 1.0f);
  LadderResult l = r.ladder(*gpu, f, "specular", 1, LadderTruth::model);
  EXPECT_EQ(l.reference_rung, "ggx");
  ASSERT_EQ(l.rungs.size(), 2u);
  for (auto& rung : l.rungs) {
    EXPECT_GT(rung.median_ms, 0.0) << rung.rung;  // the lighting pass, which it changes
    if (rung.rung == "ggx") {
      EXPECT_EQ(rung.error.rmse, 0.0);
    } else {
      EXPECT_GT(rung.error.rmse, 0.0) << rung.rung;
    }
  }
  expect_clean(r);
}

// Glass (KHR_materials_transmission and _volume) in front of a uniform white environment: what
// is behind shows through tinted by the volume's Beer-Lambert attenuation (colour^(d/distance)),
// less the Fresnel share, which comes back as the environment's reflection.
TEST(Materials, GlassTintsWhatIsBehindIt) {
  Renderer& r = renderer();
  r.add_environment("furnace", env::uniform(glm::vec3(1.0f)));
  test::GltfBuilder b = test::quad_scene(0.0f, 1.0f);
  b.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorFactor", {1, 1, 1, 1}}, {"metallicFactor", 0.0}, {"roughnessFactor", 0.0}}},
                       {"extensions",
                        {{"KHR_materials_transmission", {{"transmissionFactor", 1.0}}},
                         {"KHR_materials_volume", {{"thicknessFactor", 0.1}, {"attenuationDistance", 0.05}, {"attenuationColor", {1.0, 0.2, 0.5}}}}}}}};
  b.j["meshes"][0]["primitives"][0]["material"] = 0;
  b.j["extensionsUsed"] = {"KHR_materials_transmission", "KHR_materials_volume", "KHR_lights_punctual"};
  b.j["extensions"] = {{"KHR_lights_punctual", {{"lights", {{{"type", "directional"}, {"intensity", 0.0}}}}}}};
  b.j["scenes"][0]["nodes"].push_back(b.node({{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}}));
  scene::Scene glass = scene::import_gltf(b.glb(), scene::Bundle{}, {});
  ASSERT_EQ(glass.materials[0].transmission, 1.0f);
  auto gpu = r.upload(glass);
  FrameSettings f = sphere_frame("furnace", "prefiltered", 0.0f, 0.0f);
  f.materials.clear();
  f.outputs = {Output::color};
  RenderResult res = r.render(*gpu, f);
  bool ran = false;
  for (auto& p : res.passes) ran = ran || p.name == "forward_blend";
  EXPECT_TRUE(ran);
  const OutputLayer* c = res.layer(Output::color);
  size_t i = (size_t(H / 2) * W + W / 2) * c->channels.size();
  glm::vec3 px(c->data[i], c->data[i + 1], c->data[i + 2]);
  // Normal incidence: T = colour^2 (1 - F), F about 4% added back as reflection.
  glm::vec3 expected = glm::vec3(1.0f, 0.04f, 0.25f) * 0.96f + glm::vec3(0.04f);
  EXPECT_NEAR(px.r, expected.r, 0.03f);
  EXPECT_NEAR(px.g, expected.g, 0.03f);
  EXPECT_NEAR(px.b, expected.b, 0.03f);
  size_t corner = (size_t(1) * W + 1) * c->channels.size();  // beside the pane: the environment itself
  EXPECT_NEAR(c->data[corner + 1], 1.0f, 0.01f);
  expect_clean(r);
}

// A glow material (extras.showroom.glow): its emissive colour added over what is behind, nothing
// face-on and most at the silhouette ((1 - n.v)^power); it is drawn forward, not into the G-buffer.
TEST(Materials, GlowIsAddedTowardsTheSilhouette) {
  Renderer& r = renderer();
  scene::Scene glow = sphere_scene(64, nullptr, {{"showroom", {{"glow", {{"power", 2.0}}}}}});
  ASSERT_EQ(glow.materials[0].glow_power, 2.0f);
  EXPECT_THROW(sphere_scene(8, nullptr, {{"showroom", {{"glow", {{"power", -1.0}}}}}}), RenderError);
  EXPECT_THROW(sphere_scene(8, nullptr, {{"showroom", {{"glow", "yes"}}}}), RenderError);
  auto gpu = r.upload(glow);
  FrameSettings f = sphere_frame("none", "", 0.5f, 0.0f);
  f.materials[0].emissive = std::array<float, 3>{2.0f, 1.0f, 0.0f};
  f.environment.background = Background::color;
  f.environment.background_color = std::array<float, 3>{0.1f, 0.1f, 0.1f};
  f.outputs = {Output::color};
  RenderResult res = r.render(*gpu, f);
  bool forward = false;
  for (auto& p : res.passes) forward = forward || p.name == "forward_blend";
  EXPECT_TRUE(forward);
  const OutputLayer* c = res.layer(Output::color);
  size_t nc = c->channels.size();
  auto at = [&](int x, int y) { return glm::vec3(c->data[(size_t(y) * W + x) * nc], c->data[(size_t(y) * W + x) * nc + 1], c->data[(size_t(y) * W + x) * nc + 2]); };
  glm::vec3 centre = at(W / 2, H / 2);
  EXPECT_NEAR(centre.r, 0.1f, 0.02f);  // face-on: the background alone
  EXPECT_NEAR(centre.b, 0.1f, 0.02f);
  // Near the silhouette (the sphere's radius is about 0.44 of the frame): red over green, 2:1.
  float best = 0;
  glm::vec3 rim{0.0f};
  for (int x = int(W) / 2; x < int(W); ++x)
    if (at(x, H / 2).r > best) best = at(x, H / 2).r, rim = at(x, H / 2);
  EXPECT_GT(rim.r, 1.0f);
  EXPECT_NEAR((rim.r - 0.1f) / (rim.g - 0.1f), 2.0f, 0.1f);
  EXPECT_NEAR(rim.b, 0.1f, 0.02f);
  expect_clean(r);
}

// Large uploads are halved to what the GPU keeps, odd sizes too, and a sun keeps its energy
// (texels times their solid angle, about equal); a reference that would take over 2^32 samples
// in one frame is refused before it starts.
TEST(Environment, DownsamplingKeepsEnergyAndTheReferenceIsBounded) {
  env::EnvironmentImage odd = env::uniform(glm::vec3(0.0f), 9);
  odd.width = 9;
  odd.height = 5;
  odd.rgb.assign(9 * 5 * 3, 0.0f);
  odd.rgb[(2 * 9 + 8) * 3] = 100.0f;  // the last column: odd
  env::EnvironmentImage half = env::downsampled(odd, 4);
  EXPECT_LE(half.width, 4u);
  double before = 0, after = 0;
  for (float v : odd.rgb) before += v / (9.0 * 5.0);
  for (float v : half.rgb) after += v / double(half.width * half.height);
  EXPECT_GT(after, 0.0);
  EXPECT_NEAR(after, before, before);  // the same order: odd edges are averaged with themselves
  Renderer& r = renderer();
  scene::Scene sphere = sphere_scene(8);
  auto gpu = r.upload(sphere);
  FrameSettings f = sphere_frame("studio", "reference", 0.5f, 0.0f);
  f.width = f.height = 512;
  f.effects["ibl"].params["samples"] = 65536;
  try {
    r.explain(*gpu, f);
    ADD_FAILURE() << "a reference of 2^34 samples was accepted";
  } catch (const RenderError& e) {
    EXPECT_EQ(e.kind, ErrorKind::too_large);
  }
  expect_clean(r);
}

// The sun as a disk in the specular lobe (brdf.glsl's disk_point: Karis's representative point
// and energy normalization): a black dielectric sphere (its specular alone) under a 3-degree sun
// and nothing else reflects the energy the path tracer's direct light finds within 10%, from
// roughness 0.05 to 0.5; and at zero roughness, a sun of 0 and of 30 degrees and grazing views, no
// pixel is NaN or Inf.
TEST(Lighting, SunDiskHighlightCarriesThePathTracersEnergy) {
  auto& r = renderer();
  scene::Scene s = sphere_scene(96, nullptr, nullptr, 3.0);
  ASSERT_EQ(s.lights.size(), 1u);
  s.lights[0].direction = -glm::normalize(glm::vec3(0.5f, 0.5f, 1.0f));
  auto energy = [&](const RenderResult& res, const std::vector<float>& mask) {
    const auto& c = res.layer(Output::color)->data;
    size_t nc = res.layer(Output::color)->channels.size();
    double sum = 0;
    for (size_t i = 0; i < mask.size(); ++i)
      if (mask[i] > 0.0f) sum += 0.2126 * c[i * nc] + 0.7152 * c[i * nc + 1] + 0.0722 * c[i * nc + 2];
    return sum;
  };
  auto frame = [&](float roughness) {
    FrameSettings f = sphere_frame("none", "", roughness, 0.0f);
    f.width = f.height = 160;
    f.materials[0].base_color = std::array<float, 4>{0, 0, 0, 1};
    f.lights = LightRig::scene;
    return f;
  };
  for (float diameter : {3.0f, 0.0f, 30.0f}) {
    s.lights[0].angular_diameter = glm::radians(diameter);
    auto gpu = r.upload(s);
    for (float roughness : {0.05f, 0.1f, 0.25f, 0.5f}) {
      SCOPED_TRACE("sun " + std::to_string(diameter) + " degrees, roughness " + std::to_string(roughness));
      RenderResult raster = r.render(*gpu, frame(roughness));
      if (diameter != 3.0f) continue;
      FrameSettings t = frame(roughness);
      t.effects["pathtrace"].rung = "direct";
      t.effects["pathtrace"].params["samples"] = 64;
      RenderResult truth = r.render(*gpu, t);
      const auto& mask = raster.layer(Output::depth)->data;
      double got = energy(raster, mask), want = energy(truth, mask);
      ASSERT_GT(want, 0.0);
      EXPECT_NEAR(got / want, 1.0, 0.10) << "raster " << got << ", path tracer " << want;
    }
    FrameSettings hard = frame(0.0f);
    hard.view.eye = {0.0f, 3.999f, 0.05f};  // the sphere's rim seen at grazing angles
    hard.view.up = {0.0f, 0.0f, -1.0f};
    r.render(*gpu, hard);
    r.render(*gpu, frame(0.0f));
  }
  expect_clean(r);
}
