// `glow`: glow sprites, the Porsche showcase's small lights and flares (seed: "Lens flares not
// cut off by geometry"): a camera-facing disc at every SHOWROOM_glow node and at every point or
// spot light with an emitting sphere (extras.showroom.radius), drawn over the geometry
// (shaders/glow.vert moves it to the near plane) and faded by the share of the light's core that
// the depth buffer occludes, from depth taps around the light's projected position. The rungs
// are the number of taps; the reference visits every texel of the core's disc. The sprites are
// added to the HDR image before the other post effects (bloom spreads them).
#include <algorithm>
#include <array>
#include <cmath>

#include "effects/effect.h"
#include "vk/check.h"
#include "vk/spirv_reflect.h"

namespace showroom::effects {

namespace {
// A frame draws at most this many sprites (the first in scene order); explain says so.
constexpr size_t kMaxSprites = 256;
// A light's glow reaches this many times its emitting sphere's radius.
constexpr float kLightGlowScale = 4.0f;

class GlowEffect : public Effect {
 public:
  explicit GlowEffect(const EffectDevice& d)
      : Effect({"glow",
                "camera-facing glow sprites at SHOWROOM_glow nodes and at point and spot lights with a radius, drawn "
                "over the geometry and faded by the depth taps that find their core occluded",
                Stage::post,
                {{"taps-1", "one depth tap, at the light's centre", {{"taps", 1}}},
                 {"taps-4", "four taps over the light's core", {{"taps", 4}}},
                 {"on", "sixteen taps over the core: the default", {{"taps", 16}}},
                 {"taps-64", "sixty-four taps over the core", {{"taps", 64}}},
                 {"reference", "every texel of the core's disc (a grid as fine past 256 pixels)", {{"taps", 0}}}},
                {{Quality::draft, "taps-4"}, {Quality::balanced, "on"}, {Quality::high, "on"}, {Quality::reference, "reference"}},
                Output::color,
                "reference",
                {},
                // Measured as seen, over every pixel: a sprite lies over the background as much as over geometry.
                true}),
        device_(d.device),
        clamp_(d.device, d.layouts, "glow_clamp.comp", {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE}, 16) {
    vk::check_bindings("glow.vert", 1, {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER});
    set_layout_ = vk::UniqueSetLayout(
        d.device, vk::create_set_layout(d.device, {{0, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_VERTEX_BIT, nullptr}}));
    layout_ = vk::UniquePipelineLayout(d.device, vk::create_pipeline_layout(d.device, {d.layouts.frame, set_layout_},
                                                                            sizeof(gpu::GlowSprite)));
    vk::GraphicsPipelineDesc desc;
    desc.vertex_shader = "glow.vert";
    desc.fragment_shader = "glow.frag";
    desc.layout = layout_;
    desc.color_formats = {passes::kHdrFormat};
    desc.blend = vk::Blend::add;
    pipeline_ = vk::GraphicsPipeline(d.device, d.layouts.pipeline_cache, std::move(desc));
  }

  bool called_for(const EffectFrame& frame) const override { return !sprites(frame.setup, 1, nullptr, 1).empty(); }
  std::string why_not(const EffectFrame&) const override {
    return "off: no glow in view (a SHOWROOM_glow node, or a point or spot light with a radius)";
  }

  void add(EffectFrame& frame, const Rung& rung) const override {
    FrameGraph& g = frame.graph;
    const passes::FrameSetup& f = frame.setup;
    size_t total = 0;
    VkRect2D covered{};
    std::vector<gpu::GlowSprite> list = sprites(f, int(rung.params.at("taps")), &total, kMaxSprites, &covered);
    ResourceId depth = frame.board.at("gbuffer.depth"), hdr = frame.board.at("hdr");
    // Added straight into the HDR image, then the rectangle the sprites cover is put back from
    // +Inf where a sum overflowed (shaders/glow_clamp.comp): on lavapipe a full-screen pass that
    // adds an image of the sprites costs 4.8 ms at 1024x768, the rectangle a share of that.
    g.add_pass(
        "glow.sprites",
        [&](PassBuilder& b) {
          b.read(depth);
          b.read(hdr, Use::color_attachment);
          b.write_color(hdr, false);
        },
        [this, &f, depth, list](VkCommandBuffer cmd, const PassResources& res) {
          VkDescriptorSet set = f.arena->allocate(set_layout_);
          passes::write_bindings(device_, set, {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                                 {passes::Binding::sampled(res.view(depth), f.point_sampler)});
          vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline_.get());
          VkDescriptorSet sets[2] = {f.frame_set, set};
          vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, layout_, 0, 2, sets, 0, nullptr);
          for (const gpu::GlowSprite& s : list) {
            vkCmdPushConstants(cmd, layout_, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(s), &s);
            vkCmdDraw(cmd, 3, 1, 0, 0);
          }
        });
    const std::array<int32_t, 4> rect{covered.offset.x, covered.offset.y, int32_t(covered.extent.width), int32_t(covered.extent.height)};
    if (rect[2] > 0 && rect[3] > 0) {
      uint32_t gx = (uint32_t(rect[2]) + 7) / 8, gy = (uint32_t(rect[3]) + 7) / 8;
      g.add_pass(
          "glow.clamp",
          [&](PassBuilder& b) {
            b.read(hdr, Use::storage_read);
            b.write(hdr, Use::storage_write, {}, false);
          },
          [this, &f, hdr, rect, gx, gy](VkCommandBuffer cmd, const PassResources& res) {
            clamp_.dispatch(cmd, f, {passes::Binding::storage(res.view(hdr))}, rect.data(), gx, gy);
          },
          PassKind::compute);
    }
    int taps = int(rung.params.at("taps"));
    frame.note = std::to_string(list.size()) + " sprites in view" +
                 (total > list.size() ? " (of " + std::to_string(total) + "; at most " + std::to_string(kMaxSprites) + " are drawn)" : "") +
                 ", " + (taps > 0 ? std::to_string(taps) + " taps" : std::string("every texel of the core"));
  }

 private:
  // The frame's sprites whose disc may touch the image, at most kMaxSprites (`total`: how many
  // there were); `limit` stops the search early (called_for needs one). `covered`: the pixels the
  // drawn sprites' discs cover (as glow.vert sizes them), with a pixel's margin.
  static std::vector<gpu::GlowSprite> sprites(const passes::FrameSetup& f, int taps, size_t* total, size_t limit = kMaxSprites,
                                              VkRect2D* covered = nullptr) {
    std::vector<gpu::GlowSprite> out;
    if (!f.gpu) return out;
    const scene::Scene& scene = f.gpu->scene();
    size_t seen = 0;
    glm::mat4 view_proj = f.view.proj * f.view.view;
    const glm::vec2 image(f.constants.viewport.x, f.constants.viewport.y);
    glm::vec2 lo(image), hi(0.0f);
    auto consider = [&](glm::vec3 position, glm::vec3 radiance, float size, float core) {
      if (!(std::max(radiance.r, std::max(radiance.g, radiance.b)) > 0.0f)) return;
      glm::vec4 clip = view_proj * glm::vec4(position, 1.0f);
      if (!(clip.w > 0.0f) || clip.z > clip.w) return;  // behind the eye or nearer than the near plane
      glm::vec2 ndc = glm::vec2(clip) / clip.w;
      glm::vec2 reach = size * glm::vec2(std::abs(f.view.proj[0][0]), std::abs(f.view.proj[1][1])) / clip.w;
      if (std::abs(ndc.x) > 1.0f + reach.x || std::abs(ndc.y) > 1.0f + reach.y) return;
      ++seen;
      if (out.size() >= limit) return;
      gpu::GlowSprite s{};
      s.position_size = glm::vec4(position, size);
      s.radiance_radius = glm::vec4(glm::min(radiance, glm::vec3(65504.0f)), core);
      s.taps = glm::ivec4(taps, 0, 0, 0);
      out.push_back(s);
      glm::vec2 centre = (ndc * 0.5f + 0.5f) * image;
      float r = std::max(0.5f * reach.y * image.y, 1.0f) + 1.0f;
      lo = glm::min(lo, centre - r), hi = glm::max(hi, centre + r);
    };
    for (const scene::Glow& gl : scene.glows) consider(gl.position, gl.radiance, gl.size, gl.radius);
    for (const scene::Light& l : scene.lights) {
      if (l.type == scene::LightType::directional || !(l.radius > 0.0f)) continue;
      // An emitting sphere of intensity I (candela) has radiance I / (pi r^2).
      glm::vec3 radiance = l.color * (l.intensity / (3.14159265f * l.radius * l.radius));
      if (l.type == scene::LightType::spot) {  // as brdf.glsl's cone, towards the eye
        glm::vec3 to_eye = f.view.orthographic ? glm::vec3(glm::transpose(f.view.view)[2]) : f.view.eye - l.position;
        float len = glm::length(to_eye);
        float cd = len > 0.0f ? glm::dot(l.direction, to_eye / len) : 1.0f;
        float co = std::cos(l.outer_cone), ci = std::cos(l.inner_cone);
        float t = std::clamp((cd - co) / std::max(ci - co, 1e-4f), 0.0f, 1.0f);
        radiance *= t * t;
      }
      consider(l.position, radiance, kLightGlowScale * l.radius, l.radius);
    }
    if (total) *total = seen;
    if (covered) *covered = pixel_rect(lo, hi, uint32_t(image.x), uint32_t(image.y));
    return out;
  }

  VkDevice device_;
  passes::ComputePass clamp_;
  vk::UniqueSetLayout set_layout_;
  vk::UniquePipelineLayout layout_;
  vk::GraphicsPipeline pipeline_;
};
}  // namespace

std::unique_ptr<Effect> make_glow(const EffectDevice& device) {
  auto e = std::make_unique<GlowEffect>(device);
  e->blackboard({"gbuffer.depth", "hdr"}, {});  // adds into the HDR image in place
  return e;
}

}  // namespace showroom::effects
