// Anti-aliasing by jittered samples (renderer/effects/aa.cpp): a black square on white at known
// sub-pixel edges against its analytic filtered coverage, error falling with the sample count, a
// 1e4 highlight next to black (no ringing, no NaN), and jitter with an orthographic camera and a
// near plane of 1e-3.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/srgb.h"
#include "gltf_builder.h"
#include "render_params.h"
#include "scene/default_scene.h"
#include "scene/gltf_import.h"
#include "validated_renderer.h"

using namespace showroom;
using json = nlohmann::json;
using test::renderer;

namespace {

constexpr uint32_t W = 64, H = 64;
// The square in pixel coordinates (x right, y down), edges between pixel centres.
constexpr double kX0 = 17.3, kX1 = 44.8, kY0 = 20.6, kY1 = 41.15;

// An orthographic camera at z = 5 looking down -z with one world unit per pixel, and the square
// at z = 0: black metal (no diffuse, F0 0) of emission `emit`; one light of intensity 0.
scene::Scene square_scene(double emit = 0.0, double znear = 0.1, bool perspective = false, double degrees = 0.0) {
  test::GltfBuilder b;
  auto wx = [](double px) { return float(px - W / 2.0); };
  auto wy = [](double py) { return float(H / 2.0 - py); };
  int p = b.floats({wx(kX0), wy(kY1), 0, wx(kX1), wy(kY1), 0, wx(kX1), wy(kY0), 0, wx(kX0), wy(kY0), 0}, "VEC3", 3);
  int n = b.floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  b.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorFactor", {0, 0, 0, 1}}, {"metallicFactor", 1.0}, {"roughnessFactor", 1.0}}},
                       {"emissiveFactor", {1, 1, 1}},
                       {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", emit}}}}}}};
  b.j["extensionsUsed"] = {"KHR_materials_emissive_strength", "KHR_lights_punctual"};
  b.mesh(p, n, b.indices({0, 1, 2, 0, 2, 3}), 0);
  if (perspective) {
    // The same square seen from z = 5 with a vertical field of view that maps it to the same size.
    b.j["cameras"] = {{{"type", "perspective"}, {"perspective", {{"yfov", 2.0 * std::atan(H / 2.0 / 5.0)}, {"znear", znear}}}}};
  } else {
    b.j["cameras"] = {{{"type", "orthographic"}, {"orthographic", {{"xmag", W / 2.0}, {"ymag", H / 2.0}, {"znear", znear}, {"zfar", 100.0}}}}};
  }
  b.j["extensions"] = {{"KHR_lights_punctual", {{"lights", {{{"type", "directional"}, {"intensity", 0.0}}}}}}};
  // Turned about the view axis by `degrees` around the frame's centre (the square's is 1 px off it).
  const double half = degrees * M_PI / 360.0;
  b.scene({b.node({{"mesh", 0}, {"rotation", {0.0, 0.0, std::sin(half), std::cos(half)}}}), b.node({{"camera", 0}, {"translation", {0, 0, 5}}}),
           b.node({{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}})});
  return scene::import_gltf(b.glb(), scene::Bundle{}, {});
}

FrameSettings square_frame(const std::string& rung, float background) {
  FrameSettings f;
  f.width = W;
  f.height = H;
  f.view.camera = 0;
  f.outputs = {Output::color};
  f.color = ColorEncoding::linear_hdr;
  f.format = ImageFormat::exr;
  f.tonemap = Tonemap::linear;
  f.stage = StageKind::none;
  f.quality = Quality::off;
  f.environment.id = "none";
  f.environment.background = Background::color;
  f.environment.background_color = std::array<float, 3>{background, background, background};
  f.effects["aa"].rung = rung;
  return f;
}

// The pixel filter as aa.cpp documents it: Blackman-Harris, radius 1.5, separable.
double filter(double x) {
  if (std::abs(x) >= 1.5) return 0.0;
  double t = 2.0 * M_PI * (x + 1.5) / 3.0;
  return 0.35875 - 0.48829 * std::cos(t) + 0.14128 * std::cos(2 * t) - 0.01168 * std::cos(3 * t);
}
// The filtered share of [a, b] seen by pixel p (centre p + 0.5), by quadrature.
double coverage(int p, double a, double b) {
  double in = 0, all = 0;
  for (int i = 0; i < 3000; ++i) {
    double x = p + 0.5 - 1.5 + (i + 0.5) * 3.0 / 3000;
    double w = filter(x - (p + 0.5));
    all += w;
    if (x > a && x < b) in += w;
  }
  return in / all;
}

std::vector<float> luminance(const RenderResult& r) {
  const auto* l = r.layer(Output::color);
  size_t nc = l->channels.size();
  std::vector<float> out(l->data.size() / nc);
  for (size_t i = 0; i < out.size(); ++i) out[i] = l->data[i * nc + 1];  // grey: green will do
  return out;
}

}  // namespace

// With samples-64 each edge pixel matches 1 - the analytic filtered coverage of the square
// within 2% (the 256-sample reference within 1%), and the error against the analytic image
// falls from none through 4, 16 and 64.
TEST(AntiAliasing, EdgesMatchTheFilteredCoverage) {
  Renderer& r = renderer();
  scene::Scene s = square_scene();
  auto gpu = r.upload(s);
  std::vector<double> expected(W * H);
  for (uint32_t y = 0; y < H; ++y)
    for (uint32_t x = 0; x < W; ++x) expected[y * W + x] = 1.0 - coverage(int(x), kX0, kX1) * coverage(int(y), kY0, kY1);
  double last = 1e9;
  for (std::string rung : {"none", "samples-4", "samples-16", "samples-64", "reference"}) {
    RenderResult res = r.render(*gpu, square_frame(rung, 1.0f));
    EXPECT_EQ(res.samples, rung == "none" ? 1u : rung == "reference" ? 256u : uint32_t(std::stoi(rung.substr(8))));
    std::vector<float> v = luminance(res);
    double se = 0, worst_edge = 0;
    for (size_t i = 0; i < v.size(); ++i) {
      double d = v[i] - expected[i];
      se += d * d;
      if (expected[i] > 0.02 && expected[i] < 0.98) worst_edge = std::max(worst_edge, std::abs(d));
    }
    double rmse = std::sqrt(se / double(v.size()));
    std::printf("%-11s RMSE %.5f against the analytic image, worst edge pixel %.4f\n", rung.c_str(), rmse, worst_edge);
    // From 64 samples on the RMSE is at its floor, the HDR target's half-float steps (1/2048 at
    // 1.0): the reference need only stay there.
    if (rung == "reference") {
      EXPECT_LT(rmse, 1.1 * last);
    } else {
      EXPECT_LT(rmse, last) << rung;
    }
    last = rmse;
    if (rung == "samples-64") {
      EXPECT_LT(worst_edge, 0.02);
    }
    if (rung == "reference") {  // the ladder's truth, checked against the analytic answer
      EXPECT_LT(worst_edge, 0.01);
    }
    if (rung == "none") {
      EXPECT_GT(worst_edge, 0.2);  // the staircase the effect exists for
    }
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Several samples average the material AOVs over the pixel (a box): the square's metallic 1 over
// the background's 0 gives each edge pixel its box coverage; depth stays the pixel centre's.
TEST(AntiAliasing, AovsAverageOrKeepTheCentre) {
  Renderer& r = renderer();
  scene::Scene s = square_scene();
  auto gpu = r.upload(s);
  auto box = [](int p, double a, double b) { return std::max(0.0, std::min<double>(p + 1, b) - std::max<double>(p, a)); };
  FrameSettings f = square_frame("none", 1.0f);
  f.outputs = {Output::color, Output::metallic, Output::depth};
  RenderResult one = r.render(*gpu, f);
  f.effects["aa"].rung = "samples-64";
  RenderResult many = r.render(*gpu, f);
  const auto& m1 = one.layer(Output::metallic)->data;
  const auto& m64 = many.layer(Output::metallic)->data;
  ASSERT_EQ(m1.size(), size_t(W * H));
  ASSERT_EQ(m64.size(), size_t(W * H));
  EXPECT_EQ(many.layer(Output::depth)->data, one.layer(Output::depth)->data) << "depth is the pixel centre's";
  double worst = 0;
  int edge = 0;
  for (uint32_t y = 0; y < H; ++y)
    for (uint32_t x = 0; x < W; ++x) {
      double c = box(int(x), kX0, kX1) * box(int(y), kY0, kY1);
      size_t i = y * W + x;
      EXPECT_TRUE(m1[i] == 0.0f || m1[i] == 1.0f) << "one sample: all or nothing";
      if (c > 0.02 && c < 0.98) ++edge, worst = std::max(worst, std::abs(m64[i] - c));
      else EXPECT_NEAR(m64[i], c < 0.5 ? 0.0 : 1.0, 0.02) << x << "," << y;
    }
  std::printf("metallic at %d edge pixels, 64 samples: worst |mean - box coverage| %.4f\n", edge, worst);
  EXPECT_GT(edge, 80);
  EXPECT_LT(worst, 0.06);  // 64 Halton points in a pixel: a discrepancy of a few percent
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// A 1e4 highlight next to black: the non-negative filter gives a convex combination, so nothing
// goes below 0 or above 1e4, nothing farther than the filter's radius lights up, no NaN.
TEST(AntiAliasing, HdrHighlightDoesNotRing) {
  Renderer& r = renderer();
  scene::Scene s = square_scene(1e4);
  auto gpu = r.upload(s);
  std::vector<float> v = luminance(r.render(*gpu, square_frame("samples-16", 0.0f)));
  float lo = 1e30f, hi = -1e30f;
  for (uint32_t y = 0; y < H; ++y)
    for (uint32_t x = 0; x < W; ++x) {
      float c = v[y * W + x];
      ASSERT_TRUE(std::isfinite(c)) << x << "," << y;
      lo = std::min(lo, c), hi = std::max(hi, c);
      bool far = x + 0.5 < kX0 - 2.0 || x + 0.5 > kX1 + 2.0 || y + 0.5 < kY0 - 2.0 || y + 0.5 > kY1 + 2.0;
      if (far) {
        EXPECT_EQ(c, 0.0f) << x << "," << y;
      }
    }
  EXPECT_GE(lo, 0.0f);
  EXPECT_LE(hi, 1e4f * 1.001f);
  EXPECT_GT(hi, 1e4f * 0.99f);  // the inside keeps its value
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Jitter with a perspective camera at near = 1e-3 (reversed-Z keeps depth precise) and with an
// orthographic one at the same near plane: the frames are finite and the edges get smoothed.
TEST(AntiAliasing, JitterAtATinyNearPlaneAndOrthographic) {
  Renderer& r = renderer();
  for (bool perspective : {true, false}) {
    scene::Scene s = square_scene(0.0, 1e-3, perspective);
    auto gpu = r.upload(s);
    std::vector<float> none = luminance(r.render(*gpu, square_frame("none", 1.0f)));
    std::vector<float> aa = luminance(r.render(*gpu, square_frame("samples-4", 1.0f)));
    size_t partial_none = 0, partial_aa = 0;
    for (size_t i = 0; i < aa.size(); ++i) {
      ASSERT_TRUE(std::isfinite(aa[i]));
      partial_none += none[i] > 0.02f && none[i] < 0.98f;
      partial_aa += aa[i] > 0.02f && aa[i] < 0.98f;
    }
    EXPECT_GT(partial_aa, partial_none + 50) << (perspective ? "perspective" : "orthographic");
  }
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// fxaa on the tone-mapped image: closer to the analytic coverage than none (measured as seen,
// the sRGB bytes decoded), further than samples-16; pixels away from the edges keep their bytes.
TEST(AntiAliasing, FxaaSmoothsTheDisplayImage) {
  Renderer& r = renderer();
  scene::Scene s = square_scene();
  auto gpu = r.upload(s);
  auto display = [&](const std::string& rung) {
    FrameSettings f = square_frame(rung, 1.0f);
    f.color = ColorEncoding::display;
    f.format = ImageFormat::png;
    RenderResult res = r.render(*gpu, f);
    EXPECT_EQ(res.rgba8.size(), size_t(W) * H * 4);
    return res.rgba8;
  };
  auto linear = [](uint8_t b) {
    double c = b / 255.0;
    return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
  };
  auto rmse = [&](const std::vector<uint8_t>& px) {
    double se = 0;
    for (uint32_t y = 0; y < H; ++y)
      for (uint32_t x = 0; x < W; ++x) {
        double e = 1.0 - coverage(int(x), kX0, kX1) * coverage(int(y), kY0, kY1);
        double d = linear(px[(size_t(y) * W + x) * 4 + 1]) - e;
        se += d * d;
      }
    return std::sqrt(se / (W * H));
  };
  std::vector<uint8_t> none = display("none"), fxaa = display("fxaa"), sixteen = display("samples-16");
  double e_none = rmse(none), e_fxaa = rmse(fxaa), e_16 = rmse(sixteen);
  std::printf("display RMSE against the analytic image: none %.5f, fxaa %.5f, samples-16 %.5f\n", e_none, e_fxaa, e_16);
  EXPECT_LT(e_fxaa, e_none);
  EXPECT_LT(e_16, e_fxaa);
  size_t changed_far = 0;
  for (uint32_t y = 0; y < H; ++y)
    for (uint32_t x = 0; x < W; ++x) {
      bool far = x + 0.5 < kX0 - 3.0 || x + 0.5 > kX1 + 3.0 || y + 0.5 < kY0 - 3.0 || y + 0.5 > kY1 + 3.0 ||
                 (x + 0.5 > kX0 + 3.0 && x + 0.5 < kX1 - 3.0 && y + 0.5 > kY0 + 3.0 && y + 0.5 < kY1 - 3.0);
      if (far) changed_far += none[(size_t(y) * W + x) * 4 + 1] != fxaa[(size_t(y) * W + x) * 4 + 1];
    }
  EXPECT_EQ(changed_far, 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Each request's samples start from nothing: a 1e4 square accumulated first leaves no trace in
// the next request's sums, even of the same size.
TEST(AntiAliasing, NoSumOutlivesItsRequest) {
  Renderer& r = renderer();
  scene::Scene bright = square_scene(1e4), dark = square_scene();
  auto gb = r.upload(bright), gd = r.upload(dark);
  r.render(*gb, square_frame("samples-4", 0.0f));
  std::vector<float> v = luminance(r.render(*gd, square_frame("samples-4", 1.0f)));
  float hi = 0;
  for (float c : v) hi = std::max(hi, c);
  EXPECT_LE(hi, 1.001f);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// A host-stage reference (ao:reference, traced once per request) reaches every sample's
// lighting and the AO output of the last, not only the first render.
TEST(AntiAliasing, HostReferencesReachEverySample) {
  Renderer& r = renderer();
  static scene::Scene s = scene::default_scene();
  auto gpu = r.upload(s);
  FrameSettings f;
  f.width = 48;
  f.height = 36;
  f.outputs = {output_named("ao")};
  f.color = ColorEncoding::linear_hdr;
  f.format = ImageFormat::exr;
  f.effects["ao"].rung = "reference";
  f.effects["ao"].params["rays"] = 16;
  f.effects["aa"].rung = "samples-4";
  RenderResult res = r.render(*gpu, f);
  EXPECT_EQ(res.samples, 4u);
  float lo = 1.0f;
  for (float a : res.layer(output_named("ao"))->data) lo = std::min(lo, a);
  EXPECT_LT(lo, 0.8f);  // the traced contacts are dark, as without samples
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// Every quality level anti-aliases (issue 39). A black square turned 10 degrees on white: at
// quality=balanced (FXAA) the display image's error in the band within a pixel of the edges,
// against the box-filtered coverage, is at least 30% below the same level's with aa:none; at
// quality=reference (the path tracer, whose samples are spread over each pixel) at least 80%
// below that. Linear tone mapping, so that the PNG is the coverage in sRGB.
TEST(AntiAliasing, EveryQualityLevelSmoothsATurnedSquare) {
  Renderer& r = renderer();
  scene::Scene s = square_scene(0.0, 0.1, false, 10.0);
  auto gpu = r.upload(s);
  // Box-filtered coverage, 16x16 points a pixel, of the square turned about the frame's centre.
  const double c = std::cos(10.0 * M_PI / 180.0), sn = std::sin(10.0 * M_PI / 180.0);
  std::vector<double> covered(W * H, 0.0);
  for (uint32_t y = 0; y < H; ++y)
    for (uint32_t x = 0; x < W; ++x) {
      int in = 0;
      for (int j = 0; j < 16; ++j)
        for (int i = 0; i < 16; ++i) {
          // Pixel coordinates (y down) to the world's (y up) about the centre, turned back by 10 degrees.
          const double wx = x + (i + 0.5) / 16.0 - W / 2.0, wy = H / 2.0 - (y + (j + 0.5) / 16.0);
          const double ux = c * wx + sn * wy, uy = -sn * wx + c * wy;
          const double px = ux + W / 2.0, py = H / 2.0 - uy;
          in += px > kX0 && px < kX1 && py > kY0 && py < kY1;
        }
      covered[y * W + x] = in / 256.0;
    }
  auto band = [&](uint32_t x, uint32_t y) {
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int nx = int(x) + dx, ny = int(y) + dy;
        if (nx >= 0 && ny >= 0 && nx < int(W) && ny < int(H) && covered[ny * W + nx] > 0.0 && covered[ny * W + nx] < 1.0) return true;
      }
    return false;
  };
  const auto& linear = srgb8_to_linear();  // core/srgb.h
  auto edge_rmse = [&](const std::string& query) {
    FrameSettings f = protocol::RenderParams::from_query(
                          protocol::parse_query_string("width=64&height=64&camera=0&env=none&background=color&background_color=1,1,1"
                                                       "&tonemap=linear&stage=none&" + query),
                          protocol::Limits{})
                          .frame_settings();
    RenderResult res = r.render(*gpu, f);
    EXPECT_EQ(res.rgba8.size(), size_t(W) * H * 4) << query;
    double se = 0;
    int n = 0;
    for (uint32_t y = 0; y < H; ++y)
      for (uint32_t x = 0; x < W; ++x)
        if (band(x, y)) {
          const double d = linear[res.rgba8[(size_t(y) * W + x) * 4 + 1]] - (1.0 - covered[y * W + x]);
          se += d * d, ++n;
        }
    std::string ran;
    for (const auto& e : res.effects)
      if (e.added) ran += e.name + "=" + e.rung + " ";
    const double e = std::sqrt(se / std::max(n, 1));
    std::printf("%-40s edge RMSE %.4f over %d pixels (%s)\n", query.c_str(), e, n, ran.c_str());
    return e;
  };
  const double balanced = edge_rmse("quality=balanced"), balanced_none = edge_rmse("quality=balanced&effects=aa:none");
  const double reference = edge_rmse("quality=reference&trace_samples=64");
  EXPECT_LT(balanced, 0.7 * balanced_none);
  EXPECT_LT(reference, 0.2 * balanced_none);  // aa:none's staircase: the path tracer has no unjittered form
  EXPECT_GT(balanced_none, 0.1);  // the staircase is there to remove
  EXPECT_EQ(r.nonfinite_values(), 0u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}
