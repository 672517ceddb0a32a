// Deferred lighting: every light and the studio ambient, into diffuse and specular HDR targets,
// or with combine's sum straight into the HDR image.
#include "passes/passes.h"
#include "vk/spirv_reflect.h"

#include <algorithm>
#include <chrono>
#include <stdexcept>

namespace showroom::passes {

namespace {
// The lighting's inputs: each of lighting.glsl's samplers by name (its binding is the shader's,
// reflected from the SPIR-V), the blackboard keys that fill it (the first one present), and the
// SR_INPUT_* bit that tells the shaders one was. An optional input no key fills binds a 1x1 white
// texel (a black cube for a cube). A new input is a row here and a sampler there; an effect that
// feeds one writes its key.
struct LightingInput {
  const char* sampler;
  std::initializer_list<const char*> keys;
  bool required;  // the render path's own: the G-buffer, the DFG table, the combined form's backdrop
  uint32_t bit;
  bool linear;    // sampled linearly (the pass's filter is point)
  bool cube = false;
};
const LightingInput kInputs[] = {
    {"gbuffer_depth", {"gbuffer.depth"}, true, 0, false},
    {"gbuffer_albedo", {"gbuffer.albedo"}, true, 0, false},
    {"gbuffer_normal", {"gbuffer.normal"}, true, 0, false},
    {"gbuffer_material", {"gbuffer.material"}, true, 0, false},
    {"gbuffer_emission", {"gbuffer.emission"}, true, 0, false},
    {"gbuffer_coat", {"gbuffer.coat"}, false, SR_INPUT_COAT, false},
    {"gbuffer_sheen", {"gbuffer.sheen"}, false, SR_INPUT_SHEEN, false},
    {"environment_dfg", {"environment.dfg"}, true, 0, true},
    {"ao", {"ao.half", "ao"}, false, 0, false},  // half size packed with view z (upsampled inline), or frame size
    {"shadow", {"shadow"}, false, 0, false},
    {"shadow_1", {"shadow.1"}, false, 0, false},  // the lights of LightData::shadow_disk.x 1..3
    {"shadow_2", {"shadow.2"}, false, 0, false},
    {"shadow_3", {"shadow.3"}, false, 0, false},
    {"shadow_thickness", {"shadow.thickness"}, false, SR_INPUT_THICKNESS, false},
    {"ambient_diffuse", {"ambient.diffuse"}, false, SR_INPUT_AMBIENT_MAPS, false},
    {"ambient_specular", {"ambient.specular"}, false, SR_INPUT_AMBIENT_MAPS, false},
    {"ambient_added", {"ambient.added.half", "ambient.added"}, false, SR_INPUT_AMBIENT_ADDED, false},  // as the ao's
    {"ambient_cube", {"ambient.cube"}, false, SR_INPUT_AMBIENT_CUBE, true, true},  // the ibl effect's, looked up here
    {"probe_cube0", {"probes.cube0"}, false, 0, true, true},  // the probes effect's, reflected with ambient_cube
    {"probe_cube1", {"probes.cube1"}, false, 0, true, true},
    {"probe_cube2", {"probes.cube2"}, false, 0, true, true},
    {"probe_cube3", {"probes.cube3"}, false, 0, true, true},
    {"backdrop_source", {"lighting.backdrop_source"}, true, 0, true},  // the combined form's (CombinePass::backdrop_source)
};

const LightingInput& input_row(const std::string& sampler) {
  for (const LightingInput& in : kInputs)
    if (sampler == in.sampler) return in;
  throw std::logic_error("lighting: sampler " + sampler + " has no row in lighting.cpp's input table");
}

// The shader's set-1 samplers in binding order, each with its row.
std::vector<std::string> reflect_samplers(const char* shader) {
  std::vector<vk::SpirvBinding> b = vk::reflect_bindings(shader);
  b.erase(std::remove_if(b.begin(), b.end(), [](const vk::SpirvBinding& x) { return x.set != 1; }), b.end());
  std::sort(b.begin(), b.end(), [](auto& x, auto& y) { return x.binding < y.binding; });
  std::vector<std::string> names;
  for (size_t i = 0; i < b.size(); ++i) {
    if (b[i].binding != i || b[i].type != VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER)
      throw std::logic_error(std::string(shader) + ": set 1 must be samplers at bindings 0..n-1");
    input_row(b[i].name);
    names.push_back(b[i].name);
  }
  if (names.empty() || names[0] != "gbuffer_depth")
    throw std::logic_error(std::string(shader) + ": binding 0 must be gbuffer_depth (the pass's depth test)");
  return names;
}
}  // namespace

uint32_t lighting_input_bit(std::string_view key) {
  for (const LightingInput& in : kInputs)
    for (const char* k : in.keys)
      if (key == k) return in.bit;
  return 0;
}

LightingPass::LightingPass(VkDevice device, const SharedLayouts& shared) : device_(device), shared_(shared) {
  samplers_[0] = reflect_samplers("lighting.frag");
  samplers_[1] = reflect_samplers("lighting_combined.frag");
  for (int form = 0; form < 2; ++form)
    for (size_t i = 0; i < samplers_[form].size(); ++i)
      if (input_row(samplers_[form][i]).linear) linear_[form] |= 1u << i;
  // Every row but the combined form's backdrop is a sampler of both forms.
  for (const LightingInput& in : kInputs) {
    bool apart = std::count(samplers_[0].begin(), samplers_[0].end(), in.sampler) > 0;
    bool combined = std::count(samplers_[1].begin(), samplers_[1].end(), in.sampler) > 0;
    if (!combined || (!apart && std::string_view(in.sampler) != "backdrop_source"))
      throw std::logic_error(std::string("lighting: input table row ") + in.sampler + " has no sampler in lighting.glsl");
  }
}

LightingPass::~LightingPass() {
  for (auto& c : compiling_) c.wait();
}

void LightingPass::compile_ahead(const FrameSetup& f, const NamedResources& board, bool combined, uint32_t extra) const {
  std::erase_if(compiling_, [](const std::future<void>& c) { return c.wait_for(std::chrono::seconds(0)) == std::future_status::ready; });
  const FullscreenPass& v = variant(features(f, board.count("ao.half") > 0, board.count("ambient.added.half") > 0) | extra, combined);
  if (v.compiled()) return;
  compiling_.push_back(std::async(std::launch::async, [&v] {
    try {
      v.compile();
    } catch (...) {  // the render thread's record compiles it again and reports the error
    }
  }));
}

const FullscreenPass& LightingPass::variant(uint32_t features, bool combined) const {
  auto& v = variants_[{features, combined}];
  if (!v) {
    VkFormat combined_format = (features & SR_FEATURE_DISPLAY) ? kDisplayFormat : kHdrFormat;
    std::vector<VkFormat> outputs = combined ? std::vector<VkFormat>{combined_format} : std::vector<VkFormat>{kHdrFormat, kHdrFormat};
    v = std::make_unique<FullscreenPass>(device_, shared_, combined ? "lighting_combined.frag" : "lighting.frag",
                                         uint32_t(samplers_[combined].size()), outputs, FullscreenPass::Filter::point,
                                         VK_FORMAT_UNDEFINED, linear_[combined],
                                         FullscreenPass::Pixels::geometry,  // nothing is lit where nothing was drawn: the clear
                                         vk::SpecConstants{{SR_FEATURES_CONSTANT_ID, features}});
  }
  return *v;
}

uint32_t LightingPass::light_features(const FrameSetup& f) {
  uint32_t b = f.constants.shading.x == SR_SPECULAR_BLINN_PHONG ? SR_FEATURE_BLINN_PHONG : 0u;
  for (const scene::Light& l : f.lights)
    if (l.type != scene::LightType::directional) b |= SR_FEATURE_LOCAL_LIGHTS;
  return b;
}

uint32_t LightingPass::features(const FrameSetup& f, bool ao_half, bool added_half) {
  const gpu::FrameUniforms& c = f.constants;
  uint32_t b = 0;
  if (c.inputs.x & SR_INPUT_COAT) b |= SR_FEATURE_COAT;
  if (c.inputs.x & SR_INPUT_SHEEN) b |= SR_FEATURE_SHEEN;
  if ((c.counts.w & 3) == SR_STAGE_CATCHER) b |= SR_FEATURE_CATCHER;
  if (c.inputs.x & SR_INPUT_AMBIENT_MAPS) b |= SR_FEATURE_AMBIENT_MAPS;
  if (c.inputs.x & SR_INPUT_AMBIENT_CUBE)
    b |= SR_FEATURE_AMBIENT_CUBE | uint32_t(std::clamp(c.probes.count.x, 0, SR_MAX_PROBES)) << SR_FEATURE_PROBES_SHIFT;
  if (c.inputs.x & SR_INPUT_AMBIENT_ADDED) b |= SR_FEATURE_AMBIENT_ADDED;
  b |= light_features(f);
  if (c.shading.y & SR_BOUNCE_MULTI_FIT) b |= SR_FEATURE_BOUNCE;
  if (ao_half) b |= SR_FEATURE_AO_HALF;
  if (added_half) b |= SR_FEATURE_ADDED_HALF;
  return b;
}

std::vector<ResourceId> LightingPass::inputs(FrameGraph& g, const FrameSetup& f, const NamedResources& board, bool combined,
                                             ResourceId backdrop) const {
  // The lighting's own inputs beside the effects' board: the DFG table, and the combined form's backdrop.
  const std::pair<std::string_view, ResourceId> own[] = {
      {"environment.dfg", g.import_image("environment.dfg", *f.dfg, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL)},
      {"lighting.backdrop_source", backdrop}};
  auto find = [&](std::string_view key) {
    for (auto& [k, id] : own)
      if (k == key) return id;
    auto it = board.find(std::string(key));
    return it == board.end() ? ResourceId{} : it->second;
  };
  ResourceId white, black_cube;
  std::vector<ResourceId> out;
  for (const std::string& sampler : samplers_[combined]) {
    const LightingInput& in = input_row(sampler);
    ResourceId id;
    for (const char* key : in.keys)
      if (!id.valid()) id = find(key);
    if (!id.valid() && in.required) throw std::logic_error(std::string("lighting: no ") + *in.keys.begin() + " for " + sampler);
    if (!id.valid() && in.cube) {
      if (!black_cube.valid()) black_cube = g.import_image("environment.none", *f.black_cube, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
      id = black_cube;
    } else if (!id.valid()) {
      if (!white.valid()) white = g.import_image("white", *f.white, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
      id = white;
    }
    out.push_back(id);
  }
  return out;
}

namespace {
// The pass's declaration and recording, both forms: `writes` are its colour targets; `pipeline`
// gives the variant for the lighting's features (LightingPass::features), which the form adds to.
// `ao`, `added`: the ambient visibility's and the added ambient light's inputs (their sizes pick
// the upsampling variant).
void add_lighting_pass(FrameGraph& g, const FrameSetup& f, const std::vector<ResourceId>& inputs, size_t ao, size_t added,
                       const std::vector<ResourceId>& writes, std::function<const FullscreenPass&(uint32_t features)> pipeline) {
  g.add_pass(
      "lighting",
      [&](PassBuilder& b) {
        b.read(inputs[0], Use::depth_test_sampled);
        for (size_t i = 1; i < inputs.size(); ++i) b.read(inputs[i]);
        for (ResourceId w : writes) b.write_color(w, true);
      },
      [&f, inputs, ao, added, pipeline, w = g.width(), h = g.height()](VkCommandBuffer cmd, const PassResources& res) {
        // The variant is chosen here, once the effects have set the frame's constants.
        auto half = [&](size_t i) {
          const vk::Image& image = res.image(inputs[i]);
          return !(image.width() == w && image.height() == h) && !(image.width() == 1 && image.height() == 1);
        };
        pipeline(LightingPass::features(f, half(ao), half(added))).record(cmd, res, f, inputs);
      });
}
size_t index_of(const std::vector<std::string>& names, const char* name) {
  return size_t(std::find(names.begin(), names.end(), name) - names.begin());
}
}  // namespace

LightTargets LightingPass::add(FrameGraph& g, const FrameSetup& f, const NamedResources& board) const {
  LightTargets t;
  t.diffuse = g.create_image("light.diffuse", kHdrFormat);
  t.specular = g.create_image("light.specular", kHdrFormat);
  compile_ahead(f, board, false, 0);
  add_lighting_pass(g, f, inputs(g, f, board, false, {}), index_of(samplers_[0], "ao"), index_of(samplers_[0], "ambient_added"), {t.diffuse, t.specular},
                    [this](uint32_t features) -> const FullscreenPass& { return variant(features, false); });
  return t;
}

ResourceId LightingPass::add_combined(FrameGraph& g, const FrameSetup& f, const NamedResources& board, ResourceId backdrop,
                                      bool display) const {
  ResourceId hdr = display ? g.create_image("color", kDisplayFormat) : g.create_image("hdr", kHdrFormat);
  compile_ahead(f, board, true, CombinePass::features(f) | (display ? SR_FEATURE_DISPLAY : 0));
  add_lighting_pass(g, f, inputs(g, f, board, true, backdrop), index_of(samplers_[1], "ao"), index_of(samplers_[1], "ambient_added"), {hdr}, [this, &f, display](uint32_t features) -> const FullscreenPass& {
    return variant(features | CombinePass::features(f) | (display ? SR_FEATURE_DISPLAY : 0), true);
  });
  return hdr;
}

}  // namespace showroom::passes

namespace showroom::passes {

namespace {
struct FillPush {
  float value[4];
  int32_t extent[4];
};
}  // namespace

ConstantPass::ConstantPass(VkDevice device, const SharedLayouts& shared)
    : scalar_(device, shared, "fill_r32f.comp", {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE}, sizeof(FillPush)),
      colour_(device, shared, "fill.comp", {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE}, sizeof(FillPush)) {}

ResourceId ConstantPass::add(FrameGraph& g, const FrameSetup& f, const std::string& name, float value, int channels) const {
  if (channels != 1 && channels != 3) throw std::logic_error("a constant image of 1 or 3 channels");
  const ComputePass& pass = channels == 1 ? scalar_ : colour_;
  ResourceId out = g.create_image(name, channels == 1 ? VK_FORMAT_R32_SFLOAT : kHdrFormat);
  FillPush push{{value, value, value, 1.0f}, {int32_t(g.width()), int32_t(g.height()), 0, 0}};
  uint32_t gx = (g.width() + 7) / 8, gy = (g.height() + 7) / 8;
  g.add_pass(
      name, [&](PassBuilder& b) { b.write(out, Use::storage_write); },
      [&pass, &f, out, push, gx, gy](VkCommandBuffer cmd, const PassResources& res) {
        pass.dispatch(cmd, f, {Binding::storage(res.view(out))}, &push, gx, gy);
      },
      PassKind::compute);
  return out;
}

}  // namespace showroom::passes
