// The effect registry and the render path, proved with the `none` effect (renderer/effects/
// none.cpp): it runs only when asked, in its stage, culled with what it feeds, and a long chain
// of its passes gets a GPU time for every pass.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>

#include "core/effect_param.h"
#include "options.h"
#include "render_params.h"
#include "renderer.h"
#include "scene/default_scene.h"
#include "validated_renderer.h"

using namespace showroom;

namespace {
FrameSettings frame(uint32_t w, uint32_t h) {
  FrameSettings f;
  f.width = w;
  f.height = h;
  return f;
}
std::vector<std::string> names(const RenderResult& r) {
  std::vector<std::string> n;
  for (auto& p : r.passes) n.push_back(p.name);
  return n;
}
const effects::EffectRun* run_of(const RenderResult& r, const std::string& name) {
  for (auto& e : r.effects)
    if (e.name == name) return &e;
  return nullptr;
}
struct Fixture {
  scene::Scene scene = scene::default_scene();
  std::unique_ptr<GpuScene> gpu = test::renderer().upload(scene);
};
Fixture& fixture() {
  static Fixture f;
  return f;
}
}  // namespace

TEST(Effects, NoneRunsOnlyWhenAskedAndChangesNothing) {
  auto& r = test::renderer();
  auto plain = r.render(*fixture().gpu, frame(64, 48));
  ASSERT_NE(run_of(plain, "none"), nullptr);
  EXPECT_FALSE(run_of(plain, "none")->added);
  EXPECT_NE(run_of(plain, "none")->why.find("does not turn it on"), std::string::npos) << run_of(plain, "none")->why;
  auto n = names(plain);
  EXPECT_EQ(std::find(n.begin(), n.end(), "none.copy"), n.end());

  FrameSettings asked = frame(64, 48);
  asked.effects["none"].rung = "copy";
  auto with = r.render(*fixture().gpu, asked);
  ASSERT_TRUE(run_of(with, "none")->added);
  EXPECT_EQ(run_of(with, "none")->rung, "copy");
  n = names(with);
  auto copy = std::find(n.begin(), n.end(), "none.copy");
  ASSERT_NE(copy, n.end());
  // A post effect: after the HDR image is made (combine, blend), before tone mapping.
  EXPECT_LT(std::find(n.begin(), n.end(), "combine"), copy);
  EXPECT_LT(std::find(n.begin(), n.end(), "forward_blend"), copy);
  EXPECT_GT(std::find(n.begin(), n.end(), "tonemap"), copy);
  EXPECT_EQ(with.rgba8, plain.rgba8);  // a copy of half floats is exact

  // The same copy as a compute shader (image load and store): the same picture.
  asked.effects["none"].rung = "copy-compute";
  auto computed = r.render(*fixture().gpu, asked);
  n = names(computed);
  EXPECT_NE(std::find(n.begin(), n.end(), "none.copy-compute"), n.end());
  EXPECT_EQ(std::find(n.begin(), n.end(), "none.copy"), n.end());
  EXPECT_EQ(computed.rgba8, plain.rgba8);

  asked.effects["none"].enabled = false;
  auto off = r.render(*fixture().gpu, asked);
  EXPECT_FALSE(run_of(off, "none")->added);
  EXPECT_NE(run_of(off, "none")->why.find("turned it off"), std::string::npos);
  EXPECT_EQ(r.context().validation_messages(), 0u);
}

// What no requested output needs is culled: an effect on the HDR image does not run for depth.
TEST(Effects, AnEffectsPassesAreCulledWithWhatTheyFeed) {
  auto& r = test::renderer();
  FrameSettings depth = frame(32, 32);
  depth.outputs = {Output::depth};
  depth.color = ColorEncoding::linear_hdr;
  depth.format = ImageFormat::exr;
  depth.effects["none"].rung = "copy";
  auto res = r.render(*fixture().gpu, depth);
  EXPECT_TRUE(run_of(res, "none")->added);  // declared...
  auto n = names(res);
  EXPECT_EQ(std::find(n.begin(), n.end(), "none.copy"), n.end());  // ...and culled
  auto j = r.explain(*fixture().gpu, depth);
  bool culled = false;
  for (auto& p : j["passes"])
    if (p["name"] == "none.copy") culled = !p["runs"].get<bool>();
  EXPECT_TRUE(culled) << j.dump();
  ASSERT_TRUE(j.contains("effects"));
}

TEST(Effects, UnknownEffectOrRungIsAnInputErrorThatListsTheValidOnes) {
  FrameSettings f = frame(16, 16);
  f.effects["none"].rung = "bogus";
  try {
    test::renderer().render(*fixture().gpu, f);
    ADD_FAILURE() << "rendered with a bogus rung";
  } catch (const RenderError& e) {
    EXPECT_EQ(e.kind, ErrorKind::invalid_input);
    EXPECT_NE(std::string(e.what()).find("copy, chain"), std::string::npos) << e.what();
  }
  FrameSettings g = frame(16, 16);
  g.effects["bogus"] = {};
  try {
    test::renderer().render(*fixture().gpu, g);
    ADD_FAILURE() << "rendered with a bogus effect";
  } catch (const RenderError& e) {
    EXPECT_NE(std::string(e.what()).find("none"), std::string::npos) << e.what();
  }
}

// Timestamps were a fixed pool of 64 queries: past 32 passes every pass reported 0 ms. Forty
// copies and the deferred passes: every one gets a time.
TEST(Effects, FortyPassGraphReportsATimeForEveryPass) {
  auto& r = test::renderer();
  if (!r.context().timestamps_supported()) GTEST_SKIP() << "no timestamps on this device";
  FrameSettings f = frame(32, 32);
  f.effects["none"].rung = "chain";
  auto res = r.render(*fixture().gpu, f);
  ASSERT_GE(res.passes.size(), 44u);
  size_t copies = 0;
  for (auto& p : res.passes) {
    EXPECT_GT(p.gpu_ms, 0.0) << p.name;
    copies += p.name.rfind("none.copy.", 0) == 0;
  }
  EXPECT_EQ(copies, 40u);
  EXPECT_EQ(r.context().validation_messages(), 0u);
  EXPECT_EQ(r.nonfinite_values(), 0u);
}

// Every effect says which blackboard keys it reads and writes, and the registry's order serves
// each read: the catalog shows them, and the same declarations in another order are refused.
TEST(Effects, BlackboardKeysAreDeclaredAndServedInOrder) {
  nlohmann::json catalog = test::renderer().effects_catalog();
  std::map<std::string, nlohmann::json> by_name;
  for (auto& e : catalog) by_name[e["name"]] = e["blackboard"];
  EXPECT_EQ(by_name.at("ao")["writes"], nlohmann::json({"ao", "ao.half"}));
  EXPECT_EQ(by_name.at("sss")["reads"], nlohmann::json({"gbuffer.depth", "gbuffer.normal", "lighting.diffuse"}));
  EXPECT_TRUE(by_name.at("ibl")["optional_reads"].size() >= 2);
  using showroom::effects::EffectInfo;
  using showroom::effects::Stage;
  EffectInfo writer{"writer", "", Stage::before_lighting}, reader{"reader", "", Stage::before_lighting};
  writer.writes = {"thing"};
  reader.reads = {"thing", "gbuffer.normal"};
  EXPECT_NO_THROW(showroom::effects::check_blackboard({&writer, &reader}));
  try {
    showroom::effects::check_blackboard({&reader, &writer});  // the reader first: nothing wrote it yet
    ADD_FAILURE() << "a read before its writer was accepted";
  } catch (const std::logic_error& e) {
    EXPECT_NE(std::string(e.what()).find("reader reads thing"), std::string::npos) << e.what();
  }
  // A later stage sees an earlier stage's writes whatever the order; the render path's hdr comes
  // only from Stage::post on.
  EffectInfo post{"post", "", Stage::post};
  post.reads = {"thing", "hdr"};
  EXPECT_NO_THROW(showroom::effects::check_blackboard({&post, &writer}));
  reader.reads = {"hdr"};
  EXPECT_THROW(showroom::effects::check_blackboard({&reader}), std::logic_error);
  writer.writes = {"probes.cube*"};
  reader.reads = {"probes.cube3"};
  EXPECT_NO_THROW(showroom::effects::check_blackboard({&writer, &reader}));
}

// Each effect's parameters are declared in its own renderer/effects/<effect>_params.h: every one
// belongs to an effect of the registry, has a fallback in its range (or a computed one the docs
// describe), and is a query parameter of the option table with the declaration's range.
TEST(Effects, DeclaredParametersBelongToRegistryEffectsAndAreOptions) {
  nlohmann::json catalog = test::renderer().effects_catalog();
  std::set<std::string> effects, names;
  for (auto& e : catalog) effects.insert(e["name"]);
  size_t count = 0;
  for (std::span<const showroom::EffectParam> params : showroom::all_effect_params())
    for (const showroom::EffectParam& p : params) {
      ++count;
      EXPECT_TRUE(effects.count(p.effect)) << p.name;
      EXPECT_TRUE(names.insert(p.name).second) << p.name << " declared twice";
      EXPECT_LE(p.min, p.max) << p.name;
      if (!std::isnan(p.fallback)) {
        EXPECT_GE(p.fallback, p.min) << p.name;
        EXPECT_LE(p.fallback, p.max) << p.name;
      }
      EXPECT_FALSE(std::string(p.default_text).empty()) << p.name;
      const showroom::protocol::OptionSpec* o = showroom::protocol::find_option(p.name);
      ASSERT_NE(o, nullptr) << p.name;
      EXPECT_EQ(o->min, p.min) << p.name;
      EXPECT_EQ(o->max, p.max) << p.name;
      EXPECT_EQ(o->help, p.help) << p.name;
      // A request's value reaches the effect's settings under the declared key.
      const double v = std::clamp(2.0, p.min, p.max);  // 1 or 2: in every range declared
      auto rp = showroom::protocol::RenderParams::from_query({{p.name, v == 1.0 ? "1" : "2"}}, showroom::protocol::Limits{});
      EXPECT_EQ(rp.frame_settings().effects.at(p.effect).params.at(p.key), v) << p.name;
    }
  EXPECT_GE(count, 10u);
}

// An effect's outputs are its own declarations: each is an output a request may name, its image
// is the blackboard key the effect declares it writes, and without the effect the frame gets the
// declared fallback from a pass of the declared name.
TEST(Effects, DeclaredOutputsAreServedAndFallBackWithoutTheirEffect) {
  nlohmann::json catalog = test::renderer().effects_catalog();
  const protocol::OptionSpec* output_option = protocol::find_option("output");
  ASSERT_NE(output_option, nullptr);
  size_t count = 0;
  for (std::span<const EffectOutput> outputs : all_effect_outputs())
    for (const EffectOutput& d : outputs) {
      ++count;
      auto entry = std::find_if(catalog.begin(), catalog.end(), [&](auto& e) { return e["name"] == d.effect; });
      ASSERT_NE(entry, catalog.end()) << d.name;
      const auto& writes = (*entry)["blackboard"]["writes"];
      EXPECT_NE(std::find(writes.begin(), writes.end(), d.key), writes.end()) << d.name << " is not a key its effect writes";
      std::optional<Output> o = find_output(d.name);
      ASSERT_TRUE(o) << d.name;
      EXPECT_EQ(effect_output(*o), &d);
      EXPECT_EQ(channel_names(*o).size(), size_t(d.channels)) << d.name;
      EXPECT_NE(std::find(output_option->choices.begin(), output_option->choices.end(), d.name), output_option->choices.end())
          << d.name << " is not among output='s choices";

      FrameSettings f = frame(16, 16);
      f.outputs = {*o};
      f.effects[d.effect].enabled = false;
      RenderResult off = test::renderer().render(*fixture().gpu, f);
      ASSERT_NE(off.layer(*o), nullptr);
      for (float v : off.layer(*o)->data) ASSERT_EQ(v, float(d.fallback)) << d.name;
      EXPECT_TRUE(std::any_of(off.passes.begin(), off.passes.end(), [&](auto& p) { return p.name == d.fallback_pass; })) << d.name;
    }
  EXPECT_GE(count, 2u);  // ao and shadow
}
