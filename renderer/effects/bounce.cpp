// `bounce`: the light that reaches a surface off other surfaces, which ambient occlusion takes
// away together with the occluders that reflect it (against the path tracer's full light, a frame
// without it is too dark wherever the occlusion is right: docs/ladder.md). Rungs:
// - `multi-bounce-fit`: Jimenez et al. 2016's cubic fit ("Practical Realtime Strategies for
//   Accurate Indirect Occlusion"), the visibility raised by the surface's own albedo
//   (shaders/include/brdf.glsl's multi_bounce). No pass: the lighting applies it.
// - `probe-grid`: irradiance probes (DDGI's, Majercik et al. 2019, with L1 spherical harmonics for
//   the irradiance): a grid over the scene's bounds and the stage, each probe's rays followed by
//   the path tracer (irradiance_grid.h), baked on the render thread the first time a scene state
//   (effects/scene_state.h: scene, variant, materials, lights, environment, stage) is drawn and
//   kept for the next ones (kCachedGrids); shaders/bounce_probes.comp weighs the eight around each
//   pixel by their visibility of it. Rays that meet nothing are the environment's, under the
//   occlusion: the probes hold only the light from surfaces, as the traced rungs, one bounce as
//   theirs (more bounces were further from the truth: docs/ladder.md). Unlike theirs, the light is
//   occluded by the AO in the lighting (SR_BOUNCE_OCCLUDED_ADDED).
// - `traced-N-half`: one bounce ray traced on the CPU at half resolution beside the GPU frame:
//   from the top-left pixel of each 2x2 block, N cosine-weighted rays; where one meets a surface
//   (the scene or the stage), the path tracer's direct light there, the light it sends back
//   (renderer/pathtrace: every light with its shadow ray and the environment, its albedo and
//   BSDF); their mean is the irradiance the occluders give back, over pi (the lighting's diffuse
//   light before albedo: brdf.glsl's n.l / pi). Filtered at half size
//   by depth and normal, upsampled the same way, it is the lighting's `ambient.added`, which the
//   occlusion does not darken again. At `high` it goes beside screen-space AO (GTAO now), which
//   the ladder found closer to the truth with it than the traced AO on three of four scenes
//   (docs/ladder.md).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <list>
#include <glm/gtc/packing.hpp>

#include "effects/effect.h"
#include "effects/host_image.h"
#include "effects/irradiance_grid.h"
#include "effects/scene_state.h"
#include "core/cancel.h"
#include "core/clock.h"
#include "gpu_scene.h"
#include "pathtrace/path_tracer.h"
#include "reference/sampling.h"

namespace showroom::effects {

namespace {
EffectInfo bounce_info() {
  EffectInfo i{"bounce",
               "light bounced off the scene, which ambient occlusion takes away: a fit of it by albedo, or one bounce traced",
               Stage::before_lighting,
               {{"multi-bounce-fit", "Jimenez et al. 2016's multi-bounce fit of the ambient occlusion, per channel of the albedo",
                 {{"mode", SR_BOUNCE_MULTI_FIT}}},
                {"probe-grid",
                 "irradiance probes over the scene and the stage, baked by the path tracer once per scene state (256 rays a probe, "
                 "the direct light where they meet a surface, 12 probes on the longest axis, at most 512), read at half resolution with DDGI's "
                 "visibility test, upsampled by depth and occluded by the AO",
                 {{"grid", 12}, {"max_probes", 512}, {"probe_rays", 256}, {"bounces", 0}, {"stride", 2}}},
                {"traced-4-half",
                 "one bounce traced on the CPU at half resolution: 4 cosine-weighted rays, the path tracer's direct light where they "
                 "meet a surface, filtered and upsampled by depth and normal",
                 {{"rays", 4}}},
                {"traced-16-half", "as traced-4-half with 16 rays", {{"rays", 16}}}},
               {{Quality::draft, "probe-grid"}, {Quality::balanced, "probe-grid"}, {Quality::high, "traced-4-half"}},
               std::nullopt};
  i.reference = "traced-16-half";  // against truth=model; its truth is the path tracer's
  i.measured_passes = {"lighting"};
  return i;
}

// A pixel of the half-size grid: where its rays start, and what the filters compare.
struct BounceSample {
  glm::vec3 position, normal;
  float depth;  // the G-buffer's linear depth; 0: nothing drawn
};

constexpr float kDepthTolerance = 0.05f;  // relative, as the AO's blur (shaders/include/ao_blur.glsl)
constexpr int kBlurRadius = 4;            // half-size texels each way

// The weight of a neighbour at depth dz and normal nq for a pixel at depth z and normal nc.
float similarity(float z, glm::vec3 nc, float zq, glm::vec3 nq) {
  if (!(zq > 0.0f) || std::abs(zq - z) > kDepthTolerance * z) return 0.0f;
  float c = std::max(glm::dot(nc, nq), 0.0f);
  c *= c;
  return c * c;
}

class BounceEffect : public Effect {
 public:
  explicit BounceEffect(const EffectDevice& d)
      : Effect(bounce_info()),
        image_(d.context, VK_FORMAT_R16G16B16A16_SFLOAT, 8),
        ctx_(d.context),
        grid_pass_(d.device, d.layouts, "bounce_probes.comp",
                   {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                    VK_DESCRIPTOR_TYPE_STORAGE_IMAGE}) {}

  // The fit raises occlusion: where none is (no AO ran, no baked occlusion texture) it has
  // nothing to do. A traced bounce or the probe grid adds light wherever anything opaque is drawn.
  bool called_for(const EffectFrame& frame) const override {
    if (frame.setup.opaque_draws.empty()) return false;
    std::string why;
    const Rung* rung = chosen_rung(info(), frame.settings, &why);
    if (rung && (traced(*rung) || grid(*rung))) return true;
    if (frame.board.count("ao") || frame.board.count("ao.half")) return true;
    const scene::Scene& sc = frame.setup.gpu->scene();
    return opaque_draws_in_view(frame.setup, [&](uint32_t m) {
             return m < sc.materials.size() && sc.materials[m].textures[scene::occlusion].image >= 0;
           }) > 0;
  }
  std::string why_not(const EffectFrame& frame) const override {
    return frame.setup.opaque_draws.empty() ? "off: nothing opaque to occlude" : "off: no occlusion to raise (no ao, no occlusion texture)";
  }

  static bool traced(const Rung& rung) { return rung.params.count("rays") > 0; }
  static bool grid(const Rung& rung) { return rung.params.count("grid") > 0; }
  bool has_host_stage(const Rung& rung) const override { return traced(rung); }
  std::string host_pass(const Rung&) const override { return "bounce.traced"; }

  HostTrace host(const HostFrame& hf, const Rung& rung) const override {
    const uint32_t w = hf.width, h = hf.height, hw = (w + 1) / 2, hh = (h + 1) / 2;
    // The G-buffer's samples at both sizes, copied: the trace may run on another thread.
    auto full = std::make_shared<std::vector<BounceSample>>(size_t(w) * h);
    for (size_t i = 0; i < full->size(); ++i) {
      float d = i < hf.depth.size() ? hf.depth[i] : 0.0f;
      glm::vec3 n(hf.normal[i * 3], hf.normal[i * 3 + 1], hf.normal[i * 3 + 2]);
      float nl = glm::length(n);
      glm::vec3 p(hf.position[i * 3], hf.position[i * 3 + 1], hf.position[i * 3 + 2]);
      bool ok = d > 0.0f && std::isfinite(d) && std::isfinite(nl) && std::abs(nl - 1.0f) < 1e-2f && std::isfinite(p.x + p.y + p.z);
      (*full)[i] = {p, ok ? n / nl : glm::vec3(0.0f, 1.0f, 0.0f), ok ? d : 0.0f};
    }
    const uint32_t rays = uint32_t(rung.params.at("rays"));
    check_reference_rays("bounce:" + rung.name, "the rung", rays, size_t(hw) * hh);
    auto scene = host_path_scene(hf);
    return [this, full, scene, rays, w, h, hw, hh]() -> HostStaging {
      const std::vector<BounceSample>& px = *full;
      auto at_half = [&](uint32_t x, uint32_t y) -> const BounceSample& { return px[size_t(std::min(2 * y, h - 1)) * w + std::min(2 * x, w - 1)]; };
      // Irradiance from the surfaces one bounce away, per half-size texel.
      std::vector<glm::vec3> raw(size_t(hw) * hh, glm::vec3(0.0f));
      pathtrace::PathTraceOptions direct;
      direct.bounces = 0;
      direct.threads = 1;
      reference::for_each_parallel(raw.size(), 0, [&](size_t k) {
        const BounceSample& s = at_half(uint32_t(k % hw), uint32_t(k / hw));
        if (!(s.depth > 0.0f)) return;
        glm::vec3 tx, ty;
        reference::tangents(s.normal, tx, ty);
        glm::vec3 origin = reference::offset_origin(s.position, s.normal);
        uint32_t rot = reference::hash(uint32_t(k) * 0x9E3779B9u + 17u);
        glm::dvec3 sum(0.0);
        uint64_t traced = 0;
        for (uint32_t r = 0; r < rays; ++r) {
          glm::vec3 d = reference::cosine_direction(s.normal, tx, ty, reference::hammersley(r, rays, rot));
          pathtrace::Sampler rng(uint32_t(k), r, 0x5bd1e995u);
          if (!scene->intersect(origin, d, std::numeric_limits<float>::infinity(), rng)) continue;  // the environment's: AO's part
          glm::vec4 l = pathtrace::trace_path(*scene, origin, d, direct, rng, traced);
          if (std::isfinite(l.x + l.y + l.z)) sum += glm::dvec3(glm::max(glm::vec3(l), glm::vec3(0.0f)));
        }
        raw[k] = glm::vec3(sum / double(rays));  // E / pi, as the lighting's diffuse (before albedo) counts light
      });
      // A cross-bilateral blur at half size, by depth and normal as the AO's (ao_blur.glsl with
      // NORMALS), 9 taps across then 9 down: the bounce is smooth, and a narrower window left a
      // mottle of 4 rays' noise on large flat faces (docs/ladder.md, the fins of 2CylinderEngine).
      auto blur = [&](const std::vector<glm::vec3>& in, int ax, int ay) {
        std::vector<glm::vec3> out(in.size(), glm::vec3(0.0f));
        reference::for_each_parallel(in.size(), 0, [&](size_t k) {
          int x = int(k % hw), y = int(k / hw);
          const BounceSample& c = at_half(uint32_t(x), uint32_t(y));
          if (!(c.depth > 0.0f)) return;
          glm::vec3 sum(0.0f);
          float weight = 0.0f;
          for (int t = -kBlurRadius; t <= kBlurRadius; ++t) {
            int qx = std::clamp(x + t * ax, 0, int(hw) - 1), qy = std::clamp(y + t * ay, 0, int(hh) - 1);
            const BounceSample& q = at_half(uint32_t(qx), uint32_t(qy));
            float wq = similarity(c.depth, c.normal, q.depth, q.normal);
            sum += wq * in[size_t(qy) * hw + qx], weight += wq;
          }
          out[k] = weight > 0.0f ? sum / weight : in[k];
        });
        return out;
      };
      const std::vector<glm::vec3> blurred = blur(blur(raw, 1, 0), 0, 1);
      // Up to the frame's size: the four nearest half-size texels, bilinear times similarity.
      auto texels = std::make_shared<std::vector<uint16_t>>(size_t(w) * h * 4, uint16_t(0));
      reference::for_each_parallel(size_t(w) * h, 0, [&](size_t i) {
        const BounceSample& c = px[i];
        if (!(c.depth > 0.0f)) return;
        float fx = float(i % w) * 0.5f, fy = float(i / w) * 0.5f;
        int bx = int(fx), by = int(fy);
        float tx = fx - float(bx), ty = fy - float(by);
        glm::vec3 sum(0.0f), nearest = blurred[size_t(std::min(by, int(hh) - 1)) * hw + std::min(bx, int(hw) - 1)];
        float weight = 0.0f;
        for (int oy = 0; oy < 2; ++oy)
          for (int ox = 0; ox < 2; ++ox) {
            int qx = std::min(bx + ox, int(hw) - 1), qy = std::min(by + oy, int(hh) - 1);
            const BounceSample& q = at_half(uint32_t(qx), uint32_t(qy));
            float wq = (ox ? tx : 1.0f - tx) * (oy ? ty : 1.0f - ty) * similarity(c.depth, c.normal, q.depth, q.normal);
            sum += wq * blurred[size_t(qy) * hw + qx], weight += wq;
          }
        glm::vec3 e = weight > 1e-4f ? sum / weight : nearest;
        for (int ch = 0; ch < 3; ++ch)
          (*texels)[i * 4 + ch] = glm::packHalf1x16(std::isfinite(e[ch]) ? std::clamp(e[ch], 0.0f, float(SR_HDR_MAX)) : 0.0f);
        (*texels)[i * 4 + 3] = glm::packHalf1x16(1.0f);
      });
      return [this, texels, w, h] { image_.stage_frame(w, h, texels->data()); };
    };
  }

  void add(EffectFrame& frame, const Rung& rung) const override {
    if (grid(rung)) return add_grid(frame, rung);
    if (!traced(rung)) {
      frame.setup.constants.shading.y = int32_t(rung.params.at("mode"));
      return;
    }
    frame.board["ambient.added"] = image_.add_upload(frame.graph, "bounce.traced", "ambient.added", 0.0f, frame.setup.sample.resolve);
  }

 private:
  // A probe grid baked for one scene state, on the device.
  struct Grid {
    std::string key;
    vk::Buffer buffer;  // IrradianceGrid, then ProbeGrid::data
    ProbeGrid baked;    // its figures (data emptied)
    double bake_ms = 0;
  };
  static constexpr size_t kCachedGrids = 4;  // scene states kept, the least recently used dropped

  // The grid's box: the scene's bounds and a tenth of their diagonal around, down to just above the
  // stage's floor where one is drawn (its lowest probes stand over it, not in it).
  static gpu::IrradianceGrid layout(const passes::FrameSetup& f, uint32_t along, uint32_t most) {
    const scene::Bounds& b = f.gpu->scene().bounds;
    glm::vec3 lo = b.empty() ? glm::vec3(-1.0f) : b.min, hi = b.empty() ? glm::vec3(1.0f) : b.max;
    float margin = 0.1f * glm::length(hi - lo);
    if (!(margin > 0.0f) || !std::isfinite(margin)) margin = 0.1f;
    lo -= glm::vec3(margin), hi += glm::vec3(margin);
    if (f.stage.drawn()) lo.y = f.stage.centre.y + 0.1f * margin;
    return grid_layout(lo, hi, along, most);
  }

  // The grid of the frame's scene state, baked the first time the state is drawn and kept. Not
  // progressive (fewer rays first): a request asked twice gets the same image.
  const Grid& baked_grid(EffectFrame& frame, const Rung& rung) const {
    const passes::FrameSetup& f = frame.setup;
    std::string key = rung.name + scene_state_key(frame);
    auto it = std::find_if(grids_.begin(), grids_.end(), [&](const Grid& g) { return g.key == key; });
    if (it != grids_.end()) {
      grids_.splice(grids_.begin(), grids_, it);
      frame.facts.push_back({"grid_state", "cached"});
      return grids_.front();
    }
    // Baked here, on the render thread, before the frame: the path scene is the one the traced
    // rungs and the reference trace (host_path_scene), from the frame's settings, lit by the
    // lights the frame shades (render_path.cpp drops those that reach nothing in view), which the
    // key holds.
    static const std::vector<float> none;
    HostFrame hf{*f.gpu, frame.settings, 0, 0, none, none, none, f.environment};
    auto t0 = Clock::now();
    // Not cancellable: a frame's graph is being built, which a throw would leave half made (a
    // cancelled job stops at its next slice instead; the bake takes at most about half a second).
    Cancel::Scope uncancellable(nullptr);
    auto scene = host_path_scene(hf, &f.lights);
    ProbeGrid baked = bake_grid(*scene, layout(f, uint32_t(rung.params.at("grid")), uint32_t(rung.params.at("max_probes"))), uint32_t(rung.params.at("probe_rays")),
                                uint32_t(rung.params.at("bounces")));
    Grid g{key, vk::Buffer(ctx_, baked.bytes(), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true), {}, ms_since(t0)};
    std::memcpy(g.buffer.mapped(), &baked.header, sizeof(baked.header));
    std::memcpy(static_cast<char*>(g.buffer.mapped()) + sizeof(baked.header), baked.data.data(), baked.data.size() * sizeof(glm::vec4));
    baked.data.clear();
    g.baked = std::move(baked);
    char ms[32];
    std::snprintf(ms, sizeof ms, "%.1f", g.bake_ms);
    frame.facts.push_back({"grid_state", std::string("baked in ") + ms + " ms"});
    frame.facts.push_back({"bake_ms", ms});
    frame.facts.push_back({"bake_triangles", std::to_string(scene->triangles())});
    grids_.push_front(std::move(g));
    while (grids_.size() > kCachedGrids) grids_.pop_back();
    return grids_.front();
  }

  void add_grid(EffectFrame& frame, const Rung& rung) const {
    FrameGraph& g = frame.graph;
    const passes::FrameSetup& f = frame.setup;
    const Grid& grid = baked_grid(frame, rung);
    // The probes stand up to a cell away: the occluders next to a point that the AO sees block the
    // light from the far surfaces they saw (docs/ladder.md: closer to the truth on all four scenes).
    frame.setup.constants.shading.y = SR_BOUNCE_OCCLUDED_ADDED;
    const glm::ivec4 n = grid.baked.header.counts;
    // The visibility test, on unless a caller in this process turns it off (the leak test shows what
    // it keeps out); no request option names it. The frame before this one has finished with the buffer.
    const int32_t visible = effect_param(frame.settings, "bounce", "visibility", 1.0) != 0.0;
    std::memcpy(static_cast<char*>(grid.buffer.mapped()) + offsetof(gpu::IrradianceGrid, counts) + 3 * sizeof(int32_t), &visible, sizeof visible);
    BufferId buffer = g.import_buffer("bounce.grid", grid.buffer.handle(), grid.buffer.size());
    ResourceId depth = frame.board.at("gbuffer.depth"), normal = frame.board.at("gbuffer.normal");
    // At half resolution (the top-left pixel of each 2x2 block, as the AO's), upsampled by depth: a
    // frame-size pass cost 75 ms at 1024x768 on lavapipe, eight probes' buffer reads per pixel.
    const uint32_t stride = uint32_t(rung.params.at("stride"));
    const VkFormat format = VK_FORMAT_R16G16B16A16_SFLOAT;
    ImageInfo info{format};
    info.scale = 1.0f / float(stride);
    ResourceId probed = g.create_image(stride > 1 ? "ambient.added.half" : "ambient.added", info);
    auto groups = [](uint32_t v, uint32_t s) { return ((v + s - 1) / s + 7) / 8; };
    g.add_pass(
        "bounce.probes",
        [&](PassBuilder& b) {
          b.read(depth), b.read(normal), b.read(buffer, Use::storage_read);
          b.write(probed, Use::storage_write);
        },
        [=, this, &f](VkCommandBuffer cmd, const PassResources& res) {
          grid_pass_.dispatch(cmd, f,
                              {passes::Binding::sampled(res.view(depth), f.point_sampler), passes::Binding::sampled(res.view(normal), f.point_sampler),
                               passes::Binding::of(res.buffer(buffer)), passes::Binding::storage(res.view(probed))},
                              nullptr, groups(g.width(), stride), groups(g.height(), stride), 1, {{0, stride}});
        },
        PassKind::compute);
    // Half size: the lighting upsamples it itself (shaders/include/lighting.glsl's added_light),
    // and nothing else reads it.
    frame.board[stride > 1 ? "ambient.added.half" : "ambient.added"] = probed;
    frame.facts.push_back({"grid", std::to_string(n.x) + "x" + std::to_string(n.y) + "x" + std::to_string(n.z)});
    frame.note = std::to_string(grid.baked.probes) + " probes (" + std::to_string(n.x) + "x" + std::to_string(n.y) + "x" + std::to_string(n.z) +
                 ", " + std::to_string(grid.baked.inside) + " inside geometry and unused), " + frame.facts.front().second;
  }

  mutable HostImage image_;  // the host stage's irradiance, RGBA16F at frame size
  const vk::Context& ctx_;
  passes::ComputePass grid_pass_;
  mutable std::list<Grid> grids_;  // most recently used first; the render thread is the only caller
};
}  // namespace

std::unique_ptr<Effect> make_bounce(const EffectDevice& device) {
  auto e = std::make_unique<BounceEffect>(device);
  e->light_transport().blackboard({}, {"ambient.added", "ambient.added.half"});
  return e;
}

}  // namespace showroom::effects
