// `shadows`: the casting lights' visibility (studio.h's shadow_slots: the key, the first casting
// directional light, else spot light, then up to 3 more) each from its own shadow map at the rung,
// before lighting; the lighting multiplies each light's direct light by its own, never ambient
// light. The map is fitted to the scene and kept across frames while what it depends on stays,
// or to the view where that resolves it twice as finely (effects/shadow_fit.h; issue 40).
// Rungs (shaders/shadows_lookup.comp): `hard` (one comparison), `vsm`
// (Chebyshev on moments averaged over pcf's kernel), `pcf` (a rotated 16-tap Poisson disk of
// fixed width), `pcss`,
// `vsm-soft` (the seed article "Post-filtered Soft Variance Shadow Mapping": moments with mips,
// shaders/shadows_moments.frag, shadows_mips.comp), and the Embree `reference`. All of them offset the receiver
// along its normal and bias its depth by the slope. Where a translucent material is in view, the
// lookup (or the reference) also leaves the light's path through each back-lit pixel's object
// for the back light (shadow.thickness; lighting.glsl).
#include <algorithm>
#include <array>
#include <list>
#include <bit>
#include <cstring>
#include <cmath>
#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <sstream>

#include "camera.h"
#include "effects/effect.h"
#include "effects/host_image.h"
#include "effects/shadows_params.h"
#include "effects/shadow_fit.h"
#include "effects/scene_state.h"
#include "gpu_scene.h"
#include "reference/shadow_reference.h"
#include "studio.h"

namespace showroom::effects {

namespace {

constexpr VkDescriptorType kSampled = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
constexpr VkDescriptorType kStorage = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
constexpr VkDescriptorType kBuffer = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
constexpr float kNormalOffsetTexels = 1.0f, kDepthBiasTexels = 1.5f;
// The soft rungs' search area: the penumbra of the farthest occluder, at most this wide (the
// article's fixed search area for directional lights; vsm-soft's mips reach it, and a close
// camera's small texels need it: the sun's 0.53 degrees over a depth range of 4 in 0.0002 texels
// are 185).
constexpr double kMaxSearchTexels = 128;
// In units of d^2 (d: 0..1 over the light's depth range): well above float's cancellation in
// E[d^2] - E[d]^2 (about 1e-7 for d near 1), well below a shadowed receiver's (d - mean)^2.
constexpr float kMinVariance = 1e-6f;

double param(const Rung& rung, const char* name, double fallback) {
  auto it = rung.params.find(name);
  return it == rung.params.end() ? fallback : it->second;
}
constexpr double kDefaultRays = declared(params::shadows, "rays").fallback;
constexpr VkFormat kMomentsFormat = VK_FORMAT_R32G32_SFLOAT;  // the article's 32-bit moments
constexpr uint32_t kSoftMips = 9;  // mips 0..8: the search area (at most 128 texels, mip 7) and one more
// A fit to the view wins over the scene's when its texels are at most this wide against the
// scene's (the map then resolves twice as fine), at the cost of drawing it every frame.
constexpr float kViewFitWins = 0.5f;
// Maps kept (4-8 MiB each): every light of every shadow rung of a scene (the ladder's 5 rungs of
// the studio's 3 lights are 15); a frame's slots are the most recently used, so they never push
// each other out.
constexpr size_t kCachedMaps = 16;
static_assert(kCachedMaps >= SR_MAX_SHADOWED_LIGHTS);

enum Mode { kCompare = 0, kPcss = 1, kVsm = 2, kVsmSoft = 3 };

class ShadowsEffect : public Effect {
 public:
  explicit ShadowsEffect(const EffectDevice& d)
      : Effect({"shadows",
                "shadows of the casting lights (the key: the first casting directional light, else spot light; then up to 3 more): multiplies their direct light",
                Stage::before_lighting,
                {{"hard", "one shadow-map comparison, 1024x1024 map", {{"size", 1024}, {"taps", 1}, {"mode", kCompare}}},
                 {"vsm", "variance shadow map: Chebyshev's bound on the moments filtered by pcf's kernel (16 bilinear taps over 2.5 texels), 1024x1024 map",
                  {{"size", 1024}, {"taps", 16}, {"radius", 2.5}, {"mode", kVsm}}},
                 {"pcf", "Poisson-disk PCF, 16 taps over 2.5 texels, 1024x1024 map",
                  {{"size", 1024}, {"taps", 16}, {"radius", 2.5}, {"mode", kCompare}}},
                 // 512: the moments' filtering hides the coarser texels; 1024 cost 24% more
                 // with no lower error (docs/effects.md, the shadows ladder).
                 {"vsm-soft", "post-filtered soft VSM (seed article): the mean occluder from one coarse mip of the moments, then 16 Poisson samples at the penumbra's mip, 512x512 map",
                  {{"size", 512}, {"taps", 16}, {"mode", kVsmSoft}}},
                 {"pcss", "percentage-closer soft shadows: a 16-tap blocker search, then 16-tap PCF over the penumbra, 1024x1024 map",
                  {{"size", 1024}, {"taps", 16}, {"mode", kPcss}}},
                 {"reference", "ray traced on the CPU with Embree from the frame's G-buffer: shadow_rays rays per pixel over the light's disk",
                  {{"rays", kDefaultRays}}}},
                {{Quality::draft, "hard"}, {Quality::balanced, "pcf"}, {Quality::high, "pcss"}, {Quality::reference, "reference"}},
                output_named("shadow")}),
        ctx_(d.context),
        reference_{HostImage(d.context), HostImage(d.context), HostImage(d.context), HostImage(d.context)},
        reference_path_(d.context),
        depth_(d.device, d.layouts, {.fragment_shader = "shadows_depth.frag", .depth_write = true}),
        linear_depth_(d.device, d.layouts,
                      {.fragment_shader = "shadows_depth_linear.frag", .depth_write = true}),
        lookup_(d.device, d.layouts, "shadows_lookup.comp",
                {kSampled, kSampled, kSampled, kSampled, kSampled, kSampled, kStorage, kStorage, kStorage, kStorage, kStorage, kBuffer}, 0),
        lookup_lights_(d.context, sizeof(gpu::ShadowLights), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true),
        moments_depth_(d.device, d.layouts,
                       {.fragment_shader = "shadows_moments.frag", .color_formats = {kMomentsFormat}, .depth_write = true}),
        mips_(d.device, d.layouts, "shadows_mips.comp", {kSampled, kStorage, kStorage, kStorage, kStorage}, 0) {
    // The moments are filtered trilinearly where the device can (most desktop GPUs and lavapipe);
    // elsewhere nearest texel and nearest mip.
    VkFormatProperties props{};
    vkGetPhysicalDeviceFormatProperties(d.context.physical(), kMomentsFormat, &props);
    moments_linear_ = (props.optimalTilingFeatures & VK_FORMAT_FEATURE_SAMPLED_IMAGE_FILTER_LINEAR_BIT) != 0;
    VkSamplerCreateInfo sci{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
    sci.magFilter = sci.minFilter = moments_linear_ ? VK_FILTER_LINEAR : VK_FILTER_NEAREST;
    sci.mipmapMode = moments_linear_ ? VK_SAMPLER_MIPMAP_MODE_LINEAR : VK_SAMPLER_MIPMAP_MODE_NEAREST;
    sci.addressModeU = sci.addressModeV = sci.addressModeW = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
    sci.maxLod = VK_LOD_CLAMP_NONE;
    VkSampler sampler;
    VK_CHECK(vkCreateSampler(d.device, &sci, nullptr, &sampler));
    moments_sampler_ = vk::UniqueSampler(d.device, sampler);
  }

  bool called_for(const EffectFrame& frame) const override {
    const passes::FrameSetup& f = frame.setup;
    return !f.opaque_draws.empty() && f.shadowed_light >= 0;
  }

  std::string why_not(const EffectFrame& frame) const override {
    const passes::FrameSetup& f = frame.setup;
    if (f.opaque_draws.empty()) return "off: nothing opaque casts or receives";
    return "off: no light casts shadows (point lights are lit unshadowed)";
  }

  bool has_host_stage(const Rung& rung) const override { return rung.name == "reference"; }
  std::string host_pass(const Rung&) const override { return "shadows.reference"; }

  // The reference: Embree rays from the G-buffer over each shadowed light's disk.
  HostTrace host(const HostFrame& hf, const Rung&) const override {
    std::vector<scene::Light> lights = frame_lights(hf.gpu.scene(), hf.settings);
    std::vector<int> slots = shadow_slots(lights);
    if (shadowed_light(lights) < 0) return {};  // nothing staged: the upload pass leaves everything lit
    auto from = std::make_shared<const HostSamples>(host_samples(hf));
    std::vector<std::pair<int, reference::ShadowReferenceOptions>> traces;
    for (size_t i = 0; i < lights.size(); ++i) {
      if (slots[i] < 0) continue;
      reference::ShadowReferenceOptions o;
      const scene::Light& light = lights[i];
      o.to_light = -glm::normalize(light.direction);
      o.cone = 0.5f * light.angular_diameter;
      o.positional = light.type == scene::LightType::spot;
      o.position = light.position;
      o.radius = light.radius;
      o.axis = glm::normalize(light.direction);
      o.cos_outer = std::cos(light.outer_cone);
      o.rays = uint32_t(effect_param(hf.settings, declared(params::shadows, "rays")));
      o.bounds_min = hf.gpu.scene().bounds.min;
      o.bounds_max = hf.gpu.scene().bounds.max;
      traces.push_back({slots[i], o});
    }
    check_reference_rays("shadows:reference", "shadow_rays", uint64_t(traces.front().second.rays) * traces.size(),
                         from->samples.size());
    const scene::Scene& sc = hf.gpu.scene();
    bool back_lit = false;
    for (uint32_t m = 0; m < sc.materials.size(); ++m) back_lit = back_lit || hf.gpu.back_lit(m);
    return [this, from, traces, back_lit, rays = host_ray_scene(hf), w = hf.width, h = hf.height]() -> HostStaging {
      auto paths = std::make_shared<std::vector<float>>();
      std::vector<std::pair<int, std::shared_ptr<const std::vector<float>>>> lit;
      for (auto& [slot, o] : traces)  // the back light's path is the key's (slot 0)
        lit.push_back({slot, std::make_shared<const std::vector<float>>(
                                 reference::trace_shadow(*rays, from->samples, o, back_lit && slot == 0 ? paths.get() : nullptr))});
      return [this, from, lit, paths, back_lit, w, h] {
        for (auto& [slot, values] : lit) reference_[size_t(slot)].stage(w, h, *from, *values, 1.0f);  // background: lit
        if (back_lit) reference_path_.stage(w, h, *from, *paths, -1.0f);
      };
    };
  }

  void add(EffectFrame& frame, const Rung& rung) const override {
    FrameGraph& g = frame.graph;
    passes::FrameSetup& f = frame.setup;
    const bool back_lit = back_lit_in_view(f);
    const std::vector<int> slots = shadow_slots(f.lights);
    if (rung.name == "reference") {
      for (int slot : slots)
        if (slot >= 0)
          frame.board[slot_key(slot)] = reference_[size_t(slot)].add_upload(
              g, slot == 0 ? "shadows.reference" : "shadows.reference." + std::to_string(slot), slot_key(slot), 1.0f,
              frame.setup.sample.resolve);
      if (back_lit)
        frame.board["shadow.thickness"] =
            reference_path_.add_upload(g, "shadows.reference_path", "shadow.thickness", -1.0f, frame.setup.sample.resolve);
      return;
    }
    for (CachedMap& m : maps_) m.pending = false;  // an earlier frame that never ran
    std::ostringstream note;
    std::vector<SlotLookup> lookups;
    for (size_t i = 0; i < f.lights.size(); ++i)
      if (slots[i] >= 0) lookups.push_back(add_light(frame, rung, i, slots[i], note));
    add_lookup(frame, rung, std::move(lookups), back_lit);
    if (back_lit) note << "; the back light's path through translucent materials from the key's map";
    // Say which other lights would cast but are lit unshadowed.
    std::string others;
    for (size_t i = 0; i < f.lights.size(); ++i) {
      const scene::Light& l = f.lights[i];
      // Point lights are listed whatever they ask: none is shadowed.
      if (slots[i] >= 0 || !(l.cast_shadows || l.type == scene::LightType::point)) continue;
      others += (others.empty() ? "" : ", ") + std::to_string(i) +
                (l.type == scene::LightType::point ? " (a point light: no cube maps)"
                                                   : " (" + std::to_string(SR_MAX_SHADOWED_LIGHTS) + " shadowed lights per frame)");
    }
    if (!others.empty()) note << "; lit unshadowed: light " << others;
    frame.note = note.str();
  }

 private:
  // The blackboard key (and the lighting's input) of a shadow slot's visibility.
  static std::string slot_key(int slot) { return slot == 0 ? "shadow" : "shadow." + std::to_string(slot); }

  // What the lookup needs of a slot's light: its map and how to sample it, and its constants.
  struct SlotLookup {
    int slot = 0;
    ResourceId map;
    VkSampler sampler = VK_NULL_HANDLE;
    gpu::ShadowLight light{};
    bool spot = false;
  };

  // Light `index`'s map at the rung (drawn, or kept from an earlier frame), for slot `slot`.
  SlotLookup add_light(EffectFrame& frame, const Rung& rung, size_t index, int slot, std::ostringstream& note) const {
    FrameGraph& g = frame.graph;
    passes::FrameSetup& f = frame.setup;
    // Passes of slot 0 keep their names (shadows.map); the others' add the slot (shadows.map.1).
    const std::string suffix = slot == 0 ? "" : "." + std::to_string(slot);
    const scene::Light& light = f.lights[index];
    uint32_t size = uint32_t(rung.params.at("size"));
    bool spot = light.type == scene::LightType::spot;
    int mode = int(rung.params.at("mode"));
    bool soft = mode == kPcss || mode == kVsmSoft;
    // A directional light of angular diameter a: an occluder at distance D before the receiver
    // casts a penumbra D spread wide.
    float spread = 2.0f * std::tan(0.5f * std::clamp(light.angular_diameter, 0.0f, 3.1f));
    auto fit_to = [&](const FitRegion& region) {
      if (spot) {
        std::vector<glm::vec3> points = region.casters;
        points.insert(points.end(), region.receivers.begin(), region.receivers.end());
        return fit_spot(points, light, size);
      }
      LightFit fit = fit_directional(region, light.direction, size);
      if (soft) {
        // The soft rungs' filters reach half the search area past a receiver: fitted again with
        // that margin (the texel grows a little, so the search area does not).
        float reach = 0.5f * std::clamp(fit.depth_range * spread / fit.texel, 1.0f, float(kMaxSearchTexels));
        fit = fit_directional(region, light.direction, size, reach);
      }
      return fit;
    };
    // Issue 40: fitted to the scene (every caster, and the stage where their shadow can fall),
    // the map is the same for every view, so it is drawn once and kept. A view that sees so
    // little of the scene across the light that a fit to it has texels kViewFitWins as wide or
    // finer (a close-up) gets that fit instead, drawn every frame. A spot light's texels are its cone's either way.
    const scene::Bounds& bounds = f.gpu->scene().bounds;
    const LightFit scene_fit = fit_to(scene_region(bounds, f.stage, spot ? glm::vec3(0.0f) : light.direction));
    const bool cache = effect_param(frame.settings, declared(params::shadows, "cache")) != 0.0;
    const LightFit view_fit = spot && cache ? scene_fit : fit_to(directional_region(bounds, f.stage, f.view));
    const bool by_view = !cache || view_fit.texel < kViewFitWins * scene_fit.texel;
    const LightFit& fit = by_view ? view_fit : scene_fit;

    bool variance = mode == kVsm || mode == kVsmSoft;
    ImageInfo map_info;
    map_info.format = passes::kDepthFormat;
    map_info.size = SizeClass::absolute;
    map_info.width = map_info.height = size;
    // The variance rungs draw their moments beside the depth (cleared to the far plane: d = 1).
    ImageInfo moments_info = map_info;
    moments_info.format = kMomentsFormat;
    moments_info.mips = mode == kVsmSoft ? std::min<uint32_t>(kSoftMips, uint32_t(std::bit_width(size))) : 1;
    // What the lookup reads (the depth, or the moments) is kept for a scene fit; a variance
    // rung's depth only serves the drawing and stays the frame's.
    CachedMap* kept = nullptr;
    if (!by_view) {
      vk::ImageDesc desc{size, size, 1, passes::kDepthFormat, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT};
      if (variance)
        desc = {size, size, moments_info.mips, kMomentsFormat,
                VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT};
      kept = &cached_map(map_key(frame, rung, fit), f.gpu->uid(), desc);
    }
    const bool reuse = kept && kept->drawn;
    const VkImageLayout kKept = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
    ResourceId map = kNoResource, moments = kNoResource;
    if (!variance)
      map = kept ? g.import_image("shadows.map" + suffix, kept->image, kKept) : g.create_image("shadows.map" + suffix, map_info);
    else if (!reuse)
      map = g.create_image("shadows.map" + suffix, map_info);
    if (variance)
      moments = kept ? g.import_image("shadows.moments" + suffix, kept->image, kKept) : g.create_image("shadows.moments" + suffix, moments_info);

    if (!reuse) {
      gpu::FrameUniforms lu{};
      lu.view = fit.view;
      lu.proj = fit.proj;
      lu.view_proj = fit.proj * fit.view;
      lu.camera_pos = glm::vec4(fit.eye, spot ? 0.0f : 1.0f);  // w: orthographic
      lu.depth_params = glm::vec4(fit.proj[2][2], fit.proj[3][2], fit.proj[2][3], fit.proj[3][3]);  // as camera.cpp
      lu.viewport = glm::vec4(float(size), float(size), 1.0f / float(size), 1.0f / float(size));
      VkDescriptorSet view = f.views->view_set(lu);
      g.add_pass(
          "shadows.map" + suffix,
          [&](PassBuilder& b) {
            b.write_depth(map, true, 0.0f);  // reversed-Z: clear to far
            if (variance) b.write_color(moments, true, {{1.0f, 1.0f, 0.0f, 0.0f}});
          },
          [this, &f, view, variance, spot, kept](VkCommandBuffer cmd, const PassResources&) {
            (variance ? moments_depth_ : spot ? linear_depth_ : depth_).record(cmd, f, f.opaque_draws, view);
            if (kept) kept->pending = true;  // kept once the frame has run (frame_done)
          });
      if (mode == kVsmSoft) add_mips(g, f, moments, size, moments_info.mips, suffix);
    } else {
      frame.facts.push_back({"map" + suffix, "cached"});
    }

    ResourceId lookup_map = variance ? moments : map;
    VkSampler lookup_sampler = variance ? moments_sampler_.get() : f.point_sampler;

    SlotLookup out;
    out.slot = slot, out.map = lookup_map, out.sampler = lookup_sampler, out.spot = spot;
    gpu::ShadowLight& push = out.light;
    push.light = fit.proj * fit.view;
    push.params = glm::vec4(kNormalOffsetTexels, kDepthBiasTexels, float(param(rung, "radius", 0)), fit.texel);
    push.to_light = glm::vec4(spot ? light.position : -glm::normalize(light.direction), fit.depth_range);
    // The penumbra's width per unit of d: for a directional light D spread; for a spot light of
    // radius R (shadows_lookup.comp's penumbra_texels) 2 R (D_r - D_o) / D_o, widest for an
    // occluder at the near plane and a receiver at the far one. The search area is the widest,
    // capped.
    float per_d, widest;
    if (spot) {
      per_d = 2.0f * std::max(light.radius, 0.0f) / fit.texel;
      float far = fit.near + fit.depth_range;
      widest = per_d * fit.depth_range / (fit.near * far);
    } else {
      widest = per_d = fit.depth_range * spread / fit.texel;
    }
    if (!(widest >= 0.0f)) widest = 0.0f;  // 0/0 in a vanishingly small scene
    float search = std::clamp(widest, 1.0f, float(kMaxSearchTexels));
    push.soft = glm::vec4(per_d, search, kMinVariance, fit.near);
    note << (slot == 0 ? "" : "; ") << "light " << index << (spot ? " (spot)" : "") << ", " << size << "x" << size << " map, texel " << fit.texel
         << (spot ? " world units per unit of distance from the light" : " world units");
    if (!cache)
      note << ", fitted to the view (shadow_cache=0): drawn every frame";
    else if (by_view)
      note << ", fitted to the view (its texels " << scene_fit.texel / fit.texel << "x finer than the scene's fit): drawn every frame";
    else
      note << ", fitted to the scene: " << (reuse ? "kept from an earlier frame" : "drawn and kept for the frames after");
    if (mode == kPcss || mode == kVsmSoft) note << ", search area " << search << " texels";
    if ((mode == kVsm || mode == kVsmSoft) && !moments_linear_) note << ", moments sampled nearest (no linear filtering of R32G32_SFLOAT here)";
    return out;
  }

  // One pass looks up every slot's light (issue 40: the pixel's position and normal read once),
  // each visibility at slot_key(slot); `back_lit`: the key's map also gives the back light's path
  // through translucent materials.
  void add_lookup(EffectFrame& frame, const Rung& rung, std::vector<SlotLookup> lights, bool back_lit) const {
    FrameGraph& g = frame.graph;
    passes::FrameSetup& f = frame.setup;
    std::sort(lights.begin(), lights.end(), [](auto& a, auto& b) { return a.slot < b.slot; });
    gpu::ShadowLights block{};
    uint32_t spots = 0;
    std::vector<ResourceId> maps, outs;
    std::vector<VkSampler> samplers;
    for (size_t i = 0; i < lights.size(); ++i) {
      if (lights[i].slot != int(i)) throw std::logic_error("shadows: the slots are not 0..n-1");
      block.light[i] = lights[i].light;
      spots |= lights[i].spot ? 1u << i : 0u;
      maps.push_back(lights[i].map), samplers.push_back(lights[i].sampler);
      outs.push_back(g.create_image(slot_key(int(i)), VK_FORMAT_R32_SFLOAT));
    }
    std::memcpy(lookup_lights_.mapped(), &block, sizeof block);
    // Without back light to feed, the path's binding repeats slot 0's visibility, never written.
    ResourceId path = back_lit ? g.create_image("shadow.thickness", VK_FORMAT_R32_SFLOAT) : outs[0];
    ResourceId depth = frame.board.at("gbuffer.depth"), normal = frame.board.at("gbuffer.normal");
    vk::SpecConstants spec{{0, uint32_t(rung.params.at("taps"))}, {1, uint32_t(rung.params.at("mode"))}, {2, spots},
                           {3, back_lit ? 1u : 0u}, {4, uint32_t(lights.size())}};
    uint32_t gx = (g.width() + 7) / 8, gy = (g.height() + 7) / 8;
    g.add_pass(
        "shadows.lookup",
        [&](PassBuilder& b) {
          b.read(depth);
          b.read(normal);
          for (ResourceId m : maps) b.read(m);
          for (ResourceId o : outs) b.write(o, Use::storage_write);
          if (path != outs[0]) b.write(path, Use::storage_write);
        },
        [this, &f, depth, normal, maps, samplers, outs, path, spec, gx, gy](VkCommandBuffer cmd, const PassResources& res) {
          std::vector<passes::Binding> binds{passes::Binding::sampled(res.view(depth), f.point_sampler),
                                             passes::Binding::sampled(res.view(normal), f.point_sampler)};
          // The slots past the lights repeat slot 0's map and visibility; the shader never touches them.
          for (size_t i = 0; i < SR_MAX_SHADOWED_LIGHTS; ++i)
            binds.push_back(passes::Binding::sampled(res.view(maps[i < maps.size() ? i : 0]), samplers[i < maps.size() ? i : 0]));
          for (size_t i = 0; i < SR_MAX_SHADOWED_LIGHTS; ++i) binds.push_back(passes::Binding::storage(res.view(outs[i < outs.size() ? i : 0])));
          binds.push_back(passes::Binding::storage(res.view(path)));
          binds.push_back(passes::Binding::of(lookup_lights_.handle()));
          lookup_.dispatch(cmd, f, binds, nullptr, gx, gy, 1, spec);
        },
        PassKind::compute);
    for (size_t i = 0; i < outs.size(); ++i) frame.board[slot_key(int(i))] = outs[i];
    if (back_lit) frame.board["shadow.thickness"] = path;
  }

  // A map fitted to the scene, kept across frames and requests (issue 40). Its key is what it
  // depends on: the scene's upload, what casts (the opaque draws with their materials, a MASK
  // material's colour override, whose alpha cuts it out), the rung and the fit, which holds the
  // light's direction or position and the stage. The least recently used goes past kCachedMaps;
  // a dropped scene's go with it.
  struct CachedMap {
    std::string key;
    uint64_t scene = 0;
    vk::Image image;       // the depth (compare rungs) or the moments with their mips (variance rungs)
    bool drawn = false;    // it holds the map
    bool pending = false;  // a frame drew it, not yet run
  };

  static std::string map_key(const EffectFrame& frame, const Rung& rung, const LightFit& fit) {
    const passes::FrameSetup& f = frame.setup;
    const scene::Scene& sc = f.gpu->scene();
    std::string k = rung.name;
    append_key(k, f.gpu->uid());
    for (uint32_t d : f.opaque_draws) append_key(k, d), append_key(k, f.draw_material[d]);
    for (const MaterialOverride& o : frame.settings.materials)
      if (o.material < sc.materials.size() && sc.materials[o.material].alpha_mode == scene::AlphaMode::mask)
        append_key(k, o.material), append_key(k, o.base_color);
    append_key(k, fit.view), append_key(k, fit.proj), append_key(k, fit.perspective);
    return k;
  }

  // The kept map for `key`, made (not drawn) when new, in the image of the least recently used
  // when that is past kCachedMaps and alike (a ladder going through the rungs frame by frame
  // would otherwise make an image each frame). The render thread is the only caller, and it
  // waits on each frame before the next.
  CachedMap& cached_map(const std::string& key, uint64_t scene, const vk::ImageDesc& desc) const {
    maps_.remove_if([](const CachedMap& m) { return !GpuScene::live(m.scene); });
    for (auto it = maps_.begin(); it != maps_.end(); ++it)
      if (it->key == key) {
        maps_.splice(maps_.begin(), maps_, it);
        return maps_.front();
      }
    if (maps_.size() >= kCachedMaps && maps_.back().image.desc() == desc) {
      maps_.splice(maps_.begin(), maps_, std::prev(maps_.end()));
      maps_.front().key = key, maps_.front().scene = scene, maps_.front().drawn = maps_.front().pending = false;
      return maps_.front();
    }
    maps_.push_front({key, scene, vk::Image(ctx_, desc)});
    while (maps_.size() > kCachedMaps) maps_.pop_back();
    return maps_.front();
  }

 public:
  // A map counts as drawn once the frame that drew it has run.
  void frame_done(bool ran) const override {
    for (CachedMap& m : maps_) {
      if (ran && m.pending) m.drawn = true;
      m.pending = false;
    }
  }

 private:
  // Whether an opaque draw in view lets back light through: the lighting then wants the light's
  // path through it (shadow.thickness).
  static bool back_lit_in_view(const passes::FrameSetup& f) {
    return opaque_draws_in_view(f, [&](uint32_t m) { return f.gpu->back_lit(m); }) > 0;
  }

  // vsm-soft's mip chain of the moments, four levels per pass.
  void add_mips(FrameGraph& g, const passes::FrameSetup& f, ResourceId moments, uint32_t size, uint32_t mips,
                const std::string& suffix) const {
    for (uint32_t first = 0; first + 1 < mips; first += 4) {
      uint32_t levels = std::min<uint32_t>(4, mips - 1 - first);
      uint32_t threads = std::max(size >> (first + 1), 1u), groups = (threads + 15) / 16;
      vk::SpecConstants spec{{0, levels}};
      g.add_pass(
          "shadows.mips" + std::to_string(first + 1) + "to" + std::to_string(first + levels) + suffix,
          [&](PassBuilder& b) {
            b.read(moments, Use::sampled, {first, 1, 0, 1});
            b.write(moments, Use::storage_write, {first + 1, levels, 0, 1});
          },
          [this, &f, moments, first, levels, spec, groups](VkCommandBuffer cmd, const PassResources& res) {
            std::vector<passes::Binding> binds{passes::Binding::sampled(res.view(moments, {first, 1, 0, 1}), f.point_sampler)};
            // out1..out4: the mips after `first`; those the pass does not make repeat its last.
            for (uint32_t i = 1; i <= 4; ++i)
              binds.push_back(passes::Binding::storage(res.view(moments, {first + std::min(i, levels), 1, 0, 1})));
            mips_.dispatch(cmd, f, binds, nullptr, groups, groups, 1, spec);
          },
          PassKind::compute);
    }
  }

  const vk::Context& ctx_;
  mutable std::list<CachedMap> maps_;
  mutable std::array<HostImage, SR_MAX_SHADOWED_LIGHTS> reference_;  // the host stage's visibility, per slot
  mutable HostImage reference_path_;  // and the back light's path (trace_shadow's `paths`)
  passes::ScenePass depth_;
  passes::ScenePass linear_depth_;   // a spot light's perspective map: linear depth (shadows_depth_linear.frag)
  passes::ComputePass lookup_;
  vk::Buffer lookup_lights_;  // the lookup's gpu::ShadowLights, written as each frame is declared (it runs before the next)
  passes::ScenePass moments_depth_;  // the variance rungs' map: depth and moments
  passes::ComputePass mips_;
  vk::UniqueSampler moments_sampler_;
  bool moments_linear_ = false;
};

}  // namespace

std::unique_ptr<Effect> make_shadows(const EffectDevice& device) {
  auto e = std::make_unique<ShadowsEffect>(device);
  e->light_transport().blackboard({"gbuffer.depth", "gbuffer.normal"}, {"shadow", "shadow.thickness", "shadow.1", "shadow.2", "shadow.3"});
  return e;
}

}  // namespace showroom::effects
