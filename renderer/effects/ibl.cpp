// `ibl`: the environment's light (renderer/environment/) at every G-buffer pixel, before lighting:
// diffuse before albedo and specular, before occlusion, on the blackboard as "ambient.diffuse"
// and "ambient.specular"; the lighting occludes them (AO, and specular occlusion from it) and
// adds them. Without this effect the lighting uses the environment's sky and ground means
// (the `hemisphere` rung's light, computed inline). Rungs, shaders/ibl.comp:
//   hemisphere   the sky/ground hemisphere with Lazarov's analytic environment BRDF (the old studio);
//   three-maps   the Porsche showcase's three pre-convolved cubes blended by roughness, no mip chain;
//   prefiltered  the split sum: GGX-prefiltered mips, SH9 irradiance, the DFG table, energy compensation;
//   reference    per-pixel Monte Carlo of the full BRDF against the source image (ibl_samples).
// Where nothing reads ambient.diffuse or ambient.specular apart (no floor reflection),
// prefiltered runs no pass: it leaves the cube on the board as "ambient.cube" and the SH in the
// frame's constants (the probes' boxes are there too), and the lighting does the same split sum
// (ibl.glsl, probes.glsl) at each pixel it lights, so the G-buffer is read once and two HDR
// images are neither written nor read (issue 40). Its time is then the lighting's; ladders and
// budget_ms's calibrations ask for the pass (FrameSettings::effects_apart), so its price is its own.
#include "core/errors.h"
#include "effects/effect.h"
#include "effects/ibl_params.h"
#include "environment/gpu_environment.h"

namespace showroom::effects {

namespace {

struct IblPush {
  int32_t extent[4];  // frame width, height, reference samples
};

constexpr VkDescriptorType kSampled = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
constexpr VkDescriptorType kStorage = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
constexpr VkDescriptorType kBuffer = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
constexpr double kDefaultSamples = declared(params::ibl, "samples").fallback;
constexpr double kMaxSamples = 65536;

class IblEffect : public Effect {
 public:
  explicit IblEffect(const EffectDevice& d)
      : Effect({"ibl",
                "image-based light from the environment (env=): diffuse and specular ambient of every surface",
                Stage::before_lighting,
                {{"hemisphere", "the environment's sky and ground means with an analytic environment BRDF", {{"mode", SR_IBL_HEMISPHERE}}},
                 {"three-maps", "three pre-convolved cubes (roughness 0, 0.45, 0.9) blended by roughness, SH irradiance",
                  {{"mode", SR_IBL_THREE_MAPS}}},
                 {"prefiltered", "split sum: GGX-prefiltered cube mips, SH irradiance, DFG table, energy compensation",
                  {{"mode", SR_IBL_PREFILTERED}}},
                 {"reference", "per-pixel Monte Carlo of the full BRDF against the source image: ibl_samples samples, GGX and cosine, "
                               "balance heuristic",
                  {{"mode", SR_IBL_REFERENCE}, {"samples", kDefaultSamples}}}},
                // draft leaves it off: the lighting's inline hemisphere is the same light as the
                // hemisphere rung at no pass of its own (the ladder: three-maps costs more than
                // prefiltered on lavapipe and is further from the reference).
                {{Quality::balanced, "prefiltered"},
                 {Quality::high, "prefiltered"},
                 {Quality::reference, "reference"}},
                Output::color}),  // the ladder compares its linear luminance
        pass_(d.device, d.layouts, "ibl.comp",
              {kSampled, kSampled, kSampled, kSampled, kSampled, kSampled, kSampled, kSampled, kSampled, kSampled, kSampled, kSampled,
               kBuffer, kStorage, kStorage, kBuffer, kSampled, kSampled, kSampled, kSampled, kSampled},
              sizeof(IblPush)) {}

  bool called_for(const EffectFrame& frame) const override {
    return frame.setup.environment && frame.setup.constants.env.x > 0.0f && !frame.setup.opaque_draws.empty();
  }
  std::string why_not(const EffectFrame& frame) const override {
    if (!frame.setup.environment) return "off: env=none, no environment to light with";
    if (!(frame.setup.constants.env.x > 0.0f)) return "off: env_intensity=0";
    return "off: no opaque surface to light";
  }

  void add(EffectFrame& frame, const Rung& rung) const override {
    FrameGraph& g = frame.graph;
    passes::FrameSetup& f = frame.setup;
    const environment::GpuEnvironment& env = *f.environment;
    double samples = rung.params.count("samples") ? effect_param(frame.settings, declared(params::ibl, "samples")) : 0;
    if (rung.params.count("samples") && (samples < 2 || samples > kMaxSamples))
      throw invalid_input("ibl_samples must be from 2 to " + std::to_string(int(kMaxSamples)));
    // One dispatch on the one render thread: at most 2^32 samples a frame (about a minute here;
    // 1024x768 at 1024 samples took 11 s).
    constexpr double kMaxFrameSamples = 4294967296.0;
    if (rung.params.count("samples") && samples * double(g.width()) * g.height() > kMaxFrameSamples)
      throw too_large("ibl:reference would take " + std::to_string(uint64_t(samples) * g.width() * g.height()) +
                      " samples (ibl_samples x pixels); the limit is 2^32: lower ibl_samples or the size");
    IblPush push{{int32_t(g.width()), int32_t(g.height()), int32_t(samples), 0}};
    uint32_t mode = uint32_t(rung.params.at("mode"));
    constexpr VkImageLayout kRead = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
    if (mode == SR_IBL_PREFILTERED && !frame.settings.effects_apart && effect_param(frame.settings, declared(params::ibl, "fuse")) != 0.0 &&
        !read_elsewhere(frame, "ambient.diffuse", info().name) &&
        !read_elsewhere(frame, "ambient.specular", info().name)) {
      frame.board["ambient.cube"] = g.import_image("environment.specular", env.specular(), kRead);
      for (int i = 0; i < 9; ++i) f.constants.env_sh[i] = glm::vec4(env.lighting().sh[i], 0.0f);
      frame.pass_facts.push_back({"lighting", "fused", "lighting"});
      frame.note = "looked up inside the lighting pass (nothing reads its light apart; ibl_fuse=0 gives it a pass of its own), "
                   "specular cube " + std::to_string(env.specular().width()) + " with " +
                   std::to_string(env.specular().desc().mip_levels) + " mips" +
                   (frame.board.count("probes.boxes") ? ", reflecting the probes' cubes inside their boxes" : "");
      return;
    }
    std::vector<ResourceId> sampled{frame.board.at("gbuffer.depth"),
                                    frame.board.at("gbuffer.albedo"),
                                    frame.board.at("gbuffer.normal"),
                                    frame.board.at("gbuffer.material"),
                                    g.import_image("environment.specular", env.specular(), kRead),
                                    g.import_image("environment.map0", env.map(0), kRead),
                                    g.import_image("environment.map1", env.map(1), kRead),
                                    g.import_image("environment.map2", env.map(2), kRead),
                                    g.import_image("environment.source", env.source(), kRead),
                                    g.import_image("environment.dfg", *f.dfg, kRead),
                                    frame.board.count("gbuffer.coat") ? frame.board.at("gbuffer.coat")
                                                                      : g.import_image("white", *f.white, kRead),
                                    frame.board.count("gbuffer.sheen") ? frame.board.at("gbuffer.sheen")
                                                                       : g.import_image("white", *f.white, kRead)};
    BufferId light = g.import_buffer("environment.light", env.light_buffer(), sizeof(gpu::EnvironmentLight));
    // The probes effect's cubes (SHOWROOM_reflection_probe): a point in a probe's box reflects its
    // cube, box-projected (the split-sum rungs its prefiltered mips, the reference its mip 0, for
    // diffuse too). Without them the stand-ins are never read.
    const bool probes = frame.board.count("probes.boxes") && mode != SR_IBL_HEMISPHERE;
    const BufferId boxes = probes ? g.as_buffer(frame.board.at("probes.boxes")) : light;
    std::vector<ResourceId> cubes;
    uint32_t bound = 0;  // the shader's PROBES: it samples only these
    for (int i = 0; i < SR_MAX_PROBES; ++i) {
      const std::string name = "probes.cube" + std::to_string(i);
      const bool cube = probes && frame.board.count(name);
      bound += cube ? 1 : 0;
      cubes.push_back(cube ? frame.board.at(name) : g.import_image("environment.none", *f.black_cube, kRead));
    }
    const ResourceId emission = frame.board.at("gbuffer.emission");  // w: the dielectric F90
    ResourceId diffuse = g.create_image("ambient.diffuse", passes::kHdrFormat), specular = g.create_image("ambient.specular", passes::kHdrFormat);
    uint32_t gx = (g.width() + 7) / 8, gy = (g.height() + 7) / 8;
    g.add_pass(
        "ibl." + rung.name,
        [&](PassBuilder& b) {
          for (ResourceId r : sampled) b.read(r);
          b.read(light, Use::storage_read);
          if (probes) b.read(boxes, Use::storage_read);
          for (ResourceId c : cubes) b.read(c);
          b.read(emission);
          b.write(diffuse, Use::storage_write);
          b.write(specular, Use::storage_write);
        },
        [=, this, &f](VkCommandBuffer cmd, const PassResources& res) {
          std::vector<passes::Binding> binds;
          for (size_t i = 0; i < sampled.size(); ++i)
            binds.push_back(passes::Binding::sampled(res.view(sampled[i]), i < 4 || i >= 10 ? f.point_sampler : f.linear_sampler));
          binds.push_back(passes::Binding::of(res.buffer(light)));
          binds.push_back(passes::Binding::storage(res.view(diffuse)));
          binds.push_back(passes::Binding::storage(res.view(specular)));
          binds.push_back(passes::Binding::of(res.buffer(boxes)));
          for (ResourceId c : cubes) binds.push_back(passes::Binding::sampled(res.view(c), f.linear_sampler));
          binds.push_back(passes::Binding::sampled(res.view(emission), f.point_sampler));
          pass_.dispatch(cmd, f, binds, &push, gx, gy, 1, {{0, mode}, {1, bound}});
        },
        PassKind::compute);
    frame.board["ambient.diffuse"] = diffuse;
    frame.board["ambient.specular"] = specular;
    frame.note = "environment " + std::to_string(env.width()) + "x" + std::to_string(env.height()) + ", specular cube " +
                 std::to_string(env.specular().width()) + " with " + std::to_string(env.specular().desc().mip_levels) + " mips" +
                 (mode == SR_IBL_REFERENCE ? ", " + std::to_string(int(samples)) + " samples per pixel" : "") +
                 (probes ? ", reflecting the probes' cubes inside their boxes" : "");
  }

 private:
  passes::ComputePass pass_;
};

}  // namespace

std::unique_ptr<Effect> make_ibl(const EffectDevice& device) {
  auto e = std::make_unique<IblEffect>(device);
  e->light_transport().blackboard({"gbuffer.depth", "gbuffer.albedo", "gbuffer.normal", "gbuffer.material", "gbuffer.emission"},
                                  {"ambient.diffuse", "ambient.specular", "ambient.cube"}, {"gbuffer.coat", "gbuffer.sheen", "probes.boxes", "probes.cube*"});
  return e;
}

}  // namespace showroom::effects
