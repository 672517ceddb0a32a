// `sss`: subsurface scattering of the diffuse light, after lighting and before combine, as the
// seed's "Deferred Subsurface Scattering using Compute Shaders" (Helix) has it: the profile id
// and translucency in the G-buffer's normal target (zw), the diffuse light kept apart from the
// specular and before albedo, and a sum of Gaussians (Jimenez) blurred over real distances from
// depth, normalized by hand per Gaussian, rejecting other profiles and the background
// (shaders/sss_blur.comp, include/sss.glsl). Profiles come from SHOWROOM_materials_subsurface
// (scene/gltf/subsurface.cpp); GpuScene holds them as gpu::SubsurfaceProfiles.
// Rungs: `separable`, the article's two passes (horizontal, then vertical) with its 1-sigma
// radius and MAX_RADIUS 32; `separable-half`, the same taking every second pixel;
// `separable-wide`, 3 sigmas up to 64 pixels; `reference`
// (shaders/sss_reference.comp), the same profile as a 2D convolution, each Gaussian on its own
// over 3 of its sigmas, strided past 4 pixels a sigma so that its cost stays bounded.
#include "effects/effect.h"
#include "gpu_scene.h"

namespace showroom::effects {

namespace {
constexpr VkDescriptorType kSampled = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
constexpr uint32_t kLine = 256;  // sss_blur.comp's line of pixels a workgroup blurs

struct SssPush {
  float params[4];  // reach in sigmas, the reference's samples per sigma
};

class SssEffect : public Effect {
 public:
  explicit SssEffect(const EffectDevice& d)
      : Effect({"sss",
                "subsurface scattering: the diffuse light of scattering materials blurred by their profile's sum of "
                "Gaussians over real distances",
                Stage::after_lighting,
                {{"separable-half", "separable's two passes over the same reach taking every second pixel: half the taps",
                  {{"reach", 1}, {"max_radius", 32}, {"step", 2}}},
                 {"separable", "the article's: horizontal then vertical, every Gaussian in the same two passes, out to the "
                               "widest sigma, at most 32 pixels each side",
                  {{"reach", 1}, {"max_radius", 32}}},
                 {"separable-wide", "the same two passes out to 3 widest sigmas, at most 64 pixels each side",
                  {{"reach", 3}, {"max_radius", 64}}},
                 {"reference", "the same profile as a 2D convolution, each Gaussian over 3 of its sigmas, every pixel up to "
                               "4 pixels a sigma and at least 4 samples a sigma past that, no separation and no cap",
                  {{"reach", 3}, {"per_sigma", 4}, {"reference", 1}}}},
                {{Quality::draft, "separable-half"},
                 {Quality::balanced, "separable"},
                 {Quality::high, "separable-wide"},
                 {Quality::reference, "reference"}},
                Output::diffuse}),
        blur_(d.device, d.layouts, "sss_blur.comp",
              {kSampled, kSampled, kSampled, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE}, sizeof(SssPush)),
        reference_(d.device, d.layouts, "sss_reference.comp",
                   {kSampled, kSampled, kSampled, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE},
                   sizeof(SssPush)) {}

  bool called_for(const EffectFrame& frame) const override { return scattering_in_view(frame.setup) > 0; }
  std::string why_not(const EffectFrame&) const override {
    return "off: no scattering material (SHOWROOM_materials_subsurface) in view";
  }

  void add(EffectFrame& frame, const Rung& rung) const override {
    FrameGraph& g = frame.graph;
    const passes::FrameSetup& f = frame.setup;
    ResourceId diffuse = frame.board.at("lighting.diffuse"), depth = frame.board.at("gbuffer.depth"),
               normal = frame.board.at("gbuffer.normal");
    BufferId profiles = g.import_buffer("sss.profiles", f.gpu->subsurface_profiles(), sizeof(gpu::SubsurfaceProfiles));
    ResourceId out = g.create_image("sss.diffuse", passes::kHdrFormat);
    const bool reference = rung.params.count("reference") != 0;
    const uint32_t max_radius = reference ? 0u : uint32_t(rung.params.at("max_radius"));
    // sss_blur.comp's 128 invocations load the apron each side: at most 128 pixels of it.
    if (max_radius > kLine / 2) throw std::logic_error("sss: a rung's max_radius is above the blur's apron of 128");
    const SssPush push{{float(rung.params.at("reach")), reference ? float(rung.params.at("per_sigma")) : 0.0f, 0.0f, 0.0f}};
    const uint32_t w = g.width(), h = g.height();
    auto pass = [&](const std::string& name, ResourceId src, ResourceId dst, const passes::ComputePass& shader, uint32_t gx,
                    uint32_t gy, vk::SpecConstants spec) {
      g.add_pass(
          name,
          [&](PassBuilder& b) {
            b.read(src);
            b.read(depth);
            b.read(normal);
            b.read(profiles, Use::storage_read);
            b.write(dst, Use::storage_write);
          },
          [&shader, &f, src, dst, depth, normal, profiles, push, gx, gy, spec](VkCommandBuffer cmd, const PassResources& res) {
            auto sampled = [&](ResourceId id) { return passes::Binding::sampled(res.view(id), f.point_sampler); };
            shader.dispatch(cmd, f,
                            {sampled(src), sampled(depth), sampled(normal), passes::Binding::of(res.buffer(profiles)),
                             passes::Binding::storage(res.view(dst))},
                            &push, gx, gy, 1, spec);
          },
          PassKind::compute);
    };
    if (reference) {
      pass("sss.reference", diffuse, out, reference_, (w + 7) / 8, (h + 7) / 8, {});
    } else {
      ResourceId across = g.create_image("sss.horizontal", passes::kHdrFormat);
      const uint32_t step = rung.params.count("step") ? uint32_t(rung.params.at("step")) : 1u;
      pass("sss.horizontal", diffuse, across, blur_, (w + kLine - 1) / kLine, h, {{0, 0}, {1, max_radius}, {2, step}});
      pass("sss.vertical", across, out, blur_, (h + kLine - 1) / kLine, w, {{0, 1}, {1, max_radius}, {2, step}});
    }
    frame.board["lighting.diffuse"] = out;
    frame.note = std::to_string(f.gpu->scene().subsurface_profiles.size()) + " profiles in the scene, " +
                 std::to_string(scattering_in_view(f)) + " scattering draws in view, reach " + std::to_string(int(push.params[0])) +
                 (reference ? " sigmas of each Gaussian, at least " + std::to_string(int(push.params[1])) + " samples a sigma"
                            : " widest sigmas, at most " + std::to_string(max_radius) + " pixels each side" +
                                  (rung.params.count("step") ? ", one pixel in " + std::to_string(int(rung.params.at("step"))) : ""));
  }

 private:
  // How many opaque draws of a material whose profile blurs may show.
  static size_t scattering_in_view(const passes::FrameSetup& f) {
    return opaque_draws_in_view(f, [&](uint32_t m) { return f.gpu->scatters(m); });
  }

  passes::ComputePass blur_, reference_;
};
}  // namespace

std::unique_ptr<Effect> make_sss(const EffectDevice& device) {
  auto e = std::make_unique<SssEffect>(device);
  e->light_transport().blackboard({"gbuffer.depth", "gbuffer.normal", "lighting.diffuse"}, {"lighting.diffuse"});
  return e;
}

}  // namespace showroom::effects
