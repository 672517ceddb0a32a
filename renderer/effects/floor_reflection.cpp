// `floor_reflection`: the Porsche showcase's blurred planar floor reflections (seed) on
// stage=reflective-floor, or on SHOWROOM_planar_reflector meshes in any plane. The scene's draws
// (opaque, then BLEND and glass over them back to front as the frame draws them, colour only)
// are rendered again from the camera mirrored in the plane (forward.frag's MIRROR variant: lit,
// only what is on the eye's side of the plane, in alpha the blur's sigma for each point's
// distance from it), then blurred by that distance (include/floor_reflection.glsl: contact stays
// sharp, the blur widens with height and the floor's roughness), then added to the floor's
// pixels weighted by its Fresnel (its own F0), looked up along its normals, in place of the
// environment's specular that the reflection covers. The mirrored render's projection is flipped in
// x so that its triangles keep their winding (the reflection alone would flip it); the lookup
// flips back. A camera on or under the plane sees no reflection. The reference does not model
// the blur: it weights the mirrored render's texels by the floor's GGX lobe towards where each
// texel's point lies (floor_reflection_lobe.frag); `gather` is the blur's own kernels unseparated.
#include <algorithm>
#include <bit>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

#include "effects/effect.h"
#include "vk/spirv_reflect.h"

namespace showroom::effects {

namespace {
constexpr VkFormat kSigmaFormat = VK_FORMAT_R16_SFLOAT;
constexpr VkFormat kPyramidFormat = VK_FORMAT_R32G32B32A32_SFLOAT;  // positions: half floats would round them
enum Blur { kMirror = 0, kSeparable = 1, kGather = 2, kLobe = 3 };

class FloorReflectionEffect : public Effect {
 public:
  explicit FloorReflectionEffect(const EffectDevice& d)
      : Effect({"floor_reflection",
                "the scene mirrored in a reflective floor (stage=reflective-floor) or a planar reflector, blurred by each point's "
                "height above it",
                Stage::post,
                {{"mirror", "the mirrored render, unblurred", {{"blur", kMirror}, {"scale", 1.0}}},
                 {"blur-half", "rendered and blurred at half size", {{"blur", kSeparable}, {"scale", 0.5}}},
                 {"blur", "the separable height-aware blur at full size", {{"blur", kSeparable}, {"scale", 1.0}}},
                 {"gather", "the same per-point kernels gathered in 2D, every texel, at full size", {{"blur", kGather}, {"scale", 1.0}}},
                 {"reference", "per floor pixel, the GGX-lobe-weighted mean of the mirrored render over all its texels, weighted by "
                               "the solid angle each subtends from the floor point (a quadtree over its mips past 8 texels)",
                  {{"blur", kLobe}, {"scale", 1.0}}}},
                {{Quality::draft, "blur-half"}, {Quality::balanced, "blur-half"}, {Quality::high, "blur"}, {Quality::reference, "reference"}},
                Output::color}),
        env_layout_(d.device, passes::ForwardEnvironment::create_layout(d.device)),
        layout_(d.device, vk::create_pipeline_layout(d.device, {d.layouts.frame, d.layouts.material, env_layout_}, 8)),
        mirror_(d.device, d.layouts,
                {.fragment_shader = "forward.frag",
                 .layout = layout_,
                 .color_formats = {passes::kHdrFormat},
                 .depth_write = true,
                 .fragment_spec = {{SR_MIRROR_CONSTANT_ID, SR_MIRROR_OPAQUE}}}),
        // BLEND draws over the mirrored opaque ones as the frame's forward blend pass draws them
        // (glass: its tint, then its reflection), colour only: alpha keeps the sigma behind.
        mirror_blend_(d.device, d.layouts,
                      {.fragment_shader = "forward.frag",
                       .layout = layout_,
                       .color_formats = {passes::kHdrFormat},
                       .depth_write = false,
                       .blend = vk::Blend::premultiplied_over,
                       .fragment_spec = {{SR_MIRROR_CONSTANT_ID, SR_MIRROR_BLENDED}},
                       .write_alpha = false}),
        mirror_tint_(d.device, d.layouts,
                     {.fragment_shader = "forward_tint.frag",
                      .layout = layout_,
                      .color_formats = {passes::kHdrFormat},
                      .depth_write = false,
                      .blend = vk::Blend::multiply,
                      .fragment_spec = {{SR_MIRROR_CONSTANT_ID, SR_MIRROR_BLENDED}},
                      .write_alpha = false}),
        blur_h_(d.device, d.layouts, "floor_reflection_blur_h.frag", 1, {passes::kHdrFormat, kSigmaFormat}),
        blur_v_(d.device, d.layouts, "floor_reflection_blur.frag", 2, {passes::kHdrFormat}, passes::FullscreenPass::Filter::point,
                VK_FORMAT_UNDEFINED, 0, passes::FullscreenPass::Pixels::all, vk::SpecConstants{{0, 1}}),
        gather_(d.device, d.layouts, "floor_reflection_blur.frag", 2, {passes::kHdrFormat}, passes::FullscreenPass::Filter::point,
                VK_FORMAT_UNDEFINED, 0, passes::FullscreenPass::Pixels::all, vk::SpecConstants{{0, 2}}),
        pyramid0_(d.device, d.layouts, "floor_reflection_pyramid.frag", 2, {kPyramidFormat, kPyramidFormat},
                  passes::FullscreenPass::Filter::point, VK_FORMAT_UNDEFINED, 0, passes::FullscreenPass::Pixels::all, vk::SpecConstants{{0, 0}}),
        pyramid_(d.device, d.layouts, "floor_reflection_pyramid.frag", 2, {kPyramidFormat, kPyramidFormat},
                 passes::FullscreenPass::Filter::point, VK_FORMAT_UNDEFINED, 0, passes::FullscreenPass::Pixels::all, vk::SpecConstants{{0, 1}}),
        // Per target (TARGET: the stage's pixels, 0, or the reflectors', 1).
        lobe_{passes::FullscreenPass(d.device, d.layouts, "floor_reflection_lobe.frag", 4, {passes::kHdrFormat},
                                     passes::FullscreenPass::Filter::point, VK_FORMAT_UNDEFINED, 0,
                                     passes::FullscreenPass::Pixels::all, vk::SpecConstants{{0, 0}}),
              passes::FullscreenPass(d.device, d.layouts, "floor_reflection_lobe.frag", 4, {passes::kHdrFormat},
                                     passes::FullscreenPass::Filter::point, VK_FORMAT_UNDEFINED, 0,
                                     passes::FullscreenPass::Pixels::all, vk::SpecConstants{{0, 1}})},
        apply_{passes::FullscreenPass(d.device, d.layouts, "floor_reflection_apply.frag", 7, {passes::kHdrFormat},
                                      passes::FullscreenPass::Filter::point, VK_FORMAT_UNDEFINED, 1u << 3,
                                      passes::FullscreenPass::Pixels::all, vk::SpecConstants{{0, 0}, {1, 0}}),
               passes::FullscreenPass(d.device, d.layouts, "floor_reflection_apply.frag", 7, {passes::kHdrFormat},
                                      passes::FullscreenPass::Filter::point, VK_FORMAT_UNDEFINED, 1u << 3,
                                      passes::FullscreenPass::Pixels::all, vk::SpecConstants{{0, 0}, {1, 1}})},
        apply_raw_{passes::FullscreenPass(d.device, d.layouts, "floor_reflection_apply.frag", 7, {passes::kHdrFormat},
                                          passes::FullscreenPass::Filter::point, VK_FORMAT_UNDEFINED, 0,
                                          passes::FullscreenPass::Pixels::all, vk::SpecConstants{{0, 1}, {1, 0}}),
                   passes::FullscreenPass(d.device, d.layouts, "floor_reflection_apply.frag", 7, {passes::kHdrFormat},
                                          passes::FullscreenPass::Filter::point, VK_FORMAT_UNDEFINED, 0,
                                          passes::FullscreenPass::Pixels::all, vk::SpecConstants{{0, 1}, {1, 1}})},
        apply_lobe_{passes::FullscreenPass(d.device, d.layouts, "floor_reflection_apply.frag", 7, {passes::kHdrFormat},
                                           passes::FullscreenPass::Filter::point, VK_FORMAT_UNDEFINED, 1u << 3,
                                           passes::FullscreenPass::Pixels::all, vk::SpecConstants{{0, 0}, {1, 0}, {2, 0}}),
                    passes::FullscreenPass(d.device, d.layouts, "floor_reflection_apply.frag", 7, {passes::kHdrFormat},
                                           passes::FullscreenPass::Filter::point, VK_FORMAT_UNDEFINED, 1u << 3,
                                           passes::FullscreenPass::Pixels::all, vk::SpecConstants{{0, 0}, {1, 1}, {2, 0}})} {
    vk::check_bindings("forward.frag", 2, {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                                           VK_DESCRIPTOR_TYPE_STORAGE_BUFFER});
  }

  bool called_for(const EffectFrame& frame) const override {
    std::optional<Plane> p = plane(frame.setup, frame.settings);
    return p && above(frame.setup, *p);
  }
  std::string why_not(const EffectFrame& frame) const override {
    std::optional<Plane> p = plane(frame.setup, frame.settings);
    if (!p) return "off: no reflective floor (stage=reflective-floor) and no SHOWROOM_planar_reflector in view";
    return p->stage ? "off: the camera is on or under the floor's plane" : "off: the camera is on the reflector's plane";
  }

  void add(EffectFrame& frame, const Rung& rung) const override {
    FrameGraph& g = frame.graph;
    passes::FrameSetup& f = frame.setup;
    const int blur = int(rung.params.at("blur"));
    const float scale = float(rung.params.at("scale"));
    const uint32_t w = std::max(1u, uint32_t(float(g.width()) * scale)), h = std::max(1u, uint32_t(float(g.height()) * scale));

    // The camera mirrored in the plane n.p = w (Householder: I - 2 n n^T, then 2 w n), its
    // projection flipped in x: det(V M) det(F P) > 0.
    const Plane surface = *plane(f, frame.settings);
    const int target = surface.stage ? 0 : 1;
    const glm::vec3 n = facing_eye(f, surface);
    const float w_plane = n == surface.normal ? surface.offset : -surface.offset;
    glm::mat4 mirror(1.0f);
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) mirror[c][r] = (c == r ? 1.0f : 0.0f) - 2.0f * n[r] * n[c];
    mirror[3] = glm::vec4(2.0f * w_plane * n, 1.0f);
    // The plane, towards the eye: forward.frag's clip and height (the mirrored view's), the lobe's
    // and the apply's normal (the frame's).
    const glm::vec4 plane_constants(n, w_plane);
    f.constants.mirror_plane = plane_constants;
    View mv = f.view;
    mv.view = f.view.view * mirror;
    mv.proj = glm::scale(glm::mat4(1.0f), glm::vec3(-1.0f, 1.0f, 1.0f)) * f.view.proj;
    mv.eye = glm::vec3(mirror * glm::vec4(f.view.eye, 1.0f));
    gpu::FrameUniforms u = f.constants;
    gpu::FrameUniforms m = frame_uniforms(mv, w, h);
    u.view = m.view, u.proj = m.proj, u.view_proj = m.view_proj;
    std::copy(std::begin(m.ray_origin), std::end(m.ray_origin), std::begin(u.ray_origin));
    std::copy(std::begin(m.ray_dir), std::end(m.ray_dir), std::begin(u.ray_dir));
    u.depth_params = m.depth_params, u.camera_pos = m.camera_pos, u.viewport = m.viewport;
    u.mirror_plane = plane_constants;
    u.mirror_surface.x = surface.roughness;  // the blur's sigma (include/floor_reflection.glsl)
    VkDescriptorSet view = f.views->view_set(u);
    // A reflector does not reflect itself (under a reflective stage it is the scene's).
    std::vector<uint32_t> opaque;
    for (uint32_t i : f.opaque_draws)
      if (surface.stage || !f.gpu->scene().draws[i].reflector) opaque.push_back(i);

    passes::ForwardEnvironment env = passes::ForwardEnvironment::import(g, f);
    ImageInfo info{passes::kHdrFormat, SizeClass::frame, scale};
    ResourceId raw = g.create_image("floor_reflection.mirrored", info);
    ResourceId depth = g.create_image("floor_reflection.depth", ImageInfo{passes::kDepthFormat, SizeClass::frame, scale});
    g.add_pass(
        "floor_reflection.render",
        [&](PassBuilder& b) {
          env.read(b);
          b.write_color(raw, true, {{0.0f, 0.0f, 0.0f, -1.0f}});  // alpha below 0: nothing reflected
          b.write_depth(depth, true, 0.0f);
        },
        [this, &f, view, env, opaque, blend = mirror_order(f, mv.eye, surface.stage)](VkCommandBuffer cmd, const PassResources& res) {
          env.bind(cmd, layout_, env_layout_, f, res);
          mirror_.record(cmd, f, opaque, view);
          for (uint32_t i : blend) {
            if (f.transmissive[i]) mirror_tint_.record(cmd, f, {i}, view);
            mirror_blend_.record(cmd, f, {i}, view);
          }
        });

    // The blur runs only around what the mirrored render can hold: the scene's bounds as the
    // mirrored view sees them, widened by the blur's reach (a frame whose product fills a tenth of
    // it blurs a tenth); the blurred image is cleared whole first, since the apply reads it all.
    const VkRect2D area = reflected_area(f.gpu->scene().bounds, mv.proj * mv.view, w, h, SR_REFLECTION_REACH);
    VkRect2D rows = area;  // the horizontal half also covers the rows the vertical half reads
    rows.offset.y = std::max(0, area.offset.y - SR_REFLECTION_REACH);
    rows.extent.height = std::min(h, uint32_t(area.offset.y) + area.extent.height + SR_REFLECTION_REACH) - uint32_t(rows.offset.y);
    ResourceId reflection = raw, half, sigma;
    if (blur != kMirror) reflection = g.create_image("floor_reflection.blurred", info);
    if (blur == kSeparable) {
      half = g.create_image("floor_reflection.blur_h", info);
      sigma = g.create_image("floor_reflection.sigma", ImageInfo{kSigmaFormat, SizeClass::frame, scale});
    }
    if (blur == kSeparable || blur == kGather) {
      // The graph keeps what a pass with a render area leaves outside it: that is cleared here.
      std::vector<ResourceId> cleared{reflection};
      if (half.valid()) cleared.push_back(half), cleared.push_back(sigma);
      g.add_pass(
          "floor_reflection.clear",
          [&](PassBuilder& b) {
            for (ResourceId id : cleared) b.write(id, Use::transfer_dst);
          },
          [cleared](VkCommandBuffer cmd, const PassResources& res) {
            VkClearColorValue none{};
            VkImageSubresourceRange all{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
            for (ResourceId id : cleared)
              vkCmdClearColorImage(cmd, res.image(id).handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &none, 1, &all);
          },
          PassKind::transfer);
    }
    if (blur == kSeparable) {
      g.add_pass(
          "floor_reflection.blur_h",
          [&](PassBuilder& b) {
            b.read(raw);
            b.write_color(half, false);
            b.write_color(sigma, false);
            b.render_area(rows);
          },
          [this, &f, raw](VkCommandBuffer cmd, const PassResources& res) { blur_h_.record(cmd, res, f, {raw}); });
      g.add_pass(
          "floor_reflection.blur_v",
          [&](PassBuilder& b) {
            b.read(half);
            b.read(sigma);
            b.write_color(reflection, false);
            b.render_area(area);
          },
          [this, &f, half, sigma](VkCommandBuffer cmd, const PassResources& res) { blur_v_.record(cmd, res, f, {half, sigma}); });
    } else if (blur == kGather) {
      g.add_pass(
          "floor_reflection.gather",
          [&](PassBuilder& b) {
            b.read(raw);
            b.write_color(reflection, false);
            b.render_area(area);
          },
          [this, &f, raw](VkCommandBuffer cmd, const PassResources& res) { gather_.record(cmd, res, f, {raw, raw}); });
    } else if (blur == kLobe) {
      add_lobe(frame, raw, depth, reflection, lobe_[target]);
    }

    ResourceId hdr = frame.board.at("hdr"), gdepth = frame.board.at("gbuffer.depth"), material = frame.board.at("gbuffer.material"),
               normal = frame.board.at("gbuffer.normal"), albedo = frame.board.at("gbuffer.albedo");
    // The floor's environment specular, taken out where the reflection covers it: the ibl
    // effect's image, or (its hemisphere, computed in the shader) a stand-in it does not read.
    ResourceId ambient = frame.board.count("ambient.specular")
                             ? frame.board.at("ambient.specular")
                             : g.import_image("white", *f.white, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
    ResourceId out = g.create_image("floor_reflection.hdr", passes::kHdrFormat);
    // The reference's texels are each one floor pixel's lobe integral: read unperturbed.
    const passes::FullscreenPass& apply = blur == kMirror ? apply_raw_[target] : blur == kLobe ? apply_lobe_[target] : apply_[target];
    g.add_pass(
        "floor_reflection.apply",
        [&](PassBuilder& b) {
          b.read(hdr);
          b.read(gdepth);
          b.read(material);
          b.read(reflection);
          b.read(ambient);
          b.read(normal);
          b.read(albedo);
          b.write_color(out, true);
        },
        [&apply, &f, hdr, gdepth, material, reflection, ambient, normal, albedo](VkCommandBuffer cmd, const PassResources& res) {
          apply.record(cmd, res, f, {hdr, gdepth, material, reflection, ambient, normal, albedo});
        });
    frame.board["hdr"] = out;
    frame.note = std::to_string(w) + "x" + std::to_string(h) + " mirrored render of " + std::to_string(f.opaque_draws.size()) +
                 " opaque and " + std::to_string(f.blend_draws.size()) + " blended draws, floor roughness " + std::to_string(frame.settings.floor_roughness) +
                 (blur == kMirror ? std::string() : ", blurred over " + std::to_string(area.extent.width) + "x" + std::to_string(area.extent.height));
  }

 private:
  // The reference: the mirrored render and its mirror images' positions into a square pyramid
  // of a power of two (every texel of mip k the mean of 2^k x 2^k of mip 0), then the GGX lobe's
  // quadrature over it at every floor pixel, over the whole image (its tails reach past the blur's).
  void add_lobe(EffectFrame& frame, ResourceId raw, ResourceId depth, ResourceId reflection, const passes::FullscreenPass& lobe) const {
    FrameGraph& g = frame.graph;
    passes::FrameSetup& f = frame.setup;
    const uint32_t side = std::bit_ceil(std::max(g.width(), g.height())), mips = uint32_t(std::bit_width(side));
    ImageInfo info{kPyramidFormat, SizeClass::absolute, 1.0f, side, side, mips};
    ResourceId color = g.create_image("floor_reflection.pyramid_color", info);
    ResourceId position = g.create_image("floor_reflection.pyramid_position", info);
    g.add_pass(
        "floor_reflection.pyramid",
        [&](PassBuilder& b) {
          b.read(raw);
          b.read(depth);
          b.write_color(color, true, {}, {0, 1, 0, 1});
          b.write_color(position, true, {}, {0, 1, 0, 1});
        },
        [this, &f, raw, depth](VkCommandBuffer cmd, const PassResources& res) { pyramid0_.record(cmd, res, f, {raw, depth}); });
    for (uint32_t m = 1; m < mips; ++m)
      g.add_pass(
          "floor_reflection.pyramid" + std::to_string(m),
          [&](PassBuilder& b) {
            b.read(color, Use::sampled, {m - 1, 1, 0, 1});
            b.read(position, Use::sampled, {m - 1, 1, 0, 1});
            b.write_color(color, true, {}, {m, 1, 0, 1});
            b.write_color(position, true, {}, {m, 1, 0, 1});
          },
          [this, &f, color, position, m](VkCommandBuffer cmd, const PassResources& res) {
            pyramid_.record_views(cmd, f, {res.view(color, {m - 1, 1, 0, 1}), res.view(position, {m - 1, 1, 0, 1})});
          });
    ResourceId gdepth = frame.board.at("gbuffer.depth"), material = frame.board.at("gbuffer.material");
    g.add_pass(
        "floor_reflection.reference",
        [&](PassBuilder& b) {
          b.read(color);
          b.read(position);
          b.read(gdepth);
          b.read(material);
          b.write_color(reflection, true);
        },
        [&lobe, &f, color, position, gdepth, material](VkCommandBuffer cmd, const PassResources& res) {
          lobe.record(cmd, res, f, {color, position, gdepth, material});
        });
  }

  // The frame's BLEND draws, back to front from the mirrored eye (their bounds' centres).
  static std::vector<uint32_t> mirror_order(const passes::FrameSetup& f, glm::vec3 eye, bool keep_reflectors) {
    std::vector<std::pair<float, uint32_t>> by_distance;
    for (uint32_t i : f.blend_draws) {
      const scene::Draw& d = f.gpu->scene().draws[i];
      if (d.reflector && !keep_reflectors) continue;
      glm::vec3 c = (d.bounds_min + d.bounds_max) * 0.5f - eye;
      by_distance.push_back({glm::dot(c, c), i});
    }
    std::stable_sort(by_distance.begin(), by_distance.end(), [](auto& a, auto& b) { return a.first > b.first; });
    std::vector<uint32_t> out;
    for (auto& [d, i] : by_distance) out.push_back(i);
    return out;
  }

  // The pixels of a w x h image that `view_proj` can put the bounds' corners on, widened by
  // `reach`; the whole image where a corner lies behind the eye.
  static VkRect2D reflected_area(const scene::Bounds& b, const glm::mat4& view_proj, uint32_t w, uint32_t h, int reach) {
    const VkRect2D whole{{0, 0}, {w, h}};
    if (b.empty()) return whole;
    float x0 = float(w), y0 = float(h), x1 = 0.0f, y1 = 0.0f;
    for (int i = 0; i < 8; ++i) {
      glm::vec3 c(i & 1 ? b.max.x : b.min.x, i & 2 ? b.max.y : b.min.y, i & 4 ? b.max.z : b.min.z);
      glm::vec4 clip = view_proj * glm::vec4(c, 1.0f);
      if (!(clip.w > 1e-6f) || !std::isfinite(clip.x) || !std::isfinite(clip.y)) return whole;
      glm::vec2 p = (glm::vec2(clip) / clip.w * 0.5f + 0.5f) * glm::vec2(float(w), float(h));
      x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
    }
    const float margin = float(reach + 1);
    VkRect2D r = pixel_rect(glm::vec2(x0, y0) - margin, glm::vec2(x1, y1) + margin, w, h);
    if (r.extent.width == 0 || r.extent.height == 0) return {{0, 0}, {1, 1}};  // nothing of it on the image: one texel, cleared
    return r;
  }

  // What the frame mirrors in: the reflective stage, else the scene's planar reflectors (one
  // plane, the import checked) when one of their draws is in view; its roughness the stage's
  // floor_roughness or the first reflector's material's.
  struct Plane {
    glm::vec3 normal{0.0f, 1.0f, 0.0f};
    float offset = 0.0f;  // normal . p on the plane
    float roughness = 0.0f, size = 1.0f;
    bool stage = true;  // the stage's pixels get the reflection, else the reflectors'
  };
  static std::optional<Plane> plane(const passes::FrameSetup& f, const FrameSettings& settings) {
    if (f.stage.kind == StageKind::reflective_floor && f.stage.drawn())
      return Plane{glm::vec3(0.0f, 1.0f, 0.0f), f.stage.centre.y, f.constants.stage_surface.x, f.stage.radius, true};
    const scene::Scene& s = f.gpu->scene();
    if (!s.reflector_plane) return std::nullopt;
    const glm::mat4 view_proj = f.view.proj * f.view.view;
    for (uint32_t i : f.opaque_draws) {
      const scene::Draw& d = s.draws[i];
      if (!d.reflector || !box_in_view(d.bounds_min, d.bounds_max, view_proj)) continue;
      // Its material's roughness factor, as the request overrides it (a roughness texture is
      // seen by the apply pass, through the G-buffer, not by the blur's sigma).
      uint32_t material = f.draw_material[i];
      float roughness = s.materials[material].roughness;
      for (const MaterialOverride& o : settings.materials)
        if (o.material == material && o.roughness) roughness = *o.roughness;
      return Plane{glm::vec3(*s.reflector_plane), s.reflector_plane->w, std::clamp(roughness, 0.0f, 1.0f),
                   std::max(1.0f, glm::length(d.bounds_max - d.bounds_min)), false};
    }
    return std::nullopt;
  }
  // The eye's signed distance from the plane along its normal (orthographic: the view's +Z, towards
  // the eye, along it), in units of the plane's size for the tolerance.
  static float eye_side(const passes::FrameSetup& f, const Plane& p) {
    if (f.view.orthographic) return glm::dot(glm::vec3(glm::transpose(f.view.view)[2]), p.normal) * std::max(1.0f, p.size);
    return glm::dot(p.normal, f.view.eye) - p.offset;
  }
  // Whether the eye is off the plane on the side that reflects: the stage's top; either side of
  // a reflector (whose material culls its back if it has one).
  static bool above(const passes::FrameSetup& f, const Plane& p) {
    float side = eye_side(f, p);
    if (!p.stage) side = std::abs(side);
    return std::isfinite(side) && side > 1e-6f * std::max(1.0f, p.size);
  }
  // The plane's normal turned towards the eye.
  static glm::vec3 facing_eye(const passes::FrameSetup& f, const Plane& p) { return eye_side(f, p) >= 0.0f ? p.normal : -p.normal; }

  vk::UniqueSetLayout env_layout_;
  vk::UniquePipelineLayout layout_;
  passes::ScenePass mirror_, mirror_blend_, mirror_tint_;
  passes::FullscreenPass blur_h_, blur_v_, gather_, pyramid0_, pyramid_;
  passes::FullscreenPass lobe_[2], apply_[2], apply_raw_[2], apply_lobe_[2];  // by target: the stage, the reflectors
};
}  // namespace

std::unique_ptr<Effect> make_floor_reflection(const EffectDevice& device) {
  auto e = std::make_unique<FloorReflectionEffect>(device);
  e->light_transport().blackboard({"hdr", "gbuffer.depth", "gbuffer.material", "gbuffer.normal", "gbuffer.albedo"}, {"hdr"},
                                  {"ambient.specular"});
  return e;
}

}  // namespace showroom::effects
