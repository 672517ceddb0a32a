// The sss effect (renderer/effects/sss.cpp) and SHOWROOM_materials_subsurface: the blur keeps
// the diffuse light's energy, moves light across a scattering sphere's terminator, leaves a
// diffuse neighbour's pixels alone, runs only for a scattering material in view, and stays
// finite for tiny, huge, sub-pixel and screen-wide profiles. Real Vulkan under the validation layer.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "environment/environment.h"
#include "gltf_builder.h"
#include "render_params.h"
#include "renderer.h"
#include "scene/gltf_import.h"
#include "validated_renderer.h"

using namespace showroom;
using nlohmann::json;

namespace {
constexpr int kSize = 64;

// Spheres of radius `radius` at `centres` (x offsets, on y = z = 0), each with its material
// (json), and a directional light from +x (lux; 0: none).
scene::Scene spheres(std::vector<float> centres, std::vector<json> materials, float radius = 1.0f, double light = 3.0) {
  test::GltfBuilder b;
  std::vector<float> pos, nrm;
  std::vector<uint32_t> idx;
  const int segments = 48, rings = 24;
  for (int r = 0; r <= rings; ++r)
    for (int s = 0; s <= segments; ++s) {
      float theta = float(M_PI) * r / rings, phi = 2.0f * float(M_PI) * s / segments;
      glm::vec3 n(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
      pos.insert(pos.end(), {radius * n.x, radius * n.y, radius * n.z});
      nrm.insert(nrm.end(), {n.x, n.y, n.z});
    }
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      uint32_t a = r * (segments + 1) + s, c = a + segments + 1;
      idx.insert(idx.end(), {a, a + 1, c, a + 1, c + 1, c});
    }
  int p = b.floats(pos, "VEC3", 3), n = b.floats(nrm, "VEC3", 3), i = b.indices(idx);
  b.j["materials"] = json::array();
  std::vector<int> nodes;
  for (size_t k = 0; k < centres.size(); ++k) {
    b.j["materials"].push_back(materials[k]);
    b.mesh(p, n, i, int(k));
    nodes.push_back(b.node({{"mesh", int(k)}, {"translation", {centres[k], 0, 0}}}));
  }
  b.j["extensionsUsed"] = {"KHR_lights_punctual", "SHOWROOM_materials_subsurface", "KHR_materials_diffuse_transmission"};
  // The light travels towards -x: it lights the spheres' +x sides.
  b.j["extensions"] = {{"KHR_lights_punctual", {{"lights", {{{"type", "directional"}, {"intensity", light}}}}}}};
  nodes.push_back(b.node({{"rotation", {0, 0.7071068, 0, 0.7071068}}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}}));
  b.scene(nodes);
  return scene::import_gltf(b.glb(), scene::Bundle{}, {});
}

json plain(std::vector<double> color = {1, 1, 1}) {
  return {{"pbrMetallicRoughness", {{"baseColorFactor", {color[0], color[1], color[2], 1}}, {"metallicFactor", 0.0}, {"roughnessFactor", 0.8}}}};
}
json scattering(const std::string& profile, double mm_per_unit, std::vector<double> color = {1, 1, 1}) {
  json m = plain(color);
  m["extensions"] = {{"SHOWROOM_materials_subsurface", {{"profile", profile}, {"mmPerUnit", mm_per_unit}}}};
  return m;
}

// Looking at the origin along -z from `distance` times the radius, 32 degrees: a sphere of
// radius r spans about 28 pixels of 64 at 4 r.
FrameSettings frame(const std::string& extra, float radius = 1.0f, float distance = 4.0f) {
  const std::string eye = "0,0," + std::to_string(radius * distance);
  std::string q = "width=64&height=64&eye=" + eye + "&yfov=32&format=exr&output=diffuse,color&stage=none" + (extra.empty() ? "" : "&" + extra);
  for (const char* d : {"target=0,0,0", "env=none", "quality=off"})
    if (extra.find(std::string(d).substr(0, std::string(d).find('=') + 1)) == std::string::npos) q += std::string("&") + d;
  return protocol::RenderParams::from_query(protocol::parse_query_string(q), protocol::Limits{}).frame_settings();
}

std::vector<float> channel_sum(const RenderResult& r, Output o) {
  std::vector<float> out;
  const OutputLayer* l = r.layer(o);
  EXPECT_TRUE(l);
  if (!l) return out;
  size_t nc = l->channels.size();
  for (size_t i = 0; i < l->data.size() / nc; ++i) out.push_back(l->data[i * nc] + l->data[i * nc + 1] + l->data[i * nc + 2]);
  return out;
}

bool ran(const RenderResult& r, const std::string& pass) {
  for (auto& p : r.passes)
    if (p.name == pass) return true;
  return false;
}

bool finite(const std::vector<float>& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}
}  // namespace

// Energy: under uniform light (a constant environment) the blur changes the diffuse light of a
// wax sphere (20 mm a unit: its widest sigma spans about 8 pixels) by under 0.5% anywhere on it.
// Lit from the side, the summed diffuse light with the blur is within 5% of the sum without it
// at every rung and never larger (the screen's pixels are not the surface's area: light spread
// towards the limbs and the hidden side counts less), and the blur moved light across the
// terminator into the unlit side, which the light alone leaves dark.
TEST(Sss, KeepsTheDiffuseEnergyAndCrossesTheTerminator) {
  auto& r = test::renderer();
  scene::Scene s = spheres({0.0f}, {scattering("wax", 20.0)});
  auto gpu = r.upload(s);
  std::vector<float> off = channel_sum(r.render(*gpu, frame("effects=sss:off")), Output::diffuse);
  double off_sum = 0;
  for (float v : off) off_sum += v;
  ASSERT_GT(off_sum, 1.0);
  const int row = kSize / 2, dark = kSize / 2 - 5;  // a pixel on the unlit side, 5 left of the terminator
  ASSERT_LT(off[size_t(row * kSize + dark)], 1e-4f);
  for (const char* rung : {"separable-half", "separable", "separable-wide", "reference"}) {
    RenderResult res = r.render(*gpu, frame(std::string("effects=sss:") + rung));
    EXPECT_TRUE(ran(res, std::string(rung) == std::string("reference") ? "sss.reference" : "sss.vertical")) << rung;
    std::vector<float> on = channel_sum(res, Output::diffuse);
    ASSERT_TRUE(finite(on)) << rung;
    double on_sum = 0;
    for (float v : on) on_sum += v;
    std::printf("%s: summed diffuse %.4f against %.4f without (ratio %.5f); unlit side %.4f\n", rung, on_sum, off_sum,
                on_sum / off_sum, on[size_t(row * kSize + dark + 3)]);
    EXPECT_NEAR(on_sum / off_sum, 1.0, 0.05) << rung;
    EXPECT_LE(on_sum, off_sum) << rung;
    EXPECT_GT(on[size_t(row * kSize + dark + 3)], 1e-3f) << rung << ": light 2 pixels past the terminator";
  }
  // A constant environment lights every point alike: nothing to move.
  r.add_environment("sss-furnace", environment::uniform(glm::vec3(1.0f)));
  scene::Scene unlit = spheres({0.0f}, {scattering("wax", 20.0)}, 1.0f, 0.0);
  auto unlit_gpu = r.upload(unlit);
  std::vector<float> a = channel_sum(r.render(*unlit_gpu, frame("env=sss-furnace&effects=sss:off,ibl:hemisphere")), Output::diffuse);
  std::vector<float> b = channel_sum(r.render(*unlit_gpu, frame("env=sss-furnace&effects=sss:separable,ibl:hemisphere")), Output::diffuse);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i] > 0.1f) {
      EXPECT_NEAR(b[i] / a[i], 1.0f, 0.005f) << i;
    }
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// No bleeding: a red scattering sphere touching a white diffuse one, the light on the white
// one's pixels is unchanged (within 1/255 of its brightest) by the blur, the red one's changes,
// and the red one's is what it is without the white one beside it.
TEST(Sss, ANeighbourOfAnotherProfileIsLeftAlone) {
  auto& r = test::renderer();
  scene::Scene s = spheres({-0.5f, 0.5f}, {scattering("wax", 10.0, {1, 0.1, 0.1}), plain()}, 0.5f);
  auto gpu = r.upload(s);
  FrameSettings off = frame("effects=sss:off", 0.5f, 6.0f), on = frame("effects=sss:separable-wide", 0.5f, 6.0f);
  std::vector<float> a = channel_sum(r.render(*gpu, off), Output::diffuse), b = channel_sum(r.render(*gpu, on), Output::diffuse);
  ASSERT_EQ(a.size(), b.size());
  float brightest = 0;
  for (float v : a) brightest = std::max(brightest, v);
  ASSERT_GT(brightest, 0.1f);
  double white_change = 0, red_change = 0;
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      size_t i = size_t(y * kSize + x);
      double d = std::abs(double(b[i]) - a[i]);
      (x >= kSize / 2 ? white_change : red_change) = std::max(x >= kSize / 2 ? white_change : red_change, d);
    }
  std::printf("largest change: %.5f on the white sphere, %.5f on the red one (brightest %.3f)\n", white_change, red_change, brightest);
  EXPECT_LE(white_change, brightest / 255.0);
  EXPECT_GT(red_change, 10.0 * brightest / 255.0);
  // Nor does the white one's light bleed into the red one: its blurred pixels are those of the
  // red sphere alone (nothing else lights it: no AO, no shadows, no environment at quality=off).
  scene::Scene alone = spheres({-0.5f}, {scattering("wax", 10.0, {1, 0.1, 0.1})}, 0.5f);
  auto alone_gpu = r.upload(alone);
  std::vector<float> c = channel_sum(r.render(*alone_gpu, on), Output::diffuse);
  double bleed = 0;
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize / 2; ++x) bleed = std::max(bleed, std::abs(double(b[size_t(y * kSize + x)]) - c[size_t(y * kSize + x)]));
  std::printf("the red sphere beside the white one against alone: largest difference %.6f\n", bleed);
  EXPECT_LE(bleed, brightest / 255.0);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Simulate only what the scene calls for: no scattering material, effects=sss:off, or the
// scattering sphere out of view: no sss pass, and the response says why; a material with only
// KHR_materials_diffuse_transmission (back light, no profile) runs none either.
TEST(Sss, RunsOnlyForAScatteringMaterialInView) {
  auto& r = test::renderer();
  scene::Scene none = spheres({0.0f}, {plain()});
  scene::Scene wax = spheres({0.0f}, {scattering("wax", 20.0)});
  json thin = plain();
  thin["extensions"] = {{"KHR_materials_diffuse_transmission", {{"diffuseTransmissionFactor", 0.5}}}};
  scene::Scene leaf = spheres({0.0f}, {thin});
  ASSERT_EQ(leaf.subsurface_profiles.size(), 1u);
  EXPECT_EQ(leaf.subsurface_profiles[0].name, "none");
  EXPECT_EQ(leaf.materials[0].translucency, 0.5f);
  auto none_gpu = r.upload(none);
  auto wax_gpu = r.upload(wax);
  auto leaf_gpu = r.upload(leaf);
  auto why = [](const RenderResult& res) {
    for (auto& e : res.effects)
      if (e.name == "sss") return e.why;
    return std::string("(not reported)");
  };
  RenderResult a = r.render(*none_gpu, frame("quality=high"));
  EXPECT_FALSE(ran(a, "sss.horizontal"));
  EXPECT_NE(why(a).find("no scattering material"), std::string::npos) << why(a);
  EXPECT_TRUE(ran(r.render(*wax_gpu, frame("quality=balanced")), "sss.horizontal"));
  EXPECT_FALSE(ran(r.render(*wax_gpu, frame("quality=balanced&effects=sss:off")), "sss.horizontal"));
  RenderResult away = r.render(*wax_gpu, frame("quality=balanced&target=0,0,10"));  // looking away
  EXPECT_FALSE(ran(away, "sss.horizontal"));
  EXPECT_FALSE(ran(r.render(*leaf_gpu, frame("quality=balanced")), "sss.horizontal"));
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Hard cases, none of which may leave a NaN or Inf anywhere (the renderer's count): a
// scattering sphere 1e-3 and 1e4 across (its profile scaled to span pixels: the blur moves
// light past the terminator at both scales alike); a profile under a pixel (skin on a sphere a
// metre wide: the blur is a no-op, the frame equal to the frame without it); one wider than the
// screen (capped); silhouettes against the background (which stays black).
TEST(Sss, TinyHugeSubPixelAndScreenWideProfilesStayFinite) {
  auto& r = test::renderer();
  uint64_t before = r.nonfinite_values();
  std::vector<float> reference_row;
  for (float radius : {1e-3f, 1.0f, 1e4f}) {
    scene::Scene s = spheres({0.0f}, {scattering("wax", 20.0 / radius)}, radius);
    auto gpu = r.upload(s);
    std::vector<float> on = channel_sum(r.render(*gpu, frame("effects=sss:separable", radius)), Output::diffuse);
    ASSERT_TRUE(finite(on)) << radius;
    std::vector<float> row(on.begin() + (kSize / 2) * kSize, on.begin() + (kSize / 2 + 1) * kSize);
    if (reference_row.empty()) reference_row = row;
    float peak = *std::max_element(reference_row.begin(), reference_row.end());
    for (int x = 0; x < kSize; ++x) EXPECT_NEAR(row[size_t(x)], reference_row[size_t(x)], 0.02f * peak) << radius << " at " << x;
    EXPECT_EQ(on[0], 0.0f) << radius;  // the background
  }
  // Under a pixel: skin at 1 m a unit is 1.4 mm wide against a pixel of 4 cm.
  scene::Scene skin = spheres({0.0f}, {scattering("skin", 1000.0)});
  auto skin_gpu = r.upload(skin);
  RenderResult on = r.render(*skin_gpu, frame("effects=sss:separable"));
  EXPECT_TRUE(ran(on, "sss.horizontal"));
  EXPECT_EQ(channel_sum(on, Output::diffuse), channel_sum(r.render(*skin_gpu, frame("effects=sss:off")), Output::diffuse));
  // Wider than the screen: wax at 0.001 mm a unit (a sigma of 5900 units).
  scene::Scene wide = spheres({0.0f}, {scattering("wax", 1e-3)});
  auto wide_gpu = r.upload(wide);
  const int row = kSize / 2, unlit = kSize / 2 - 4;  // the light comes from +x: left of the middle is dark
  for (const char* rung : {"separable-half", "separable", "separable-wide", "reference"}) {
    std::vector<float> v = channel_sum(r.render(*wide_gpu, frame(std::string("effects=sss:") + rung)), Output::diffuse);
    EXPECT_TRUE(finite(v)) << rung;
    EXPECT_GT(v[size_t(row * kSize + unlit)], 1e-3f) << rung << ": the blur spreads light into the unlit side";
  }
  EXPECT_EQ(r.nonfinite_values(), before);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// SHOWROOM_materials_subsurface and KHR_materials_diffuse_transmission are validated: each bad
// input is a 422 naming it; equal profiles are stored once; a scene has at most 15.
TEST(Sss, BadSubsurfaceInputIsRefused) {
  auto with = [](json sss_ext, json dt = nullptr) {
    json m = plain();
    m["extensions"] = json::object();
    if (!sss_ext.is_null()) m["extensions"]["SHOWROOM_materials_subsurface"] = sss_ext;
    if (!dt.is_null()) m["extensions"]["KHR_materials_diffuse_transmission"] = dt;
    return spheres({0.0f}, {m});
  };
  EXPECT_NO_THROW(with({{"profile", "marble"}}));
  EXPECT_NO_THROW(with({{"profile", "custom"}, {"variances", {1.0, 4.0}}, {"weights", {0.5, 0.2, 0.1, 0.5, 0.2, 0.1}}}));
  for (json bad : {json{{"profile", "velvet"}}, json{{"profile", "custom"}}, json{{"profile", "custom"}, {"variances", {1.0}}},
                   json{{"profile", "custom"}, {"variances", {-1.0}}, {"weights", {0.5, 0.5, 0.5}}},
                   json{{"profile", "custom"}, {"variances", {1.0, 2.0}}, {"weights", {0.6, 0.5, 0.5, 0.6, 0.5, 0.5}}},
                   json{{"profile", "skin"}, {"variances", {1.0}}}, json{{"profile", "skin"}, {"mmPerUnit", 0.0}},
                   json{{"profile", "skin"}, {"radius", 1.0}}, json(3)})
    EXPECT_THROW(with(bad), RenderError) << bad.dump();
  EXPECT_THROW(with(nullptr, json{{"diffuseTransmissionFactor", 1.5}}), RenderError);
  EXPECT_THROW(with(nullptr, json{{"diffuseTransmissionColorFactor", {1, 2, 0}}}), RenderError);
  // Two spheres of one profile share it; sixteen distinct ones are one too many.
  scene::Scene two = spheres({-1.0f, 1.0f}, {scattering("jade", 20.0), scattering("jade", 20.0)});
  EXPECT_EQ(two.subsurface_profiles.size(), 1u);
  EXPECT_EQ(two.materials[0].subsurface_id, 1u);
  EXPECT_EQ(two.materials[1].subsurface_id, 1u);
  std::vector<float> at;
  std::vector<json> mats;
  for (int i = 0; i < 16; ++i) at.push_back(float(i)), mats.push_back(scattering("wax", 10.0 + i));
  EXPECT_THROW(spheres(at, mats), RenderError);
  at.pop_back(), mats.pop_back();
  EXPECT_NO_THROW(spheres(at, mats));
}

// Back light through thin parts (the seed article's transmittance): a leaf facing the camera, lit
// only from behind by 3 lux, shows Diffuse(L, -N) x translucency x transmittance in its diffuse
// light: 3 / pi x 0.5 x the diffuse transmission's colour when thin, times exp(-sigma d) over
// KHR_materials_volume's thickness (sigma = -ln(colour) / distance) when it has one (0.5 at
// 0.2 over 0.1: sqrt 0.5), the colour alone at zero thickness, skin's measured colour (0.94,
// 0.14, 0.14) without a volume, and none without KHR_materials_diffuse_transmission.
TEST(Sss, BackLightComesThroughThinParts) {
  auto& r = test::renderer();
  auto leaf = [](json extensions) {
    test::GltfBuilder b;
    int p = b.floats({-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0}, "VEC3", 3);
    int n = b.floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
    json m = plain();
    if (!extensions.is_null()) m["extensions"] = extensions;
    b.j["materials"] = {m};
    b.mesh(p, n, b.indices({0, 1, 2, 0, 2, 3}), 0);
    b.j["extensionsUsed"] = {"KHR_lights_punctual", "KHR_materials_diffuse_transmission", "KHR_materials_volume",
                             "SHOWROOM_materials_subsurface"};
    // The light travels towards +z: it lights the leaf's back.
    b.j["extensions"] = {{"KHR_lights_punctual", {{"lights", {{{"type", "directional"}, {"intensity", 3.0}}}}}}};
    b.scene({b.node({{"mesh", 0}}), b.node({{"rotation", {0, 1, 0, 0}}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}})});
    return scene::import_gltf(b.glb(), scene::Bundle{}, {});
  };
  auto centre = [&](const scene::Scene& s) {
    auto gpu = r.upload(s);
    RenderResult res = r.render(*gpu, frame("effects=sss:off", 1.0f, 3.0f));
    const OutputLayer* l = res.layer(Output::diffuse);
    EXPECT_TRUE(l);
    if (!l) return glm::vec3(-1.0f);
    size_t k = (size_t(kSize / 2) * kSize + size_t(kSize / 2)) * l->channels.size();
    return glm::vec3(l->data[k], l->data[k + 1], l->data[k + 2]);
  };
  const float e = 3.0f / float(M_PI) * 0.5f;
  json thin = {{"KHR_materials_diffuse_transmission", {{"diffuseTransmissionFactor", 0.5}, {"diffuseTransmissionColorFactor", {1, 0.5, 0.25}}}}};
  glm::vec3 a = centre(leaf(thin));
  EXPECT_NEAR(a.r, e, 0.02f * e);
  EXPECT_NEAR(a.g, e * 0.5f, 0.02f * e);
  EXPECT_NEAR(a.b, e * 0.25f, 0.02f * e);
  json thick = thin;
  thick["KHR_materials_volume"] = {{"thicknessFactor", 0.1}, {"attenuationDistance", 0.2}, {"attenuationColor", {0.5, 0.5, 0.5}}};
  const glm::vec3 tint(1.0f, 0.5f, 0.25f);
  glm::vec3 b = centre(leaf(thick));
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(b[c], e * tint[c] * std::sqrt(0.5f), 0.02f * e) << c;
  thick["KHR_materials_volume"]["thicknessFactor"] = 0.0;
  glm::vec3 z = centre(leaf(thick));
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(z[c], e * tint[c], 0.02f * e) << c;
  json skin = {{"KHR_materials_diffuse_transmission", {{"diffuseTransmissionFactor", 0.5}}},
               {"SHOWROOM_materials_subsurface", {{"profile", "skin"}}}};
  glm::vec3 k = centre(leaf(skin));
  const glm::vec3 measured(0.94f, 0.14f, 0.14f);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(k[c], e * measured[c], 0.02f * e) << c;
  glm::vec3 none = centre(leaf(nullptr));
  EXPECT_EQ(none, glm::vec3(0.0f));
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// The shadowed light's path through the object comes from the shadow map (Jimenez et al.'s depth
// difference), not the material's thickness: a slab 0.4 thick facing the camera, lit only from
// behind, whose KHR_materials_volume says 0.1 (sigma = ln 2 / 0.2), lets through exp(-sigma 0.4)
// = 0.25 of 3 / pi x 0.5 x the tint with the map (pcf, vsm, and the Embree reference), against
// sqrt 0.5 (the material's) with shadows off. A second slab 1.15 before it lengthens the path
// to 1.55 (exp(-sigma 1.55) = 0.0046): an occluder shadows the back light. A thin-walled volume
// (thickness 0) lets the tint through whatever the map sees. Without a translucent
// material no path is made. Under a spot light the path off its axis is the slanted one, within 1%.
TEST(Sss, TheShadowMapGivesTheBackLightsPath) {
  auto& r = test::renderer();
  // Boxes of half-extent 1 in x and y, from z0 to z1, and the light travelling towards +z.
  auto slabs = [](std::vector<std::pair<float, float>> spans, bool spot = false, double thickness = 0.1) {
    test::GltfBuilder b;
    json m = plain();
    m["extensions"] = {{"KHR_materials_diffuse_transmission", {{"diffuseTransmissionFactor", 0.5}, {"diffuseTransmissionColorFactor", {1, 0.5, 0.25}}}},
                       {"KHR_materials_volume", {{"thicknessFactor", thickness}, {"attenuationDistance", 0.2}, {"attenuationColor", {0.5, 0.5, 0.5}}}}};
    b.j["materials"] = {m, plain()};
    std::vector<int> nodes;
    for (size_t k = 0; k < spans.size(); ++k) {
      auto [z0, z1] = spans[k];
      std::vector<float> pos, nrm;
      std::vector<uint32_t> idx;
      // Each face: its normal axis and sign; corners spanning the other two axes.
      for (int axis = 0; axis < 3; ++axis)
        for (int sign = -1; sign <= 1; sign += 2) {
          uint32_t first = uint32_t(pos.size() / 3);
          int u = (axis + 1) % 3, v = (axis + 2) % 3;
          for (int c = 0; c < 4; ++c) {
            glm::vec3 lo(-1, -1, z0), hi(1, 1, z1), q;
            q[axis] = sign < 0 ? lo[axis] : hi[axis];
            q[u] = (c == 1 || c == 2) ? hi[u] : lo[u];
            q[v] = (c >= 2) ? hi[v] : lo[v];
            glm::vec3 n(0.0f);
            n[axis] = float(sign);
            pos.insert(pos.end(), {q.x, q.y, q.z});
            nrm.insert(nrm.end(), {n.x, n.y, n.z});
          }
          // Wound counter-clockwise seen from outside.
          if (sign > 0) idx.insert(idx.end(), {first, first + 1, first + 2, first, first + 2, first + 3});
          else idx.insert(idx.end(), {first, first + 2, first + 1, first, first + 3, first + 2});
        }
      int p = b.floats(pos, "VEC3", 3), n = b.floats(nrm, "VEC3", 3), i = b.indices(idx);
      b.mesh(p, n, i, k == 0 ? 0 : 1);
      nodes.push_back(b.node({{"mesh", int(k)}}));
    }
    b.j["extensionsUsed"] = {"KHR_lights_punctual", "KHR_materials_diffuse_transmission", "KHR_materials_volume"};
    json light = {{"type", "directional"}, {"intensity", 3.0}};
    if (spot) light = {{"type", "spot"}, {"intensity", 10.0}, {"spot", {{"outerConeAngle", 0.6}}}};
    b.j["extensions"] = {{"KHR_lights_punctual", {{"lights", {light}}}}};
    nodes.push_back(b.node({{"rotation", {0, 1, 0, 0}}, {"translation", {0, 0, spot ? -2 : 0}},
                            {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}}));
    b.scene(nodes);
    return scene::import_gltf(b.glb(), scene::Bundle{}, {});
  };
  std::string shadows_why;  // the last frame's shadows report
  auto centre = [&](const scene::Scene& s, const std::string& effects, std::vector<std::string>* passes = nullptr,
                    int column = kSize / 2) {
    auto gpu = r.upload(s);
    uint64_t before = r.nonfinite_values();
    RenderResult res = r.render(*gpu, frame("effects=sss:off," + effects, 1.0f, 3.0f));
    if (passes)
      for (auto& p : res.passes) passes->push_back(p.name);
    for (auto& e : res.effects)
      if (e.name == "shadows") shadows_why = e.why;
    EXPECT_EQ(r.nonfinite_values(), before) << effects;
    const OutputLayer* l = res.layer(Output::diffuse);
    EXPECT_TRUE(l);
    if (!l) return glm::vec3(-1.0f);
    size_t k = (size_t(kSize / 2) * kSize + size_t(column)) * l->channels.size();
    return glm::vec3(l->data[k], l->data[k + 1], l->data[k + 2]);
  };
  const float e = 3.0f / float(M_PI) * 0.5f, sigma = std::log(2.0f) / 0.2f;
  const glm::vec3 tint(1.0f, 0.5f, 0.25f);
  scene::Scene slab = slabs({{-0.2f, 0.2f}});
  glm::vec3 material = centre(slab, "shadows:off");
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(material[c], e * tint[c] * std::sqrt(0.5f), 0.02f * e) << c;
  for (const char* rung : {"pcf", "vsm", "reference"}) {
    std::vector<std::string> passes;
    glm::vec3 v = centre(slab, std::string("shadows:") + rung, &passes);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(v[c], e * tint[c] * std::exp(-sigma * 0.4f), 0.02f * e) << rung << " " << c;
    EXPECT_NE(std::find(passes.begin(), passes.end(), std::string(rung) == "reference" ? "shadows.reference_path" : "shadows.lookup"),
              passes.end());
    if (std::string(rung) != "reference") EXPECT_NE(shadows_why.find("back light's path"), std::string::npos) << shadows_why;
  }
  // Without a translucent material the lookup leaves no path (nothing reads one).
  scene::Scene opaque = slab;
  opaque.materials[0].translucency = 0.0f;
  std::vector<std::string> opaque_passes;
  EXPECT_EQ(centre(opaque, "shadows:reference", &opaque_passes), glm::vec3(0.0f));
  EXPECT_EQ(std::find(opaque_passes.begin(), opaque_passes.end(), "shadows.reference_path"), opaque_passes.end());
  centre(opaque, "shadows:pcf");
  EXPECT_EQ(shadows_why.find("back light's path"), std::string::npos) << shadows_why;
  // A spot light 2 behind: at a pixel off its axis the path runs slanted through the slab, 0.4 /
  // cos(theta); against the material's 0.1 the light differs by exp(-sigma (path - 0.1)).
  scene::Scene spot = slabs({{-0.2f, 0.2f}}, true);
  const int column = 48;
  const float x = ((column + 0.5f) / kSize * 2.0f - 1.0f) * std::tan(16.0f * float(M_PI) / 180.0f) * 2.8f;
  const float slanted = 0.4f * std::sqrt(x * x + 2.2f * 2.2f) / 2.2f;
  glm::vec3 spot_material = centre(spot, "shadows:off", nullptr, column);
  ASSERT_GT(spot_material.r, 1e-3f);
  for (const char* rung : {"pcf", "reference"}) {
    glm::vec3 v = centre(spot, std::string("shadows:") + rung, nullptr, column);
    EXPECT_NEAR(v.r / spot_material.r, std::exp(-sigma * (slanted - 0.1f)), 0.01f * std::exp(-sigma * 0.3f)) << rung;
  }
  // A volume of thickness 0 is thin-walled: the tint alone, whatever path the map sees.
  glm::vec3 walled = centre(slabs({{-0.2f, 0.2f}}, false, 0.0), "shadows:pcf");
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(walled[c], e * tint[c], 0.02f * e) << c;
  scene::Scene shaded = slabs({{-0.2f, 0.2f}, {-1.35f, -1.25f}});
  for (const char* rung : {"pcf", "reference"}) {
    glm::vec3 v = centre(shaded, std::string("shadows:") + rung);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(v[c], e * tint[c] * std::exp(-sigma * 1.55f), 0.004f * e) << rung << " " << c;
  }
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// The reference is checked against an analytic answer: on a plane facing the camera (every point
// at one view depth, so a world unit is the same number of pixels everywhere), a one-Gaussian
// custom profile's blur is the unblurred diffuse light convolved with that Gaussian. A spot light
// with a hard cone puts a sharp disc of light on the plane; at pixels across the disc's edge and
// at its centre, the reference (strided: sigma is 9.6 pixels) and `separable-wide` (a Gaussian is
// separable, and 3 sigma is under its cap here) equal the convolution, computed here in double
// over the whole unblurred frame, within 2% of the disc's light.
TEST(Sss, TheReferenceIsTheAnalyticConvolutionOnAFlatPlane) {
  auto& r = test::renderer();
  const int n = 128;
  const double sigma = 0.3;  // world units: 300 mm at 1000 mm a unit
  test::GltfBuilder b;
  int p = b.floats({-3, -3, 0, 3, -3, 0, 3, 3, 0, -3, 3, 0}, "VEC3", 3);
  int nm = b.floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  json m = plain();
  m["extensions"] = {{"SHOWROOM_materials_subsurface",
                      {{"profile", "custom"}, {"variances", {sigma * sigma * 1e6}}, {"weights", {1, 1, 1}}, {"mmPerUnit", 1000}}}};
  b.j["materials"] = {m};
  b.mesh(p, nm, b.indices({0, 1, 2, 0, 2, 3}), 0);
  b.j["extensionsUsed"] = {"KHR_lights_punctual", "SHOWROOM_materials_subsurface"};
  // 3 units above the plane, pointing down -z, a cone of half-angle atan(0.5): a disc 1.5 in radius.
  b.j["extensions"] = {{"KHR_lights_punctual",
                        {{"lights", {{{"type", "spot"}, {"intensity", 27.0}, {"spot", {{"innerConeAngle", 0.46355}, {"outerConeAngle", 0.46365}}}}}}}}};
  b.scene({b.node({{"mesh", 0}}), b.node({{"translation", {0, 0, 3}}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}})});
  scene::Scene s = scene::import_gltf(b.glb(), scene::Bundle{}, {});
  auto gpu = r.upload(s);
  // From 20 away, yfov 2 atan(0.1): the frame spans 4 units, 32 pixels a unit.
  auto settings = [&](const std::string& rung) {
    std::string q = "width=128&height=128&eye=0,0,20&target=0,0,0&yfov=" + std::to_string(2.0 * std::atan(0.1) * 180.0 / M_PI) +
                    "&format=exr&output=diffuse&env=none&stage=none&quality=off&effects=sss:" + rung;
    return protocol::RenderParams::from_query(protocol::parse_query_string(q), protocol::Limits{}).frame_settings();
  };
  std::vector<float> plain_light = channel_sum(r.render(*gpu, settings("off")), Output::diffuse);
  ASSERT_EQ(plain_light.size(), size_t(n * n));
  const double px_sigma = sigma * 32.0;
  auto expected = [&](int x, int y) {
    double sum = 0, total = 0;
    for (int qy = 0; qy < n; ++qy)
      for (int qx = 0; qx < n; ++qx) {
        double w = std::exp(-0.5 * double((qx - x) * (qx - x) + (qy - y) * (qy - y)) / (px_sigma * px_sigma));
        sum += w * plain_light[size_t(qy * n + qx)];
        total += w;
      }
    return sum / total;
  };
  const int c = n / 2, edge = c + 48;  // the disc's edge on the middle row, 1.5 units right of the centre
  const double inside = plain_light[size_t(c * n + c)];
  ASSERT_GT(inside, 0.1);
  ASSERT_LT(plain_light[size_t(c * n + edge + 2)], 1e-6);  // the cone is hard: dark past its edge
  for (const char* rung : {"reference", "separable-wide"}) {
    std::vector<float> blurred = channel_sum(r.render(*gpu, settings(rung)), Output::diffuse);
    ASSERT_EQ(blurred.size(), plain_light.size());
    double worst = 0;
    for (int x : {c, edge - 20, edge - 10, edge - 5, edge - 2, edge, edge + 2, edge + 5, edge + 10, edge + 14}) {
      const double want = expected(x, c), got = blurred[size_t(c * n + x)];
      worst = std::max(worst, std::abs(got - want) / inside);
      EXPECT_NEAR(got, want, 0.02 * inside) << rung << " at x " << x;
    }
    std::printf("%s: largest difference from the analytic convolution %.4f of the disc's light\n", rung, worst);
    EXPECT_GT(blurred[size_t(c * n + edge + 5)], 0.05 * inside) << rung << ": light carried past the edge";
  }
  EXPECT_EQ(r.context().validation_messages(), 0u);
}
