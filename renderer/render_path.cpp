// The render path: a frame's constants and its graph from FrameSettings (the G-buffer, the
// effects at their stages through the blackboard, the lighting, the outputs), and its run.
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
  frame.effects = &effects_;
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
  const std::vector<std::string> ran = fr.graph->executed_pass_names();
  for (effects::EffectRun& run : fr.effects) {
    for (auto& [pass, name, value] : run.pass_facts)
      if (std::find(ran.begin(), ran.end(), pass) != ran.end()) run.facts.push_back({name, value});
    run.pass_facts.clear();
  }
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

}  // namespace showroom
