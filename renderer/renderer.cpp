#include "renderer.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cstdio>
#include <cstring>
#include <glm/gtc/packing.hpp>

#include "camera.h"
#include "core/memory_budget.h"
#include "device_resources.h"
#include "graph_pool.h"
#include "shared_structs.h"
#include "vk/pipeline.h"

namespace showroom {

using Clock = std::chrono::steady_clock;
static double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

std::vector<scene::Light> frame_lights(const scene::Scene& scene) {
  if (!scene.lights.empty()) return scene.lights;
  // A neutral three-point studio rig (key, fill, rim) for scenes that bring no lights.
  auto dir = [](glm::vec3 d) { return glm::normalize(d); };
  scene::Light key, fill, rim;
  key.direction = dir({-0.5f, -0.8f, -0.45f});
  key.color = {1.0f, 0.97f, 0.92f};
  key.intensity = 2.6f;
  fill.direction = dir({0.8f, -0.35f, -0.3f});
  fill.color = {0.85f, 0.9f, 1.0f};
  fill.intensity = 0.7f;
  rim.direction = dir({0.1f, -0.4f, 0.9f});
  rim.color = {1.0f, 1.0f, 1.0f};
  rim.intensity = 1.4f;
  return {key, fill, rim};
}

uint64_t estimate_frame_bytes(const FrameSettings& params) {
  // Every image the graph can declare, in bytes per pixel: G-buffer depth, albedo, normal,
  // material, emission (4+4+8+4+8), diffuse and specular (8+8), HDR (8), display (4), ids (8),
  // AOV depth, position, normal (4+16+16). test_aovs checks it against the real plan.
  constexpr uint64_t kGraphBytesPerPixel = 100;
  uint64_t per_pixel = kGraphBytesPerPixel;
  bool exr = params.format == ImageFormat::exr;  // float layers, not RGBA8
  for (Output o : params.outputs) {
    uint64_t channels = channel_names(o).size();
    per_pixel += 16;  // the readback, at most RGBA32F
    if (exr) per_pixel += channels * 4 * 3;  // the float layer, the interleaved image, the encoded file
  }
  if (!exr) per_pixel += 4 * 3;  // the RGBA8 copy, the encoder's rows, the encoded file
  return mul_sat(uint64_t(params.width) * uint64_t(params.height), per_pixel);
}

Renderer::Renderer(const vk::ContextOptions& options) : dev_(std::make_unique<DeviceResources>(options)) {
  VkDevice dev = dev_->device();
  const passes::SharedLayouts& layouts = dev_->layouts();
  gbuffer_ = std::make_unique<passes::GBufferPass>(dev, layouts);
  lighting_ = std::make_unique<passes::LightingPass>(dev, layouts);
  combine_ = std::make_unique<passes::CombinePass>(dev, layouts);
  forward_ = std::make_unique<passes::ForwardBlendPass>(dev, layouts);
  tonemap_ = std::make_unique<passes::TonemapPass>(dev, layouts);
  ids_ = std::make_unique<passes::IdsPass>(dev, layouts);
  aovs_ = std::make_unique<passes::AovPasses>(dev, layouts);
  effects_ = effects::create_effects({dev, layouts});
}

Renderer::~Renderer() { vkDeviceWaitIdle(dev_->device()); }

std::unique_ptr<GpuScene> Renderer::upload(const scene::Scene& scene) {
  UploadContext up{&dev_->context(), dev_->command_pool(), dev_->layouts().material, dev_->white().view(), dev_->material_sampler()};
  return std::make_unique<GpuScene>(up, scene);
}

std::vector<ResourceId> Renderer::build_graph(FrameGraph& g, passes::FrameSetup& f, const FrameSettings& params,
                                              std::vector<effects::EffectRun>* report, ResourceId* depth) const {
  // Every pass is declared; what no requested output reaches is culled by compile(). Passes
  // that depend on the scene's content are declared only when it has that content.
  // Effects come in at their stages through the blackboard: what they replace there, the passes
  // declared after them read.
  passes::GBufferTargets gb = gbuffer_->add(g, f);
  effects::Blackboard board{{"gbuffer.depth", gb.depth},   {"gbuffer.albedo", gb.albedo},     {"gbuffer.normal", gb.normal},
                            {"gbuffer.material", gb.material}, {"gbuffer.emission", gb.emission}};
  effects::EffectFrame frame{g, f, params, board};
  effects::add_stage(effects_, effects::Stage::before_lighting, frame, *report);
  passes::LightTargets light = lighting_->add(g, f, gb);
  board["lighting.diffuse"] = light.diffuse;
  board["lighting.specular"] = light.specular;
  effects::add_stage(effects_, effects::Stage::after_lighting, frame, *report);
  light = {board.at("lighting.diffuse"), board.at("lighting.specular")};
  ResourceId hdr = combine_->add(g, f, gb, light);
  if (!f.blend_draws.empty()) forward_->add(g, f, gb.depth, hdr);
  board["hdr"] = hdr;
  effects::add_stage(effects_, effects::Stage::post, frame, *report);
  hdr = board.at("hdr");
  ResourceId color = tonemap_->add(g, f, hdr);
  ResourceId ids = ids_->add(g, f, gb.depth);
  passes::AovTargets aov = aovs_->add(g, f, gb);
  if (depth) {  // picking reads the depth buffer itself
    *depth = gb.depth;
    g.add_output(gb.depth);
  }

  std::vector<ResourceId> sources;
  for (Output o : params.outputs) {
    ResourceId r = 0;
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
    }
    g.add_output(r);
    sources.push_back(r);
  }
  return sources;
}

// The frame's constants, lights and draw lists, set before its graph is built.
struct Renderer::Frame {
  passes::FrameSetup setup;
  std::unique_ptr<FrameGraph> graph;
  std::vector<ResourceId> sources;  // per requested output
  ResourceId depth = 0;             // the depth buffer, when it is a root
  View view;
  MemoryPlan plan;
  double compile_ms = 0.0;  // declare, cull, lifetimes and memory plan
  std::map<ResourceId, VkDeviceSize> inspect_offset;  // where each inspected image is copied
  std::vector<effects::EffectRun> effects;             // what each effect of the registry did
};

void Renderer::prepare_frame(Frame& fr, const GpuScene& gpu, const FrameSettings& params, bool depth_root) {
  const scene::Scene& scene = gpu.scene();
  uint32_t w = uint32_t(params.width), h = uint32_t(params.height);
  View view = make_view(scene, params);
  fr.view = view;

  gpu::FrameUniforms u = frame_uniforms(view, w, h);
  std::vector<scene::Light> lights = frame_lights(scene);
  if (lights.size() > DeviceResources::kMaxLights) lights.resize(DeviceResources::kMaxLights);
  // Studio ambient: full strength with the default rig, dimmer when the scene brings its own lights.
  float ambient = scene.lights.empty() ? 1.0f : 0.25f;
  u.ambient_sky = glm::vec4(glm::vec3(0.42f, 0.45f, 0.5f) * ambient, 0.0f);
  u.ambient_ground = glm::vec4(glm::vec3(0.16f, 0.15f, 0.14f) * ambient, 0.0f);
  u.background_top = glm::vec4(0.32f, 0.34f, 0.37f, 1.0f);
  u.background_bottom = glm::vec4(0.07f, 0.07f, 0.08f, 1.0f);
  u.tonemap = glm::vec4(params.exposure, 0, 0, 0);
  int op = params.tonemap == Tonemap::aces ? SR_TONEMAP_ACES
           : params.tonemap == Tonemap::pbr_neutral ? SR_TONEMAP_PBR_NEUTRAL : SR_TONEMAP_LINEAR;
  u.counts = glm::ivec4(int(lights.size()), op, 0, 0);
  std::memcpy(dev_->frame_buffer().mapped(), &u, sizeof(u));
  auto* ld = static_cast<gpu::LightData*>(dev_->lights_buffer().mapped());
  for (size_t i = 0; i < lights.size(); ++i) {
    const scene::Light& l = lights[i];
    int type = l.type == scene::LightType::directional ? SR_LIGHT_DIRECTIONAL
               : l.type == scene::LightType::point     ? SR_LIGHT_POINT : SR_LIGHT_SPOT;
    float cos_outer = std::cos(l.outer_cone), cos_inner = std::cos(l.inner_cone);
    ld[i].position_range = glm::vec4(l.position, l.range);
    ld[i].direction_type = glm::vec4(l.direction, float(type));
    ld[i].color_intensity = glm::vec4(l.color, l.intensity);
    ld[i].spot = glm::vec4(cos_outer, 1.0f / std::max(cos_inner - cos_outer, 1e-4f), 0, 0);
  }

  passes::FrameSetup& f = fr.setup;
  f = dev_->frame_setup();
  f.gpu = &gpu;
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
    if (scene.materials[f.draw_material.back()].alpha_mode == scene::AlphaMode::blend) {
      glm::vec3 c = (d.bounds_min + d.bounds_max) * 0.5f;
      blend.push_back({(view.view * glm::vec4(c, 1.0f)).z, i});  // more negative is farther
    } else {
      f.opaque_draws.push_back(i);
    }
  }
  std::stable_sort(blend.begin(), blend.end(), [](auto& a, auto& b) { return a.first < b.first; });
  for (auto& [z, i] : blend) f.blend_draws.push_back(i);

  auto t = Clock::now();
  fr.graph = std::make_unique<FrameGraph>(w, h);
  fr.sources = build_graph(*fr.graph, f, params, &fr.effects, depth_root ? &fr.depth : nullptr);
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
    for (ResourceId id = 0; id < fr.graph->resources().size(); ++id)
      if (fr.graph->inspected(id)) {
        fr.inspect_offset[id] = total;
        VkExtent2D e = fr.graph->extent(id);
        total += VkDeviceSize(e.width) * e.height * vk::format_bytes_per_pixel(fr.graph->resources()[id].format);
      }
    if (inspect_buffer_.size() < total) inspect_buffer_ = vk::Buffer(dev_->context(), total, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  }
  fr.plan = fr.graph->plan_memory(dev_->context());
  fr.compile_ms = ms_since(t);
}

nlohmann::json Renderer::explain(const GpuScene& gpu, const FrameSettings& params) {
  Frame fr;
  prepare_frame(fr, gpu, params);
  nlohmann::json j = fr.graph->describe(&fr.plan);
  nlohmann::json outs = nlohmann::json::array();
  for (size_t i = 0; i < params.outputs.size(); ++i)
    outs.push_back({{"output", to_string(params.outputs[i])},
                    {"image", fr.graph->resources()[fr.sources[i]].name},
                    {"channels", channel_names(params.outputs[i])}});
  j["requested"] = outs;
  j["effects"] = effects_json(fr.effects);
  j["format"] = to_string(params.format);
  j["compile_ms"] = fr.compile_ms;
  return j;
}

nlohmann::json effects_json(const std::vector<effects::EffectRun>& runs) {
  nlohmann::json out = nlohmann::json::array();
  for (auto& e : runs) out.push_back({{"name", e.name}, {"added", e.added}, {"rung", e.rung}, {"why", e.why}});
  return out;
}

namespace {
float finite(float v) { return std::isfinite(v) ? v : 0.0f; }  // a last guard: the passes write no NaN

// Converts one read-back image into the channels of an output. One loop per source format.
OutputLayer convert(Output o, VkFormat format, const uint8_t* src, size_t n) {
  OutputLayer l{o, channel_names(o), {}};
  const size_t c = l.channels.size();
  l.data.resize(n * c);
  float* d = l.data.data();
  switch (format) {
    case passes::kHdrFormat: {
      const uint16_t* s = reinterpret_cast<const uint16_t*>(src);
      for (size_t i = 0; i < n; ++i)
        for (size_t k = 0; k < c; ++k) d[i * c + k] = finite(glm::unpackHalf1x16(s[i * 4 + k]));
      break;
    }
    case passes::kAovVectorFormat:
    case passes::kAovDepthFormat: {
      const float* s = reinterpret_cast<const float*>(src);
      size_t stride = format == passes::kAovDepthFormat ? 1 : 4;
      for (size_t i = 0; i < n; ++i)
        for (size_t k = 0; k < c; ++k) d[i * c + k] = finite(s[i * stride + k]);
      break;
    }
    case passes::kAlbedoFormat: {  // sRGB-encoded storage: back to linear
      static const auto lut = [] {
        std::array<float, 256> t{};
        for (int v = 0; v < 256; ++v) {
          float x = v / 255.0f;
          t[v] = x <= 0.04045f ? x / 12.92f : std::pow((x + 0.055f) / 1.055f, 2.4f);
        }
        return t;
      }();
      for (size_t i = 0; i < n; ++i)
        for (size_t k = 0; k < c; ++k) d[i * c + k] = lut[src[i * 4 + k]];
      break;
    }
    case passes::kMaterialFormat: {  // x metallic, z roughness
      size_t ch = o == Output::metallic ? 0 : 2;
      for (size_t i = 0; i < n; ++i) d[i] = src[i * 4 + ch] / 255.0f;
      break;
    }
    case passes::kIdsFormat: {  // x node, y material; -1 where nothing was drawn
      const uint32_t* s = reinterpret_cast<const uint32_t*>(src);
      size_t ch = o == Output::node_id ? 0 : 1;
      for (size_t i = 0; i < n; ++i) d[i] = s[i * 2 + ch] == passes::kNoId ? -1.0f : float(s[i * 2 + ch]);
      break;
    }
    default: throw std::logic_error("no conversion for this output's format");
  }
  return l;
}
}  // namespace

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
  vk::submit_and_wait(dev_->context(), dev_->command_pool(), [&](VkCommandBuffer cmd) {
    if (timed) vkCmdResetQueryPool(cmd, queries_, 0, pass_count * 2);
    g.execute(fr.plan, cmd, dev_->graph_pool(), timed ? queries_.get() : VK_NULL_HANDLE, 0);
    copies(cmd);
  });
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

uint64_t count_nonfinite(VkFormat format, const void* data, size_t texels) {
  uint64_t n = 0;
  switch (format) {
    case VK_FORMAT_R16G16B16A16_SFLOAT: {  // exponent all ones: Inf or NaN
      const uint16_t* h = static_cast<const uint16_t*>(data);
      for (size_t i = 0; i < texels * 4; ++i) n += (h[i] & 0x7C00) == 0x7C00;
      break;
    }
    case VK_FORMAT_R32_SFLOAT:
    case VK_FORMAT_D32_SFLOAT:
    case VK_FORMAT_R32G32B32A32_SFLOAT: {
      const uint32_t* f = static_cast<const uint32_t*>(data);
      size_t c = format == VK_FORMAT_R32G32B32A32_SFLOAT ? 4 : 1;
      for (size_t i = 0; i < texels * c; ++i) n += (f[i] & 0x7F800000u) == 0x7F800000u;
      break;
    }
    default: break;
  }
  return n;
}

void Renderer::count_nonfinite_images(const Frame& fr) {
  const FrameGraph& g = *fr.graph;
  inspected_last_ = fr.inspect_offset.size();
  for (auto& [id, offset] : fr.inspect_offset) {
    VkExtent2D e = g.extent(id);
    size_t texels = size_t(e.width) * e.height;
    uint64_t n = count_nonfinite(g.resources()[id].format, static_cast<const uint8_t*>(inspect_buffer_.mapped()) + offset, texels);
    if (!n) continue;
    nonfinite_values_ += n;
    std::fprintf(stderr, "showroom: %llu non-finite values in %s (%ux%u)\n", (unsigned long long)n,
                 g.resources()[id].name.c_str(), e.width, e.height);
  }
}

PickHit Renderer::pick(const GpuScene& gpu, const FrameSettings& params, uint32_t x, uint32_t y) {
  if (x >= uint32_t(params.width) || y >= uint32_t(params.height))
    throw invalid_input("pick at " + std::to_string(x) + "," + std::to_string(y) + " is outside the " +
                                std::to_string(params.width) + "x" + std::to_string(params.height) + " frame");
  FrameSettings p = params;
  p.outputs = {Output::node_id};
  p.color = ColorEncoding::linear_hdr;
  p.format = ImageFormat::exr;
  Frame fr;
  prepare_frame(fr, gpu, p, true);
  FrameGraph& g = *fr.graph;
  g.set_render_area({{int32_t(x), int32_t(y)}, {1, 1}});  // one pixel of work
  if (readback_.size() < 16) readback_ = vk::Buffer(dev_->context(), 16, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  PickHit hit;
  hit.passes = run_frame(fr, [&](VkCommandBuffer cmd) {
    // One texel of each: the depth, then the ids.
    VkBufferImageCopy c{};
    c.imageSubresource = {VK_IMAGE_ASPECT_DEPTH_BIT, 0, 0, 1};
    c.imageOffset = {int32_t(x), int32_t(y), 0};
    c.imageExtent = {1, 1, 1};
    vkCmdCopyImageToBuffer(cmd, g.image(fr.depth)->handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback_.handle(), 1, &c);
    c.bufferOffset = 8;
    c.imageSubresource.aspectMask = VK_IMAGE_ASPECT_COLOR_BIT;
    vkCmdCopyImageToBuffer(cmd, g.image(fr.sources[0])->handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                           readback_.handle(), 1, &c);
  });
  const uint8_t* b = static_cast<const uint8_t*>(readback_.mapped());
  float depth;
  uint32_t ids[2];
  std::memcpy(&depth, b, 4);
  std::memcpy(ids, b + 8, 8);
  if (!(depth > 0.0f) || ids[0] == passes::kNoId) return hit;  // reversed-Z: 0 is the background
  // Unproject the pixel centre through the depth buffer: NDC -> clip -> world, divide by w.
  glm::vec4 ndc((x + 0.5f) / float(params.width) * 2.0f - 1.0f, (y + 0.5f) / float(params.height) * 2.0f - 1.0f, depth, 1.0f);
  glm::dvec4 world = glm::inverse(glm::dmat4(fr.view.proj) * glm::dmat4(fr.view.view)) * glm::dvec4(ndc);
  if (!(std::abs(world.w) > 0.0)) return hit;
  hit.hit = true;
  hit.node = ids[0];
  hit.material = ids[1];
  hit.position = glm::vec3(glm::dvec3(world) / world.w);
  return hit;
}

RenderResult Renderer::render(const GpuScene& gpu, const FrameSettings& params) {
  auto t0 = Clock::now();
  uint32_t w = uint32_t(params.width), h = uint32_t(params.height);
  Frame fr;
  prepare_frame(fr, gpu, params);
  FrameGraph& g = *fr.graph;

  // One readback buffer for every distinct output image, each at its own offset.
  std::vector<ResourceId> distinct;
  for (ResourceId r : fr.sources)
    if (std::find(distinct.begin(), distinct.end(), r) == distinct.end()) distinct.push_back(r);
  std::vector<VkDeviceSize> offset;
  VkDeviceSize total = 0;
  for (ResourceId r : distinct) {
    offset.push_back(total);
    total += VkDeviceSize(w) * h * vk::format_bytes_per_pixel(g.resources()[r].format);
  }
  if (readback_.size() < total) readback_ = vk::Buffer(dev_->context(), total, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  auto t_submit = Clock::now();
  std::vector<PassTiming> passes = run_frame(fr, [&](VkCommandBuffer cmd) {
    for (size_t i = 0; i < distinct.size(); ++i) {
      VkBufferImageCopy c{};
      c.bufferOffset = offset[i];
      c.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
      c.imageExtent = {w, h, 1};
      vkCmdCopyImageToBuffer(cmd, g.image(distinct[i])->handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                             readback_.handle(), 1, &c);
    }
  });

  count_nonfinite_images(fr);
  RenderResult r;
  r.submit_ms = ms_since(t_submit);
  auto t_convert = Clock::now();
  r.format = params.format;
  r.width = w;
  r.height = h;
  r.compile_ms = fr.compile_ms;
  r.transient_bytes = g.transient_bytes();
  r.unaliased_bytes = g.unaliased_bytes();
  r.passes = std::move(passes);
  r.effects = fr.effects;
  size_t n = size_t(w) * h;
  const uint8_t* base = static_cast<const uint8_t*>(readback_.mapped());
  for (size_t i = 0; i < params.outputs.size(); ++i) {
    size_t k = size_t(std::find(distinct.begin(), distinct.end(), fr.sources[i]) - distinct.begin());
    VkFormat format = g.resources()[fr.sources[i]].format;
    if (format == passes::kDisplayFormat && params.color == ColorEncoding::display)
      r.rgba8.assign(base + offset[k], base + offset[k] + n * 4);
    else
      r.layers.push_back(convert(params.outputs[i], format, base + offset[k], n));
  }
  r.convert_ms = ms_since(t_convert);
  r.wall_ms = ms_since(t0);
  return r;
}

}  // namespace showroom
