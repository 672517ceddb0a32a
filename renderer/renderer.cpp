#include "core/clock.h"
#include "renderer.h"

#include "core/cancel.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <iomanip>
#include <array>
#include <bit>
#include <cstdio>
#include <cstring>
#include <glm/gtc/packing.hpp>

#include "camera.h"
#include "core/effect_param.h"
#include "core/memory_budget.h"
#include "device_resources.h"
#include "graph_pool.h"
#include "output_decoder.h"
#include "render_frame.h"
#include "shared_structs.h"
#include "studio.h"
#include "vk/pipeline.h"

namespace showroom {


uint64_t estimate_frame_bytes(const FrameSettings& params) {
  // Every image the graph can declare, in bytes per pixel: G-buffer depth, albedo, normal,
  // material, emission (4+8+8+4+8), diffuse and specular (8+8), HDR (8), display (4), ids (8),
  // AOV depth, position, normal (4+16+16), ao at full resolution: view z, raw, blurred (4+4+4), the ibl
  // effect's ambient diffuse and specular (8+8). test_aovs checks it against the real plan.
  constexpr uint64_t kGraphBytesPerPixel = 132;
  uint64_t per_pixel = kGraphBytesPerPixel;
  bool exr = params.format == ImageFormat::exr;  // float layers, not RGBA8
  for (Output o : params.outputs) {
    uint64_t channels = channel_names(o).size();
    per_pixel += 16;  // the readback, at most RGBA32F
    if (exr) per_pixel += channels * 4 * 3;  // the float layer, the interleaved image, the encoded file
  }
  if (!exr) per_pixel += 4 * 3;  // the RGBA8 copy, the encoder's rows, the encoded file
  // A path-traced colour (quality=reference, or the pathtrace effect named).
  auto pt = params.effects.find("pathtrace");
  bool traced = pt != params.effects.end() ? pt->second.enabled && (!pt->second.rung.empty() || params.quality == Quality::reference)
                                           : params.quality == Quality::reference;
  if (traced) per_pixel += kPathTracedBytesPerPixel;
  return mul_sat(uint64_t(params.width) * uint64_t(params.height), per_pixel);
}

uint64_t estimate_refinement_bytes(const FrameSettings& params) {
  uint64_t per_pixel = 40;
  for (Output o : params.outputs)
    if (o != Output::color) per_pixel += channel_names(o).size() * 4;
  return mul_sat(uint64_t(params.width) * uint64_t(params.height), per_pixel);
}

Renderer::Renderer(const vk::ContextOptions& options) : dev_(std::make_unique<DeviceResources>(options)) {
  VkDevice dev = dev_->device();
  const passes::SharedLayouts& layouts = dev_->layouts();
  gbuffer_ = std::make_unique<passes::GBufferPass>(dev, layouts);
  stage_ = std::make_unique<passes::StagePass>(dev, layouts);
  lighting_ = std::make_unique<passes::LightingPass>(dev, layouts);
  combine_ = std::make_unique<passes::CombinePass>(dev, layouts);
  forward_ = std::make_unique<passes::ForwardBlendPass>(dev, layouts);
  tonemap_ = std::make_unique<passes::TonemapPass>(dev, layouts);
  ids_ = std::make_unique<passes::IdsPass>(dev, layouts);
  aovs_ = std::make_unique<passes::AovPasses>(dev, layouts);
  constant_ = std::make_unique<passes::ConstantPass>(dev, layouts);
  effects_ = effects::create_effects({dev, layouts, dev_->context()});
  baker_ = std::make_unique<environment::EnvironmentBaker>(dev_->context(), dev_->command_pool(), layouts,
                                                           dev_->frame_setup().frame_set, dev_->linear_sampler());
}

const environment::GpuEnvironment& Renderer::add_environment(const std::string& id, environment::EnvironmentImage image) {
  if (std::string why = environment::invalid_reason(image); !why.empty()) throw invalid_input("environment " + quote(id) + ": " + why);
  if (image.width > environment::kMaxKeptWidth) image = environment::downsampled(std::move(image), environment::kMaxKeptWidth);
  auto env = baker_->bake(image);
  vkDeviceWaitIdle(dev_->device());  // no frame in flight uses a replaced one
  return *(environments_[id] = std::move(env));
}

bool Renderer::remove_environment(const std::string& id) {
  vkDeviceWaitIdle(dev_->device());
  return environments_.erase(id) > 0;
}

bool Renderer::has_environment(const std::string& id) const { return environments_.count(id) > 0; }

const environment::GpuEnvironment& Renderer::studio_environment() {
  if (auto it = environments_.find("studio"); it != environments_.end()) return *it->second;
  return add_environment("studio", environment::studio());
}

const environment::GpuEnvironment* Renderer::frame_environment(const EnvironmentSettings& s) {
  if (s.id == "none") return nullptr;
  if (s.id == "studio") return &studio_environment();
  auto it = environments_.find(s.id);
  if (it == environments_.end()) {
    std::string known = "studio, none";
    for (auto& [id, e] : environments_)
      if (id != "studio") known += ", " + id;
    throw invalid_input("no environment " + quote(s.id) + "; there are: " + known);
  }
  return it->second.get();
}

Renderer::~Renderer() { vkDeviceWaitIdle(dev_->device()); }

std::unique_ptr<GpuScene> Renderer::upload(const scene::Scene& scene) {
  UploadContext up{&dev_->context(), dev_->command_pool(), dev_->layouts().material, dev_->white().view(), dev_->material_sampler()};
  return std::make_unique<GpuScene>(up, scene);
}

std::unique_ptr<GpuScene> Renderer::upload(std::shared_ptr<const scene::Scene> scene) {
  UploadContext up{&dev_->context(), dev_->command_pool(), dev_->layouts().material, dev_->white().view(), dev_->material_sampler()};
  return std::make_unique<GpuScene>(up, std::move(scene));
}

namespace {
// Whether a sphere reaches into the frustum of a view-projection (Vulkan clip space, 0 <= z <= w;
// planes after Gribb and Hartmann). A plane that degenerates (an infinite far plane) cuts nothing;
// a NaN keeps the sphere.
bool sphere_in_frustum(const glm::mat4& vp, glm::vec3 centre, float radius) {
  glm::mat4 rows = glm::transpose(vp);
  const glm::vec4 planes[] = {rows[3] + rows[0], rows[3] - rows[0], rows[3] + rows[1], rows[3] - rows[1], rows[2], rows[3] - rows[2]};
  for (const glm::vec4& p : planes) {
    float len = glm::length(glm::vec3(p));
    if (!(len > 1e-30f)) continue;
    if ((glm::dot(glm::vec3(p), centre) + p.w) / len < -radius) return false;
  }
  return true;
}

// The lights that can reach what the view sees: a point or spot light whose range misses the
// frustum lights no visible point, and a light that emits nothing lights none; neither costs
// the light loop anything.
std::vector<scene::Light> lights_in_view(std::vector<scene::Light> lights, const glm::mat4& view_proj) {
  std::erase_if(lights, [&](const scene::Light& l) {
    if (!(l.intensity > 0.0f) || !(glm::max(l.color.r, glm::max(l.color.g, l.color.b)) > 0.0f)) return true;
    return l.type != scene::LightType::directional && l.range > 0.0f && !sphere_in_frustum(view_proj, l.position, l.range);
  });
  return lights;
}
}  // namespace

// The back light each subsurface profile lets through (FrameUniforms::transmittance and
// attenuation): its tint, and the seed article's Beer-Lambert sigma and thickness (none: thin),
// finite, the tint in [0, 1]; lighting.glsl takes exp(-sigma d).
namespace {
void subsurface_constants(gpu::FrameUniforms& u, const scene::Scene& scene) {
  auto finite_in = [](glm::vec3 v, float hi) {
    for (int c = 0; c < 3; ++c) v[c] = std::isfinite(v[c]) ? std::clamp(v[c], 0.0f, hi) : 0.0f;
    return v;
  };
  for (size_t i = 0; i < scene.subsurface_profiles.size() && i + 1 < SR_MAX_SSS_PROFILES; ++i) {
    const scene::SubsurfaceProfile& p = scene.subsurface_profiles[i];
    // A volume of thickness 0 is thin-walled (KHR_materials_volume): nothing absorbs, whatever
    // path the shadow map sees.
    bool absorbs = p.distance_based && std::isfinite(p.thickness) && p.thickness > 0.0f;
    float thickness = absorbs ? std::clamp(p.thickness, 0.0f, 3.4e38f) : 0.0f;
    u.transmittance[i + 1] = glm::vec4(finite_in(p.tint, 1.0f), thickness);
    u.attenuation[i + 1] = glm::vec4(absorbs ? finite_in(p.sigma, 3.4e38f) : glm::vec3(0.0f), 0.0f);
  }
}
}  // namespace

std::vector<ResourceId> Renderer::build_graph(FrameGraph& g, passes::FrameSetup& f, const FrameSettings& params,
                                              std::vector<effects::EffectRun>* report, ResourceId* depth) const {
  // Every pass is declared; what no requested output reaches is culled by compile(). Passes
  // that depend on the scene's content are declared only when it has that content.
  // Effects come in at their stages through the blackboard: what they replace there, the passes
  // declared after them read.
  passes::GBufferTargets gb = gbuffer_->add(g, f);
  if (f.stage.drawn()) stage_->add(g, f, gb);
  effects::Blackboard board{{"gbuffer.depth", gb.depth},   {"gbuffer.albedo", gb.albedo},     {"gbuffer.normal", gb.normal},
                            {"gbuffer.material", gb.material}, {"gbuffer.emission", gb.emission}};
  if (gb.coat.valid()) board["gbuffer.coat"] = gb.coat;
  if (gb.sheen.valid()) board["gbuffer.sheen"] = gb.sheen;
  for (auto& [key, id] : board) f.constants.inputs.x |= int32_t(passes::lighting_input_bit(key));  // the effects' are set as they write
  effects::EffectFrame frame{g, f, params, board};
  effects::add_stage(effects_, effects::Stage::before_lighting, frame, *report);
  // The lighting takes its inputs from the board by name (passes/lighting.cpp's table).
  // The diffuse and specular light are kept apart only for a frame that reads them apart (their
  // AOVs, an effect on the light); else the lighting writes the HDR image itself and combine
  // draws only the backdrop.
  bool light_apart = std::any_of(params.outputs.begin(), params.outputs.end(),
                                 [](Output o) { return o == Output::diffuse || o == Output::specular; }) ||
                     effects::stage_called_for(effects_, effects::Stage::after_lighting, frame);
  passes::LightTargets light;
  ResourceId hdr, color;
  if (light_apart) {
    light = lighting_->add(g, f, board);
    board["lighting.diffuse"] = light.diffuse;
    board["lighting.specular"] = light.specular;
    effects::add_stage(effects_, effects::Stage::after_lighting, frame, *report);
    light = {board.at("lighting.diffuse"), board.at("lighting.specular")};
    hdr = combine_->add(g, f, gb, light);
  } else {
    // When nothing reads the HDR image either (a display colour, no forward-blended materials, no
    // post effect), the same pass tone-maps it: the lighting writes the display image.
    bool display = params.color == ColorEncoding::display && f.blend_draws.empty() &&
                   !effects::stage_called_for(effects_, effects::Stage::post, frame);
    ResourceId target = lighting_->add_combined(g, f, board, combine_->backdrop_source(g, f), display);
    combine_->add_backdrop(g, f, gb, target, display);
    (display ? color : hdr) = target;
    effects::add_stage(effects_, effects::Stage::after_lighting, frame, *report);  // reports why each is off
  }
  if (!color.valid()) {
    if (!f.blend_draws.empty()) forward_->add(g, f, gb.depth, hdr);
    board["hdr"] = hdr;
    effects::add_stage(effects_, effects::Stage::post, frame, *report);
    hdr = board.at("hdr");
    color = tonemap_->add(g, f, hdr);
  } else {
    effects::add_stage(effects_, effects::Stage::post, frame, *report);  // reports why each is off
  }
  board["display"] = color;
  effects::add_stage(effects_, effects::Stage::display, frame, *report);
  color = board.at("display");
  ResourceId ids = ids_->add(g, f, gb.depth);
  passes::AovTargets aov = aovs_->add(g, f, gb);
  if (depth) {  // picking reads the depth buffer itself
    *depth = gb.depth;
    g.add_output(gb.depth);
  }

  std::vector<ResourceId> sources;
  for (Output o : params.outputs) {
    ResourceId r;
    switch (o) {
      case Output::color: r = params.color == ColorEncoding::linear_hdr ? hdr : color; break;
      case Output::depth: r = aov.depth; break;
      case Output::position: r = aov.position; break;
      case Output::normal: r = aov.normal; break;
      case Output::albedo: r = gb.albedo; break;
      case Output::emission: r = gb.emission; break;
      case Output::roughness:
      case Output::metallic: r = gb.material; break;
      case Output::diffuse: r = light.diffuse; break;
      case Output::specular: r = light.specular; break;
      case Output::material_id:
      case Output::node_id: r = ids; break;
      default: {  // an effect's (core/effect_param.h's EffectOutput): its image, or what the frame has without it
        const EffectOutput* e = effect_output(o);
        if (!e) throw std::logic_error("an output with neither a render path nor an effect");
        auto it = board.find(e->key);
        r = it != board.end() ? it->second : constant_->add(g, f, e->fallback_pass, float(e->fallback), e->channels);
      }
    }
    g.add_output(r);
    sources.push_back(r);
  }
  return sources;
}

std::pair<uint32_t, const effects::Effect*> Renderer::frame_samples(const FrameSettings& params) const {
  std::pair<uint32_t, const effects::Effect*> out{1, nullptr};
  for (auto& e : effects_) {
    std::string why;
    if (const effects::Rung* rung = effects::chosen_rung(e->info(), params, &why))
      if (uint32_t n = e->frame_samples(*rung, params); n > out.first) out = {n, e.get()};
  }
  return out;
}

void Renderer::prepare_frame(Frame& fr, const GpuScene& gpu, const FrameSettings& params, bool depth_root,
                             passes::FrameSetup::Sample sample) {
  const scene::Scene& scene = gpu.scene();
  // Dynamic resolution renders the frame smaller (picks and the depth root never).
  const uint32_t full_w = uint32_t(params.width), full_h = uint32_t(params.height);
  const float scale = depth_root ? 1.0f : std::clamp(params.render_scale, 0.0f, 1.0f);
  uint32_t w = full_w, h = full_h;
  if (scale < 1.0f) {
    w = std::max(1u, uint32_t(std::lround(full_w * scale)));
    h = std::max(1u, uint32_t(std::lround(full_h * scale)));
  }
  effects::validate(effects_, params);
  View view = make_view(scene, params);
  if (sample.jitter != glm::vec2(0.0f)) {
    // The image moves by -jitter pixels, so each pixel centre sees the scene at centre + jitter:
    // a translation in NDC after the projection (perspective and orthographic alike).
    glm::mat4 t(1.0f);
    t[3][0] = -2.0f * sample.jitter.x / float(w);
    t[3][1] = -2.0f * sample.jitter.y / float(h);
    view.proj = t * view.proj;
  }
  fr.view = view;

  gpu::FrameUniforms u = frame_uniforms(view, w, h);
  std::vector<scene::Light> lights = frame_lights(scene, params);
  fr.scene_lights = lights.size();
  lights = lights_in_view(std::move(lights), view.proj * view.view);
  if (lights.size() > DeviceResources::kMaxLights) lights.resize(DeviceResources::kMaxLights);
  StageGeometry stage = frame_stage(scene, params);
  const environment::GpuEnvironment* env = frame_environment(params.environment);
  studio_constants(u, scene, params, lights, stage, env ? &env->lighting() : nullptr);
  subsurface_constants(u, scene);
  pack_lights(lights, static_cast<gpu::LightData*>(dev_->lights_buffer().mapped()));

  passes::FrameSetup& f = fr.setup;
  f = dev_->frame_setup();
  f.constants = u;
  f.constants.shading.z = int32_t(sample.index);  // the effects' noise seed (shaders/include/ao.glsl, shadows_lookup.comp)
  f.sample = sample;
  f.environment = env;
  f.dfg = &baker_->dfg();
  f.black_cube = &baker_->black_cube();
  f.gpu = &gpu;
  f.lights = lights;
  f.shadowed_light = u.counts.z;
  f.stage = stage;
  f.view = view;
  // A variant changes which material set a draw binds, nothing else: no upload, no pipeline.
  int variant = -1;
  if (!params.variant.empty()) {
    variant = scene.variant_index(params.variant);
    if (variant < 0) {
      std::string known;
      for (auto& v : scene.variants) known += (known.empty() ? "" : ", ") + v;
      throw invalid_input("the scene has no variant " + quote(params.variant) + "; it has: " +
                                  (known.empty() ? std::string("none") : known));
    }
  }
  for (const auto& o : params.materials)
    if (o.material >= scene.materials.size())
      throw invalid_input("material " + std::to_string(o.material) + " does not exist; the scene has " +
                                  std::to_string(scene.materials.size()));
  gpu.apply_material_overrides(params.materials);
  std::vector<std::pair<float, uint32_t>> blend;
  for (uint32_t i = 0; i < scene.draws.size(); ++i) {
    const scene::Draw& d = scene.draws[i];
    f.draw_material.push_back(scene.material_of(d, variant));
    const scene::Material& mat = scene.materials[f.draw_material.back()];
    f.transmissive.push_back(mat.transmission > 0.0f && mat.glow_power == 0.0f);
    if (mat.alpha_mode == scene::AlphaMode::blend || mat.transmission > 0.0f || mat.glow_power > 0.0f) {  // glass and glow: forward
      glm::vec3 c = (d.bounds_min + d.bounds_max) * 0.5f;
      blend.push_back({(view.view * glm::vec4(c, 1.0f)).z, i});  // more negative is farther
    } else {
      f.opaque_draws.push_back(i);
      f.has_coat = f.has_coat || gpu.coated(f.draw_material.back());
      f.has_sheen = f.has_sheen || gpu.sheened(f.draw_material.back());
    }
  }
  std::stable_sort(blend.begin(), blend.end(), [](auto& a, auto& b) { return a.first < b.first; });
  for (auto& [z, i] : blend) f.blend_draws.push_back(i);

  auto t = Clock::now();
  fr.graph = std::make_unique<FrameGraph>(w, h);
  fr.sources = build_graph(*fr.graph, f, params, &fr.effects, depth_root ? &fr.depth : nullptr);
  if (full_w != w || full_h != h) {  // dynamic resolution: each output brought to the full size
    std::map<ResourceId, ResourceId> upscaled;
    for (size_t i = 0; i < fr.sources.size(); ++i) {
      ResourceId& r = fr.sources[i];
      auto [it, fresh] = upscaled.try_emplace(r, 0);
      if (fresh) {
        it->second = passes::add_upscale(*fr.graph, r, full_w, full_h, params.outputs[i] == Output::color);
        fr.graph->add_output(it->second);
      }
      r = it->second;
    }
  }
  std::memcpy(dev_->frame_buffer().mapped(), &f.constants, sizeof(f.constants));  // effects may have set some
  fr.graph->compile();
  // Under validation, every float image the graph writes is checked for NaN and Inf (picks
  // render a 1x1 area and leave the rest undefined: not checked).
  if (dev_->context().validation_enabled() && !depth_root) {
    fr.graph->set_inspection([this, &fr](VkCommandBuffer cmd, ResourceId id, const vk::Image& img) {
      VkBufferImageCopy c{};  // mip 0 of layer 0
      c.bufferOffset = fr.inspect_offset.at(id);
      c.imageSubresource = {img.aspect(), 0, 0, 1};
      c.imageExtent = {img.width(), img.height(), 1};
      vkCmdCopyImageToBuffer(cmd, img.handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, inspect_buffer_.handle(), 1, &c);
    });
    VkDeviceSize total = 0;
    for (uint32_t i = 0; i < fr.graph->resources().size(); ++i)
      if (ResourceId id(i); fr.graph->inspected(id)) {
        fr.inspect_offset[id] = total;
        VkExtent2D e = fr.graph->extent(id);
        total += VkDeviceSize(e.width) * e.height * vk::format_bytes_per_pixel(fr.graph->resource(id).format);
      }
    if (inspect_buffer_.size() < total) inspect_buffer_ = vk::Buffer(dev_->context(), total, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  }
  fr.plan = fr.graph->plan_memory(dev_->context());
  fr.compile_ms = ms_since(t);
}

nlohmann::json Renderer::explain(const GpuScene& gpu, const FrameSettings& requested) {
  effects::validate(effects_, requested);
  const FrameSettings params = apply_budget(gpu, requested);
  Frame fr;
  // With several renders of the frame: the last one's graph, which resolves them.
  auto [samples, sampler] = frame_samples(params);
  prepare_frame(fr, gpu, params, false, {samples - 1, samples, glm::vec2(0.0f)});
  nlohmann::json j = fr.graph->describe(&fr.plan);
  nlohmann::json outs = nlohmann::json::array();
  for (size_t i = 0; i < params.outputs.size(); ++i)
    outs.push_back({{"output", to_string(params.outputs[i])},
                    {"image", fr.graph->resource(fr.sources[i]).name},
                    {"channels", channel_names(params.outputs[i])}});
  j["requested"] = outs;
  j["effects"] = effects_json(fr.effects);
  j["format"] = to_string(params.format);
  j["compile_ms"] = fr.compile_ms;
  // The light loop's lights: those that reach the view, of the scene's (or the studio rig's).
  j["lights"] = {{"scene", fr.scene_lights}, {"shaded", fr.setup.lights.size()}};
  return j;
}

nlohmann::json Renderer::effects_catalog() const {
  static const char* stages[] = {"before_lighting", "after_lighting", "post", "display"};
  nlohmann::json out = nlohmann::json::array();
  for (auto& e : effects_) {
    const effects::EffectInfo& info = e->info();
    nlohmann::json rungs = nlohmann::json::array(), presets = nlohmann::json::object();
    for (auto& r : info.rungs) rungs.push_back({{"name", r.name}, {"description", r.description}, {"params", r.params}});
    for (int q = 0; q < kQualityCount; ++q) {
      auto it = info.presets.find(Quality(q));
      presets[to_string(Quality(q))] = it == info.presets.end() ? "off" : it->second;
    }
    out.push_back({{"name", info.name}, {"help", info.help}, {"stage", stages[int(info.stage)]}, {"rungs", rungs},
                   {"quality", presets}, {"reference", info.reference}, {"measured_passes", info.measured_passes},
                   {"output", info.output ? nlohmann::json(to_string(*info.output)) : nlohmann::json(nullptr)},
                   {"light_transport", info.light_transport},
                   {"blackboard", {{"reads", info.reads}, {"optional_reads", info.optional_reads}, {"writes", info.writes}}}});
  }
  return out;
}

std::vector<const effects::EffectInfo*> Renderer::effect_infos() const {
  std::vector<const effects::EffectInfo*> out;
  for (auto& e : effects_) out.push_back(&e->info());
  return out;
}

const effects::EffectInfo& Renderer::effect_info(const std::string& name) const { return effects::find_effect(effects_, name).info(); }

nlohmann::json effects_json(const std::vector<effects::EffectRun>& runs) {
  nlohmann::json out = nlohmann::json::array();
  for (auto& e : runs) out.push_back({{"name", e.name}, {"added", e.added}, {"rung", e.rung}, {"why", e.why}});
  return out;
}

std::vector<PassTiming> Renderer::run_frame(Frame& fr, const std::function<void(VkCommandBuffer)>& copies) {
  FrameGraph& g = *fr.graph;
  dev_->arena().reset();
  uint32_t pass_count = g.executed_pass_count();
  if (dev_->context().timestamps_supported() && pass_count * 2 > query_capacity_) {
    // Two timestamps per pass: the pool grows to the frame (a power of two, so rarely).
    queries_.reset();
    query_capacity_ = std::max<uint32_t>(64, std::bit_ceil(pass_count * 2));
    VkQueryPoolCreateInfo qci{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qci.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qci.queryCount = query_capacity_;
    VkQueryPool qp;
    VK_CHECK(vkCreateQueryPool(dev_->device(), &qci, nullptr, &qp));
    queries_ = vk::UniqueQueryPool(dev_->device(), qp);
  }
  bool timed = bool(queries_);
  try {
    vk::submit_and_wait(dev_->context(), dev_->command_pool(), [&](VkCommandBuffer cmd) {
      if (timed) vkCmdResetQueryPool(cmd, queries_, 0, pass_count * 2);
      g.execute(fr.plan, cmd, dev_->graph_pool(), timed ? queries_.get() : VK_NULL_HANDLE, 0);
      copies(cmd);
    });
  } catch (...) {
    for (auto& e : effects_) e->frame_done(false);
    throw;
  }
  for (auto& e : effects_) e->frame_done(true);
  std::vector<uint64_t> stamps(pass_count * 2, 0);
  if (timed)
    VK_CHECK(vkGetQueryPoolResults(dev_->context().device(), queries_, 0, pass_count * 2, stamps.size() * 8, stamps.data(), 8,
                                   VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
  std::vector<PassTiming> out;
  auto names = g.executed_pass_names();
  for (uint32_t i = 0; i < pass_count; ++i) {
    double ms = timed ? double(stamps[i * 2 + 1] - stamps[i * 2]) * dev_->context().timestamp_period_ns() * 1e-6 : 0.0;
    out.push_back({names[i], ms});
  }
  return out;
}

void Renderer::count_nonfinite_images(const Frame& fr) {
  const FrameGraph& g = *fr.graph;
  inspected_last_ = fr.inspect_offset.size();
  for (auto& [id, offset] : fr.inspect_offset) {
    VkExtent2D e = g.extent(id);
    size_t texels = size_t(e.width) * e.height;
    uint64_t n = count_nonfinite(g.resource(id).format, static_cast<const uint8_t*>(inspect_buffer_.mapped()) + offset, texels);
    if (!n) continue;
    nonfinite_values_ += n;
    std::fprintf(stderr, "showroom: %llu non-finite values in %s (%ux%u)\n", (unsigned long long)n,
                 g.resource(id).name.c_str(), e.width, e.height);
  }
}

void Renderer::run_host_stages(const GpuScene& gpu, const FrameSettings& params) {
  for (auto& trace : prepare_host_stages(gpu, params)) {
    cancellation_point();
    if (auto stage = trace()) stage();
  }
}

void HostStageRun::trace() {
  auto t = Clock::now();
  try {
    for (auto& trace : traces) stagings.push_back(trace());
  } catch (...) {
    error = std::current_exception();
  }
  traces.clear();
  trace_ms += ms_since(t);
}

void HostStageRun::stage() {
  if (error) std::rethrow_exception(std::exchange(error, nullptr));
  for (auto& s : stagings) s();
  stagings.clear();
}

std::vector<effects::HostTrace> Renderer::host_traces(const GpuScene& gpu, const FrameSettings& requested) {
  effects::validate(effects_, requested);
  const FrameSettings params = apply_budget(gpu, requested);
  frame_samples(params);  // refuses what render() refuses, before rays are traced
  return prepare_host_stages(gpu, params);
}

bool Renderer::has_host_stages(const FrameSettings& params) const {
  for (auto& e : effects_) {
    std::string why;
    const effects::Rung* rung = effects::chosen_rung(e->info(), params, &why);
    if (rung && e->has_host_stage(*rung)) return true;
  }
  return false;
}

std::vector<effects::HostTrace> Renderer::prepare_host_stages(const GpuScene& gpu, const FrameSettings& params) {
  std::vector<std::pair<const effects::Effect*, const effects::Rung*>> chosen;
  for (auto& e : effects_) {
    std::string why;
    const effects::Rung* rung = effects::chosen_rung(e->info(), params, &why);
    if (rung && e->has_host_stage(*rung)) chosen.push_back({e.get(), rung});
  }
  if (chosen.empty()) return {};
  // Only where the graph keeps the pass that uploads the result (ao.reference for output=depth
  // is culled: no rays are traced).
  std::vector<std::string> running;
  {
    Frame probe;
    prepare_frame(probe, gpu, params);
    running = probe.graph->executed_pass_names();
  }
  std::erase_if(chosen, [&](auto& c) { return std::find(running.begin(), running.end(), c.first->host_pass()) == running.end(); });
  if (chosen.empty()) return {};
  // The frame's own G-buffer, read back: the same view and materials, no effects.
  FrameSettings g = params;
  g.outputs = {Output::position, Output::normal, Output::depth};
  g.color = ColorEncoding::linear_hdr;
  g.format = ImageFormat::exr;
  g.quality = Quality::off;
  g.effects.clear();
  RenderResult gb = render(gpu, g);
  effects::HostFrame hf{gpu, params, gb.width, gb.height, gb.layers.at(0).data, gb.layers.at(1).data, gb.layers.at(2).data,
                        frame_environment(params.environment)};
  std::vector<effects::HostTrace> traces;
  for (auto& [effect, rung] : chosen)
    if (auto t = effect->host(hf, *rung)) {
      // Timed where it runs (any thread); the time is kept when it is staged, on the render thread.
      traces.push_back([this, t = std::move(t), name = effect->host_pass() + ".rays"]() -> effects::HostStaging {
        auto t0 = Clock::now();
        effects::HostStaging staging = t();
        return [this, staging = std::move(staging), name, ms = ms_since(t0)] {
          staging();
          host_timings_.push_back({name, ms, true});
        };
      });
    }
  return traces;
}

std::optional<double> Renderer::rung_cost(const GpuScene& gpu, const std::string& effect, const std::string& rung,
                                          uint64_t pixels) const {
  auto scaled = [&](const std::map<uint64_t, double>& by_size) -> std::optional<double> {
    if (by_size.empty()) return std::nullopt;
    if (auto it = by_size.find(pixels); it != by_size.end()) return it->second;
    auto best = by_size.begin();  // the nearest size, by ratio
    for (auto it = by_size.begin(); it != by_size.end(); ++it)
      if (std::abs(std::log(double(it->first) / pixels)) < std::abs(std::log(double(best->first) / pixels))) best = it;
    return best->second * double(pixels) / double(best->first);
  };
  if (auto it = costs_.find({gpu.uid(), effect, rung}); it != costs_.end())
    if (auto c = scaled(it->second)) return c;
  for (auto& [key, by_size] : costs_)
    if (std::get<1>(key) == effect && std::get<2>(key) == rung)
      if (auto c = scaled(by_size)) return c;
  return std::nullopt;
}

void Renderer::record_costs(const GpuScene& gpu, const RenderResult& r) {
  if (r.samples > 1) return;  // its passes' times sum over the samples: not one frame's cost
  uint64_t pixels = uint64_t(r.width) * r.height;
  for (auto& run : r.effects) {
    if (!run.added) continue;
    bool ran = false;
    double ms = effects::effect_gpu_ms(r.passes, effect_info(run.name), &ran);
    if (!ran) continue;  // culled: nothing measured
    double& slot = costs_[{gpu.uid(), run.name, run.rung}][pixels];
    slot = slot > 0 ? 0.5 * slot + 0.5 * ms : ms;  // a running average: frames vary
  }
}

FrameSettings Renderer::apply_budget(const GpuScene& gpu, const FrameSettings& params) {
  FrameSettings out = params;
  out.budget_ms.reset();
  if (!params.budget_ms) return out;
  uint64_t pixels = uint64_t(params.width) * params.height;
  double left = *params.budget_ms;
  std::ostringstream budget;
  budget << "budget_ms=" << *params.budget_ms;
  for (auto& e : effects_) {
    const effects::EffectInfo& info = e->info();
    auto named = params.effects.find(info.name);
    if (named != params.effects.end() && (!named->second.enabled || !named->second.rung.empty())) continue;  // the request's
    if (info.presets.empty()) continue;  // on only by name (the none effect)
    const effects::Rung* pick = nullptr;
    double pick_ms = 0, cheapest = -1;
    std::string cheapest_name;
    for (auto& rung : info.rungs) {
      if (e->has_host_stage(rung)) continue;  // CPU references are not GPU time
      auto cost = rung_cost(gpu, info.name, rung.name, pixels);
      if (!cost) {
        // Never measured on this device: one small frame of it (128 pixels high), then scaled.
        FrameSettings cal = params;
        cal.budget_ms.reset();
        cal.height = std::min<uint32_t>(params.height, 128);
        cal.width = std::max<uint32_t>(1, uint32_t(uint64_t(params.width) * cal.height / std::max<uint32_t>(1, params.height)));
        cal.quality = Quality::off;
        cal.effects = {{info.name, {true, rung.name, named == params.effects.end() ? std::map<std::string, double>{} : named->second.params, ""}}};
        cal.outputs = {info.output ? *info.output : Output::color};
        cal.color = ColorEncoding::linear_hdr;
        cal.format = ImageFormat::exr;
        render(gpu, cal);
        cost = rung_cost(gpu, info.name, rung.name, pixels);
        if (!cost) continue;  // not called for in this scene: nothing to measure
      }
      if (cheapest < 0 || *cost < cheapest) cheapest = *cost, cheapest_name = rung.name;
      // Rungs are listed from the lowest quality to the highest: the last that fits is the best.
      if (*cost <= left) pick = &rung, pick_ms = *cost;
    }
    EffectSettings& s = out.effects[info.name];
    std::ostringstream why;
    if (pick) {
      s.rung = pick->name;
      why << budget.str() << " picks " << pick->name << " (about " << std::fixed << std::setprecision(2) << pick_ms << " ms of "
          << left << " left, measured on this device)";
      left -= pick_ms;
    } else if (cheapest >= 0) {
      s.enabled = false;
      why << "off: no rung fits " << budget.str() << " (the cheapest, " << cheapest_name << ", takes about " << std::fixed
          << std::setprecision(2) << cheapest << " ms)";
    } else {
      continue;  // nothing measurable: the quality preset stands
    }
    s.why = why.str();
  }
  return out;
}

void Renderer::idle(uint64_t keep_bytes) {
  dev_->graph_pool().trim(keep_bytes);
  if (readback_.size() > keep_bytes / 4) readback_.reset();
  if (inspect_buffer_.size() > keep_bytes / 4) inspect_buffer_.reset();
}

RenderResult Renderer::render(const GpuScene& gpu, const FrameSettings& requested, HostStages host) {
  // The CPU stages staged for this frame are its passes too (Server-Timing marks them cpu): those
  // the caller staged just before (HostStages::staged), or those run here. Taken first: a budget's
  // calibration frame renders too.
  std::vector<PassTiming> cpu = std::exchange(host_timings_, {});
  effects::validate(effects_, requested);
  FrameSettings params = apply_budget(gpu, requested);
  // Several renders of the whole frame (aa) go through a refinement of the request's own, started
  // over and dropped when done (a 4096x4096 sum would hold 320 MiB). Asked first: frame_samples
  // refuses counts that are too large before any host stage traces rays.
  auto [samples, sampler] = frame_samples(params);
  // Dynamic resolution is for one render of the frame: sums of samples and a CPU reference's
  // image are full-size.
  if (params.render_scale < 1.0f && (samples > 1 || has_host_stages(params))) params.render_scale = 1.0f;
  if (host == HostStages::run) {
    cpu.clear();  // nothing is staged before a render that runs its own
    try {
      run_host_stages(gpu, params);
    } catch (...) {
      host_timings_.clear();
      throw;
    }
    cpu = std::exchange(host_timings_, {});
  }
  auto with_host_timings = [&cpu](RenderResult r) {
    r.passes.insert(r.passes.begin(), cpu.begin(), cpu.end());
    return r;
  };
  if (samples <= 1) {
    RenderResult r = render_sample(gpu, params, {});
    if (params.render_scale >= 1.0f) record_costs(gpu, r);  // costs are by the full size's pixels
    return with_host_timings(std::move(r));
  }
  Refinement acc;
  acc.history = "@request";  // a stream session's are "@session-N"
  acc.settings = params;
  struct Drop {  // the sums go when the request does, thrown or not
    Renderer& r;
    Refinement& acc;
    ~Drop() { r.end_refinement(acc); }
  } drop{*this, acc};
  std::optional<RenderResult> r;
  for (uint32_t k = 0; k < samples; ++k) r = add_sample(gpu, acc, samples, *sampler);
  return with_host_timings(std::move(*r));
}

std::optional<Renderer::Sampled> Renderer::begin_sampled(const GpuScene& gpu, const FrameSettings& requested,
                                                         const std::string& history) {
  effects::validate(effects_, requested);
  FrameSettings params = apply_budget(gpu, requested);
  auto [samples, sampler] = frame_samples(params);
  if (samples <= 1 || has_host_stages(params)) return std::nullopt;
  params.render_scale = 1.0f;  // the sums are full-size
  Sampled s;
  s.acc.history = history;
  s.acc.settings = params;
  s.count = samples;
  s.sampler = sampler;
  return s;
}

std::optional<RenderResult> Renderer::render_sampled(const GpuScene& gpu, Sampled& s) {
  std::optional<RenderResult> r = add_sample(gpu, s.acc, s.count, *s.sampler);
  if (r) end_refinement(s.acc);
  return r;
}

RenderResult Renderer::render_sample(const GpuScene& gpu, const FrameSettings& params, const passes::FrameSetup::Sample& s) {
  cancellation_point();  // a render of the frame is the slice a cancelled job finishes
  auto t0 = Clock::now();
  Frame fr;
  prepare_frame(fr, gpu, params, false, s);
  FrameGraph& g = *fr.graph;
  // One readback buffer for every distinct output image, each at its own offset.
  ReadbackPlan readback = plan_readback(g, fr.sources);
  if (readback_.size() < readback.total)
    readback_ = vk::Buffer(dev_->context(), std::max<VkDeviceSize>(readback.total, 1), VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  auto t_submit = Clock::now();
  std::vector<PassTiming> passes =
      run_frame(fr, [&](VkCommandBuffer cmd) { record_readback(cmd, g, readback, readback_); });
  count_nonfinite_images(fr);
  RenderResult r;
  r.submit_ms = ms_since(t_submit);
  auto t_convert = Clock::now();
  r.format = params.format;
  r.width = uint32_t(params.width);
  r.height = uint32_t(params.height);
  r.render_scale = float(g.width()) / float(std::max(1u, r.width));
  r.compile_ms = fr.compile_ms;
  r.transient_bytes = g.transient_bytes();
  r.unaliased_bytes = g.unaliased_bytes();
  r.passes = std::move(passes);
  r.samples = s.count;
  r.effects = fr.effects;
  DecodedOutputs d = decode_outputs(g, readback, static_cast<const uint8_t*>(readback_.mapped()), params.outputs,
                                    fr.sources, params.color);
  r.rgba8 = std::move(d.rgba8);
  r.layers = std::move(d.layers);
  r.convert_ms = ms_since(t_convert);
  r.wall_ms = ms_since(t0);
  return r;
}


std::optional<RenderResult> Renderer::add_sample(const GpuScene& gpu, Refinement& acc, uint32_t count,
                                                 const effects::Effect& sampler) {
  const FrameSettings& params = acc.settings;
  uint32_t k = acc.samples;
  bool resolve = k + 1 >= count;
  if (k == 0) {
    acc.centre.clear();
    acc.passes.clear();
    acc.wall_ms = 0.0;
  }
  // Sample 0 reads the outputs other than colour (at the pixel centre); every later one the
  // averaged outputs; the last, the colour it resolves too.
  FrameSettings s = params;
  s.outputs.clear();
  for (Output o : params.outputs)
    if (k == 0 ? (o != Output::color || resolve) : ((resolve && o == Output::color) || averaged(o))) s.outputs.push_back(o);
  RenderResult r = render_sample(gpu, s, {k, count, sampler.sample_jitter(k), resolve, acc.history});
  acc.samples = k + 1;
  acc.wall_ms += r.wall_ms;
  for (auto& p : r.passes) {
    auto it = std::find_if(acc.passes.begin(), acc.passes.end(), [&](auto& q) { return q.name == p.name; });
    if (it == acc.passes.end()) acc.passes.push_back(p);
    else it->gpu_ms += p.gpu_ms;
  }
  if (k == 0 && !resolve) acc.centre = std::move(r.layers);
  if (k > 0)  // the averaged outputs' sums (acc.centre holds sample 0's values, then the sums)
    for (auto& l : r.layers) {
      if (!averaged(l.output)) continue;
      for (auto& c : acc.centre)
        if (c.output == l.output && c.data.size() == l.data.size())
          for (size_t i = 0; i < l.data.size(); ++i) c.data[i] += l.data[i];
    }
  if (!resolve) return std::nullopt;
  // Every output in request order: the colour from this render, the averaged ones from their
  // sums, the others from sample 0.
  std::vector<OutputLayer> layers;
  for (Output o : params.outputs) {
    if (o == Output::color || k == 0) {
      for (auto& l : r.layers)
        if (l.output == o) layers.push_back(std::move(l));
      continue;
    }
    for (auto& l : acc.centre) {
      if (l.output != o) continue;
      layers.push_back(l);  // copied: a refinement's later frames need them again
      if (!averaged(o)) continue;
      std::vector<float>& d = layers.back().data;
      for (float& x : d) x /= float(acc.samples);
      size_t nc = layers.back().channels.size();
      if (o == Output::normal && nc >= 3)  // a mean of unit vectors is shorter: renormalized
        for (size_t i = 0; i + nc <= d.size(); i += nc) {
          float len = std::sqrt(d[i] * d[i] + d[i + 1] * d[i + 1] + d[i + 2] * d[i + 2]);
          if (len > 1e-6f)
            for (size_t c = 0; c < 3; ++c) d[i + c] /= len;
        }
    }
  }
  r.layers = std::move(layers);
  r.passes = acc.passes;
  r.samples = acc.samples;
  r.wall_ms = acc.wall_ms;
  return r;
}

std::optional<FrameSettings> Renderer::with_samples(const FrameSettings& params, uint32_t count) const {
  for (auto& e : effects_)
    for (auto& rung : e->info().rungs) {
      uint32_t n = 1;
      try {
        n = e->frame_samples(rung, params);
      } catch (const RenderError&) {
        continue;  // too many pixel samples at this size
      }
      if (n != count) continue;
      FrameSettings s = params;
      EffectSettings& es = s.effects[e->info().name];
      es.enabled = true;
      es.rung = rung.name;
      return s;
    }
  return std::nullopt;
}

namespace {
// Only the colour accumulates across samples or frames; the other outputs are read at the pixel
// centre (refine_limit, accumulated_bytes).
bool has_color(const FrameSettings& params) {
  return std::find(params.outputs.begin(), params.outputs.end(), Output::color) != params.outputs.end();
}
}  // namespace

uint32_t Renderer::refine_limit(const FrameSettings& params, uint32_t cap) const {
  if (!has_color(params)) return 1;
  if (frame_samples(params).first > 1) return 1;
  for (auto& e : effects_) {
    std::string why;
    const effects::Rung* rung = effects::chosen_rung(e->info(), params, &why);
    if (rung && e->has_host_stage(*rung)) return 1;
  }
  uint32_t best = 1;
  for (uint32_t n = 4; n <= cap; n *= 4)
    if (with_samples(params, n)) best = n;
  return best;
}

std::optional<RenderResult> Renderer::refine(const GpuScene& gpu, const FrameSettings& requested, Refinement& acc,
                                             uint32_t count) {
  if (acc.history.empty()) throw std::logic_error("a Refinement needs a history name of its own");
  if (acc.samples == 0) {
    effects::validate(effects_, requested);
    // The rungs are chosen once, at sample 0: costs measured meanwhile do not change them midway.
    acc.settings = apply_budget(gpu, requested);
  }
  std::optional<FrameSettings> s = with_samples(acc.settings, count);
  if (!s || acc.samples >= count) throw invalid_input("no rung renders " + std::to_string(count) + " samples");
  const effects::Effect* sampler = frame_samples(*s).second;
  FrameSettings view = acc.settings;
  acc.settings = *s;  // the rung of `count` samples: what the frame's effect report names
  std::optional<RenderResult> r = add_sample(gpu, acc, count, *sampler);
  acc.settings = view;
  return r;
}

uint64_t Renderer::accumulated_bytes(const FrameSettings& params) const {
  if (!has_color(params)) return 0;  // a frame of AOVs alone traces nothing
  uint64_t per_pixel = 0;
  for (auto& e : effects_) {
    std::string why;
    if (const effects::Rung* rung = effects::chosen_rung(e->info(), params, &why)) per_pixel += e->accumulated_bytes_per_pixel(*rung);
  }
  return mul_sat(uint64_t(params.width) * uint64_t(params.height), per_pixel);
}

void Renderer::end_refinement(Refinement& acc) {
  dev_->graph_pool().drop_histories_ending(acc.history);
  if (!acc.history.empty())
    for (auto& e : effects_) e->drop_accumulated(acc.history);
  acc.samples = 0;
  acc.centre.clear();
}

}  // namespace showroom
