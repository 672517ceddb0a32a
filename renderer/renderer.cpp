// The renderer: device-wide objects and passes, environments, the effects' catalog and explain,
// and render(), which the render path (render_path.cpp), the host stages, the budget and the
// refinement (refinement.cpp) serve. A frame's memory is estimated here, before it is admitted.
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
}  // namespace showroom
