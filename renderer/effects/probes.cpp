// `probes`: local reflection probes, the Porsche showcase's box-projected environment
// reflections (seed; Lagarde and Zanuttini 2012, "Local Image-based Lighting With
// Parallax-corrected Cubemaps"). Each SHOWROOM_reflection_probe box gets a cube of the scene
// captured from its centre: the environment behind (probes_sky.comp), the opaque draws over it,
// forward-lit (forward.frag's capture variant), mips, and the environment's GGX prefilter
// (env_prefilter.comp). The ibl effect then reflects, at every point inside a box, that cube
// along the reflection ray intersected with the box (shaders/ibl.comp's box_projected); points in
// no box keep the environment. Only specular: the diffuse stays the environment's SH.
//   static     captured once per scene state (scene, variant, material overrides, environment,
//              its rotation and intensity, lights) and kept: a later frame of it captures nothing
//   scene      the same, and a scene without boxes gets one of its own (issue 38: a metal reflects
//              the floor and its neighbours, not the environment's lower half): captured from the
//              bounds' centre, its floor the stage's plane (or the scene's own floor), its other
//              faces a thousand radii away, so that the parallax is the floor's and the
//              environment stays at infinity
//   reference  captured again every frame, at twice the size, prefiltered with 16x the samples,
//              with the scene's own probe as `scene`
// The capture sees only what the forward passes light: no shadows, no BLEND draws, and only the
// lights the frame kept for the camera's view (a ranged light outside it is missing, and a camera
// move that changes them captures again). The stage is in it, unshadowed (probes_sky.comp).
#include <algorithm>
#include <bit>
#include <cstring>
#include <list>

#include "effects/effect.h"
#include "effects/scene_state.h"
#include "studio.h"
#include "environment/gpu_environment.h"
#include "vk/spirv_reflect.h"

namespace showroom::effects {

namespace {
static_assert(scene::kMaxReflectionProbes == SR_MAX_PROBES);
constexpr VkFormat kCubeFormat = environment::kEnvironmentFormat;  // env_cube_mips.comp's and env_prefilter.comp's storage format
constexpr uint32_t kMips = 6;          // roughness 0, 0.2, .. 1, as the environment's specular cube
constexpr size_t kCachedStates = 4;    // scene states kept (each up to SR_MAX_PROBES cubes)
constexpr VkDescriptorType kSampled = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
constexpr VkDescriptorType kStorage = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;

struct SkyPush {         // probes_sky.comp's
  int32_t size[4];       // face size, 1 where an environment is bound, 1 where the stage is in it
  glm::vec4 eye;         // where the probe is captured from
};
struct PrefilterPush {  // env_prefilter.comp's
  float params[4];      // roughness, source face size, source mips, output face size
  int32_t count[4];     // samples
};

// The axes of environment.glsl's cube_direction: face texel (s, t) in [-1, 1] looks along f + s r + t d.
struct FaceAxes {
  glm::vec3 f, r, d;
};
constexpr FaceAxes kFaces[6] = {{{1, 0, 0}, {0, 0, -1}, {0, -1, 0}}, {{-1, 0, 0}, {0, 0, 1}, {0, -1, 0}},
                                {{0, 1, 0}, {1, 0, 0}, {0, 0, 1}},   {{0, -1, 0}, {1, 0, 0}, {0, 0, -1}},
                                {{0, 0, 1}, {1, 0, 0}, {0, -1, 0}},  {{0, 0, -1}, {-1, 0, 0}, {0, -1, 0}}};

// Face `face` of a cube at `c`: view x = r.q, y = -d.q, z = -f.q (q = p - c), so that the reversed
// perspective's x_ndc = r.q / f.q and y_ndc = d.q / f.q are the face's s and t. The axes are
// left-handed: the view is a reflection, hence the capture pipeline's clockwise front faces.
View face_view(glm::vec3 c, int face, float znear) {
  const FaceAxes& a = kFaces[face];
  glm::mat4 m(1.0f);
  const glm::vec3 rows[3] = {a.r, -a.d, -a.f};
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) m[col][row] = rows[row][col];
    m[3][row] = -glm::dot(rows[row], c);
  }
  View v;
  v.view = m;
  v.proj = reversed_perspective(glm::radians(90.0f), 1.0f, znear, 0.0f);
  v.eye = c;
  v.znear = znear;
  return v;
}

class ProbesEffect : public Effect {
 public:
  explicit ProbesEffect(const EffectDevice& d)
      : Effect({"probes",
                "local reflection probes (SHOWROOM_reflection_probe): the scene captured into a cube at each box's centre, "
                "reflected box-projected by the ibl effect inside the box",
                Stage::before_lighting,
                {{"static", "the scene's boxes, captured once per scene state and kept: 128 texels a face, 64 prefilter samples",
                  {{"size", 128}, {"samples", 64}, {"cached", 1}, {"scene", 0}}},
                 {"scene", "as static, and a scene without boxes gets one probe of its own: captured from its centre, "
                           "box-projected onto the floor, the environment kept at infinity",
                  {{"size", 128}, {"samples", 64}, {"cached", 1}, {"scene", 1}}},
                 {"reference", "captured again every frame, the scene's own probe as scene's: 256 texels a face, 1024 prefilter samples",
                  {{"size", 256}, {"samples", 1024}, {"cached", 0}, {"scene", 1}}}},
                {{Quality::balanced, "scene"}, {Quality::high, "scene"}, {Quality::reference, "reference"}},
                Output::color}),
        ctx_(d.context),
        env_layout_(d.device, passes::ForwardEnvironment::create_layout(d.device)),
        layout_(d.device, vk::create_pipeline_layout(d.device, {d.layouts.frame, d.layouts.material, env_layout_}, 8)),
        capture_(d.device, d.layouts,
                 {.fragment_shader = "forward.frag",
                  .layout = layout_,
                  .color_formats = {kCubeFormat},
                  .depth_write = true,
                  .fragment_spec = {{SR_MIRROR_CONSTANT_ID, SR_MIRROR_PROBE}},
                  .front_face = VK_FRONT_FACE_CLOCKWISE}),
        sky_(d.device, d.layouts, "probes_sky.comp", {kSampled, kStorage}, sizeof(SkyPush)),
        mips_(d.device, d.layouts, "env_cube_mips.comp", {kSampled, kStorage}),
        prefilter_(d.device, d.layouts, "env_prefilter.comp", {kSampled, kStorage}, sizeof(PrefilterPush)) {
    vk::check_bindings("forward.frag", 2, {kSampled, kSampled, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER});
  }

  bool called_for(const EffectFrame& frame) const override { return !frame.setup.gpu->scene().probes.empty() && lit(frame); }
  bool called_for_at(const EffectFrame& frame, const Rung& rung) const override {
    return reflected(frame) && (scene_probe(rung) ? lit(frame) : called_for(frame));
  }
  std::string why_not_at(const EffectFrame& frame, const Rung& rung) const override {
    const passes::FrameSetup& f = frame.setup;
    if (!reflected(frame)) return "off: the request turned the ibl effect off or to its hemisphere, which reflects no probe";
    if (!scene_probe(rung) && f.gpu->scene().probes.empty()) return "off: the scene has no SHOWROOM_reflection_probe";
    if (!f.environment || !(f.constants.env.x > 0.0f)) return "off: no environment light for probes to stand in for (env=none or env_intensity=0)";
    return "off: no opaque surface to reflect them";
  }

  void add(EffectFrame& frame, const Rung& rung) const override {
    FrameGraph& g = frame.graph;
    passes::FrameSetup& f = frame.setup;
    const std::vector<Box> probes = boxes(frame, rung);
    const uint32_t size = uint32_t(rung.params.at("size")), samples = uint32_t(rung.params.at("samples"));
    const bool cached = rung.params.at("cached") != 0.0;
    for (State& s : states_) std::fill(s.pending.begin(), s.pending.end(), 0);  // an earlier frame that never finished
    State& state = lookup(key(frame, rung), size, probes.size());

    gpu::ReflectionProbes block{};
    block.count = glm::ivec4(int(probes.size()), 0, 0, 0);
    for (size_t i = 0; i < probes.size(); ++i) {
      block.box_min[i] = glm::vec4(probes[i].min, 0.0f);
      block.box_max[i] = glm::vec4(probes[i].max, 0.0f);
      block.centre[i] = glm::vec4(probes[i].eye, float(kMips));
    }
    std::memcpy(state.boxes.mapped(), &block, sizeof(block));
    f.constants.probes = block;  // for a lighting that reflects them itself (the ibl's fused lookup)
    frame.board["probes.boxes"] = g.import_buffer("probes.boxes", state.boxes.handle(), sizeof(block));

    // What every capture reads, imported once for all of them.
    const Inputs inputs{g.import_image("environment.source", f.environment->source(), VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL),
                        passes::ForwardEnvironment::import(g, f)};
    uint32_t captured = 0;
    for (size_t i = 0; i < probes.size(); ++i) {
      ResourceId cube = g.import_image("probes.cube" + std::to_string(i), state.cubes[i], VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
      if (!cached || !state.captured[i]) {
        capture(frame, inputs, uint32_t(i), probes[i], cube, size, samples, &state.pending[i]);
        ++captured;
      }
      frame.board["probes.cube" + std::to_string(i)] = cube;
    }
    frame.note = (f.gpu->scene().probes.empty() ? std::string("the scene's own probe") : std::to_string(probes.size()) + " probe" + (probes.size() == 1 ? "" : "s")) + ", " + std::to_string(size) +
                 " texels a face, " + std::to_string(kMips) + " mips; " +
                 (captured ? std::to_string(captured) + " to capture this frame (unless nothing reads them)"
                           : std::string("kept from an earlier frame, none captured"));
  }

  // A capture counts once the frame that recorded it has run: a frame that failed leaves none.
  void frame_done(bool ran) const override {
    for (State& s : states_)
      for (size_t i = 0; i < s.pending.size(); ++i) {
        if (ran && s.pending[i]) s.captured[i] = 1;
        s.pending[i] = 0;
      }
  }

 private:
  // A probe as captured: its box, where it is captured from, and whether the stage is in it.
  struct Box {
    glm::vec3 min, max, eye;
    bool stage = false;
  };
  static bool scene_probe(const Rung& rung) { return rung.params.at("scene") != 0.0; }
  // Whether the ibl effect may reflect the probes: not where the request turned it off or to
  // `hemisphere` (elsewhere a capture nobody reads is culled by the graph, and still reported).
  static bool reflected(const EffectFrame& frame) {
    auto it = frame.settings.effects.find("ibl");
    return it == frame.settings.effects.end() || (it->second.enabled && it->second.rung != "hemisphere");
  }
  static bool lit(const EffectFrame& frame) {
    const passes::FrameSetup& f = frame.setup;
    return f.environment && f.constants.env.x > 0.0f && !f.opaque_draws.empty();
  }
  // The scene's boxes, or at a scene rung for a scene without any, its own: a box whose floor is
  // the stage's plane (the scene's lowest y where it brings its own floor, none where it floats),
  // whose other faces are far enough for the environment's parallax to vanish (1e-3 of a radian
  // at the bounds' rim), captured from the bounds' centre. Inside an object, the capture's culled
  // back faces let it see out.
  static std::vector<Box> boxes(const EffectFrame& frame, const Rung& rung) {
    const passes::FrameSetup& f = frame.setup;
    const scene::Scene& sc = f.gpu->scene();
    std::vector<Box> out;
    for (const scene::ReflectionProbe& p : sc.probes) out.push_back({p.min, p.max, p.centre(), false});
    if (!out.empty() || !scene_probe(rung)) return out;
    const glm::vec3 c = sc.bounds.center();
    const float far = 1e3f * std::max({sc.bounds.radius(), f.stage.radius, 1e-6f});
    Box b{c - glm::vec3(far), c + glm::vec3(far), c, false};
    if (f.stage.kind == StageKind::floor || f.stage.kind == StageKind::reflective_floor) {
      b.min.y = f.stage.centre.y;
      b.stage = true;
    } else if (has_own_floor(sc)) {
      b.min.y = sc.bounds.min.y;
    }
    out.push_back(b);
    return out;
  }

  // The cubes of one scene state, on the device.
  struct State {
    std::string key;
    std::vector<vk::Image> cubes;
    std::vector<uint8_t> captured;  // the cube holds the capture
    std::vector<uint8_t> pending;   // its capture was recorded (a culled one is not), not yet run
    vk::Buffer boxes;
  };

  // What a capture depends on: a change to any of it captures again.
  static std::string key(const EffectFrame& frame, const Rung& rung) {
    std::string k = rung.name + scene_state_key(frame);
    append_key(k, frame.setup.constants.shading.x);  // the specular effect's lobe
    return k;
  }

  // The state for `key`, made (uncaptured) when new; the least recently used goes past kCachedStates.
  // The render thread is the only caller, and it waits on each frame before the next.
  State& lookup(const std::string& key, uint32_t size, size_t count) const {
    for (auto it = states_.begin(); it != states_.end(); ++it)
      if (it->key == key) {
        states_.splice(states_.begin(), states_, it);
        return states_.front();
      }
    State s;
    s.key = key;
    for (size_t i = 0; i < count; ++i) s.cubes.emplace_back(ctx_, environment::cube_desc(size, kMips));
    s.captured.assign(count, 0);
    s.pending.assign(count, 0);
    s.boxes = vk::Buffer(ctx_, sizeof(gpu::ReflectionProbes), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true);
    states_.push_front(std::move(s));
    while (states_.size() > kCachedStates) states_.pop_back();
    return states_.front();
  }

  // What every capture of a frame reads.
  struct Inputs {
    ResourceId source;                // the environment's image, behind the scene
    passes::ForwardEnvironment env;  // the forward shading's environment
  };
  // Probe i's cube into `cube`: the environment, the opaque draws from its centre face by face,
  // mips, and the GGX prefilter into the cube's mips.
  void capture(EffectFrame& frame, const Inputs& inputs, uint32_t i, const Box& probe, ResourceId cube, uint32_t size, uint32_t samples,
               uint8_t* done) const {
    FrameGraph& g = frame.graph;
    passes::FrameSetup& f = frame.setup;
    const std::string n = std::to_string(i);
    const uint32_t mips = uint32_t(std::bit_width(size));
    ResourceId raw = g.create_image("probes.capture" + n, ImageInfo{kCubeFormat, SizeClass::absolute, 1.0f, size, size, mips, 6, true});
    ResourceId depth = g.create_image("probes.depth" + n, ImageInfo{passes::kDepthFormat, SizeClass::absolute, 1.0f, size, size, 1, 6});
    const ResourceId source = inputs.source;
    const uint32_t groups = (size + 7) / 8;
    g.add_pass(
        "probes.sky" + n,
        [&](PassBuilder& b) {
          b.read(source);
          b.write(raw, Use::storage_write, {0, 1, 0, 6});
        },
        [this, &f, source, raw, size, groups, probe](VkCommandBuffer cmd, const PassResources& res) {
          SkyPush push{{int32_t(size), 1, probe.stage ? 1 : 0, 0}, {probe.eye, 0.0f}};
          sky_.dispatch(cmd, f,
                        {passes::Binding::sampled(res.view(source), f.linear_sampler),
                         passes::Binding::storage(res.view(raw, {0, 1, 0, 6}, VK_IMAGE_VIEW_TYPE_2D_ARRAY))},
                        &push, groups, groups, 6);
        },
        PassKind::compute);

    // Each face from the capture point, near plane 1e-4 of the box (of the bounds' diameter for
    // the scene's own, whose box is far larger): what is nearer is not seen.
    const glm::vec3 extent = probe.max - probe.min;
    const float znear = std::min(std::max({extent.x, extent.y, extent.z}), 2.0f * f.gpu->scene().bounds.radius()) * 1e-4f;
    const passes::ForwardEnvironment env = inputs.env;
    static const char* kFaceNames[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
    for (int face = 0; face < 6; ++face) {
      gpu::FrameUniforms u = f.constants;
      gpu::FrameUniforms m = frame_uniforms(face_view(probe.eye, face, znear), size, size);
      u.view = m.view, u.proj = m.proj, u.view_proj = m.view_proj;
      std::copy(std::begin(m.ray_origin), std::end(m.ray_origin), std::begin(u.ray_origin));
      std::copy(std::begin(m.ray_dir), std::end(m.ray_dir), std::begin(u.ray_dir));
      u.depth_params = m.depth_params, u.camera_pos = m.camera_pos, u.viewport = m.viewport;
      u.inputs.x |= SR_INPUT_AMBIENT_MAPS;  // forward_env.glsl: the environment's split sum (called_for: there is one)
      VkDescriptorSet view = f.views->view_set(u);
      const uint32_t layer = uint32_t(face);
      g.add_pass(
          "probes.capture" + n + "." + kFaceNames[face],
          [&](PassBuilder& b) {
            env.read(b);
            b.write_color(raw, false, {}, {0, 1, layer, 1});
            b.write_depth(depth, true, 0.0f, {0, 1, layer, 1});
          },
          [this, &f, view, env](VkCommandBuffer cmd, const PassResources& res) {
            env.bind(cmd, layout_, env_layout_, f, res);
            capture_.record(cmd, f, f.opaque_draws, view);
          });
    }
    for (uint32_t mip = 1; mip < mips; ++mip) {
      const uint32_t texels = std::max(1u, size >> mip), mg = (texels + 7) / 8;
      g.add_pass(
          "probes.mips" + n + "." + std::to_string(mip),
          [&](PassBuilder& b) {
            b.read(raw, Use::sampled, {mip - 1, 1, 0, 6});
            b.write(raw, Use::storage_write, {mip, 1, 0, 6});
          },
          [this, &f, raw, mip, mg](VkCommandBuffer cmd, const PassResources& res) {
            mips_.dispatch(cmd, f,
                           {passes::Binding::sampled(res.view(raw, {mip - 1, 1, 0, 6}, VK_IMAGE_VIEW_TYPE_2D_ARRAY), f.point_sampler),
                            passes::Binding::storage(res.view(raw, {mip, 1, 0, 6}, VK_IMAGE_VIEW_TYPE_2D_ARRAY))},
                           nullptr, mg, mg, 6);
          },
          PassKind::compute);
    }
    g.add_pass(
        "probes.prefilter" + n,
        [&](PassBuilder& b) {
          b.read(raw);
          b.write(cube, Use::storage_write);
        },
        [this, &f, raw, cube, size, mips, samples, done](VkCommandBuffer cmd, const PassResources& res) {
          for (uint32_t m = 0; m < kMips; ++m) {
            const uint32_t texels = std::max(1u, size >> m), pg = (texels + 7) / 8;
            const float roughness = float(m) / float(kMips - 1);
            PrefilterPush push{{roughness, float(size), float(mips), float(texels)}, {m == 0 ? 1 : int32_t(samples), 0, 0, 0}};
            prefilter_.dispatch(cmd, f,
                                {passes::Binding::sampled(res.view(raw), f.linear_sampler),
                                 passes::Binding::storage(res.view(cube, {m, 1, 0, 6}, VK_IMAGE_VIEW_TYPE_2D_ARRAY))},
                                &push, pg, pg, 6);
          }
          *done = 1;
        },
        PassKind::compute);
  }

  const vk::Context& ctx_;
  vk::UniqueSetLayout env_layout_;
  vk::UniquePipelineLayout layout_;
  passes::ScenePass capture_;
  passes::ComputePass sky_, mips_, prefilter_;
  mutable std::list<State> states_;
};
}  // namespace

std::unique_ptr<Effect> make_probes(const EffectDevice& device) {
  auto e = std::make_unique<ProbesEffect>(device);
  e->light_transport().blackboard({}, {"probes.boxes", "probes.cube*"});
  return e;
}

}  // namespace showroom::effects
