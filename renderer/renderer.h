#pragma once
#include <chrono>
#include <exception>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "frame_graph.h"
#include "gpu_scene.h"
#include "effects/effect.h"
#include "environment/environment.h"
#include "environment/gpu_environment.h"
#include "passes/passes.h"
#include "camera.h"
#include "device_resources.h"
#include "output_decoder.h"
#include "studio.h"
#include "core/errors.h"
#include "core/ladder.h"
#include "core/settings.h"
#include "scene/scene.h"
#include "vk/context.h"
#include "vk/resources.h"
#include "vk/unique.h"

namespace showroom {

struct RenderResult {
  ImageFormat format;  // what encode_image writes: FrameSettings::format
  uint32_t width = 0, height = 0;
  std::vector<uint8_t> rgba8;        // png/jpeg: the tone-mapped colour, sRGB RGBA8
  std::vector<OutputLayer> layers;   // exr: every requested output, in request order
  std::vector<PassTiming> passes;    // the passes that ran, in order, with GPU time
  std::vector<effects::EffectRun> effects;  // what each effect of the registry did this frame
  double wall_ms = 0.0;              // graph build to readback conversion
  double compile_ms = 0.0;           // graph declaration, culling and memory plan (CPU)
  double submit_ms = 0.0;            // record, submit and wait: passes plus readback copies
  double convert_ms = 0.0;           // read-back bytes to output layers (CPU)
  uint64_t transient_bytes = 0;      // the frame's aliased image heap
  uint64_t unaliased_bytes = 0;      // what the same images would take without aliasing
  uint32_t samples = 1;              // renders of the whole frame accumulated (aa); passes' times are summed over them
  float render_scale = 1.0f;         // dynamic resolution: the fraction of width and height rendered, then upscaled
  const OutputLayer* layer(Output o) const {
    for (auto& l : layers)
      if (l.output == o) return &l;
    return nullptr;
  }
};

// The Vulkan renderer: owns the device, pipelines and per-frame resources. Not thread-safe;
// the server gives it one render thread.
// What is under one pixel: the visible opaque surface's ids and its world position, unprojected
// from the depth buffer (David Lenaerts, "Unprojections Explained", Der Schmale).
struct PickHit {
  bool hit = false;
  uint32_t node = 0, material = 0;
  glm::vec3 position{0.0f};
  std::vector<PassTiming> passes;
};


// Progressive refinement: the jittered samples of one view accumulated across calls of
// Renderer::refine (a stream session whose view rests adds one a job). Made and used on the
// render thread; end_refinement frees its sums.
struct Refinement {
  std::string history;   // appended to the names of its sums in the graph pool: unique per owner
  uint32_t samples = 0;  // accumulated so far; 0: the next call starts over
  FrameSettings settings;                 // the view, with the rungs chosen at sample 0 (budget_ms)
  std::vector<OutputLayer> centre;        // the outputs other than colour, read at sample 0 (the pixel centre)
  std::vector<PassTiming> passes;         // summed over the samples so far
  double wall_ms = 0.0;
};

// A frame's host stages traced away from the render thread (LadderRun, RenderSlices): the traces
// Renderer::host_traces answered; trace() on any thread keeps what they throw; stage() on the
// render thread rethrows it, or stages their results for the frame's upload passes.
struct HostStageRun {
  std::vector<effects::HostTrace> traces;
  std::vector<effects::HostStaging> stagings;
  std::exception_ptr error;
  double trace_ms = 0;  // the trace's time
  bool pending() const { return !traces.empty(); }
  void trace();
  void stage();
};

class Renderer {
 public:
  explicit Renderer(const vk::ContextOptions& options);
  ~Renderer();

  const vk::Context& context() const { return dev_->context(); }
  DeviceResources& device() { return *dev_; }
  // NaN and Inf values found in the float images of frames so far; counted only under validation
  // (the debug check copies every float image the graph writes). Tests require 0.
  uint64_t nonfinite_values() const { return nonfinite_values_; }
  size_t inspected_images_last_frame() const { return inspected_last_; }
  std::unique_ptr<GpuScene> upload(const scene::Scene& scene);
  // The same, the GpuScene (and traces it hands the scene to) keeping the scene alive.
  std::unique_ptr<GpuScene> upload(std::shared_ptr<const scene::Scene> scene);
  // host: run, the frame's host stages (CPU references) trace here first; staged, the caller
  // traced them elsewhere (host_traces) and ran their stagings just now, on this thread.
  enum class HostStages { run, staged };
  RenderResult render(const GpuScene& gpu, const FrameSettings& params, HostStages host = HostStages::run);
  // A render of several samples (aa, samples=N) one sample at a time, for a caller that puts
  // other work between them: nullopt when the frame is one render, or traces on the CPU (a host
  // stage's staged image is one per effect, not per request: its samples stay one job). `history`
  // names its sums apart from every other's. Each render_sampled() adds a sample; the last answers
  // the frame and frees the sums; end_refinement(s.acc) frees them when the caller stops early.
  struct Sampled {
    Refinement acc;
    uint32_t count = 0;
    const effects::Effect* sampler = nullptr;
  };
  std::optional<Sampled> begin_sampled(const GpuScene& gpu, const FrameSettings& params, const std::string& history);
  std::optional<RenderResult> render_sampled(const GpuScene& gpu, Sampled& s);
  // The host stages of the frame `params` describes, for a caller that traces them off the
  // render thread (LadderRun, on the render queue's CPU worker): read from the frame's own
  // G-buffer here; empty when its rungs have none or its graph culls them. Refused as render()
  // refuses the frame.
  std::vector<effects::HostTrace> host_traces(const GpuScene& gpu, const FrameSettings& params);
  // The largest sample count (of the rungs' counts, 4..256) that `params` can be refined to, up
  // to `cap`; 1 when it cannot be: its rungs render several samples already, or trace on the CPU
  // (a host stage is per request), or the frame is too large for the pixel-sample limit.
  uint32_t refine_limit(const FrameSettings& params, uint32_t cap) const;
  // Adds sample `acc.samples` of `params`' view to `acc` (sample 0, at the pixel centre, starts
  // over: acc.samples = 0 to restart). When it is the `count`th, answers the frame of all of them,
  // as render() with the rung of `count` samples would (passes summed over them); else nothing.
  std::optional<RenderResult> refine(const GpuScene& gpu, const FrameSettings& params, Refinement& acc, uint32_t count);
  // Frees the sums of `acc` (the next refine starts over), and what effects accumulated across
  // frames under its history name (FrameSettings::accumulate).
  void end_refinement(Refinement& acc);
  // The bytes the frame's chosen rungs keep between frames to accumulate (the path tracer's sums,
  // FrameSettings::accumulate); 0 when none does: a stream refines such a view by frames that
  // resume, not by refine().
  uint64_t accumulated_bytes(const FrameSettings& params) const;
  // The frame graph this request would run, as JSON (passes, culling and why, images, memory),
  // without rendering.
  nlohmann::json explain(const GpuScene& gpu, const FrameSettings& params);
  // The surface under pixel (x, y) of the frame `params` describes (its size, camera, variant).
  PickHit pick(const GpuScene& gpu, const FrameSettings& params, uint32_t x, uint32_t y);
  // The effect registry as JSON: each effect's name, help, stage, rungs with their parameters,
  // and the rung each quality level picks.
  nlohmann::json effects_catalog() const;
  // The registry's effect called `name` (a RenderError, invalid input, if none).
  const effects::EffectInfo& effect_info(const std::string& name) const;
  std::vector<const effects::EffectInfo*> effect_infos() const;  // the registry's, in its order
  // Environments by id (FrameSettings::environment.id): prefiltered once here and kept until
  // removed. "studio" is built in (made on first use; warm_up() makes it now); "none" is no
  // environment. Adding an id that exists replaces it.
  const environment::GpuEnvironment& add_environment(const std::string& id, environment::EnvironmentImage image);
  bool remove_environment(const std::string& id);
  bool has_environment(const std::string& id) const;
  const environment::GpuEnvironment& studio_environment();
  // Makes what the first frame would otherwise make (the studio environment).
  void warm_up() { studio_environment(); }
  // The render thread has nothing queued: what the frames held beyond kIdleKeepBytes (the frame
  // graph's heaps of big frames, the readback of a 4096^2 one) goes back to the system. Frames
  // of the usual sizes keep their memory warm.
  static constexpr uint64_t kIdleKeepBytes = 512ull << 20;
  void idle(uint64_t keep_bytes = kIdleKeepBytes);
  // Every rung of `effect` and its reference on the frame `base` describes: the median, min and
  // max GPU ms of the effect's own passes over `frames` frames, and the error of the effect's
  // output against the reference where the effect applies (renderer/ladder.cpp).
  LadderResult ladder(const GpuScene& gpu, const FrameSettings& base, const std::string& effect, uint32_t frames, LadderTruth truth,
                      const LadderProgress& progress = {});

 private:
  struct Frame;
  // Declares every pass the scene can use; the requested outputs become the roots. Returns
  // the image each requested output is read from.
  std::vector<ResourceId> build_graph(FrameGraph& g, passes::FrameSetup& f, const FrameSettings& params,
                                      std::vector<effects::EffectRun>* report, ResourceId* depth = nullptr) const;
  // `sample`: which of the frame's renders this is (effects' frame_samples); its jitter shifts the
  // projection by that many pixels.
  void prepare_frame(Frame& fr, const GpuScene& gpu, const FrameSettings& params, bool depth_root = false,
                     passes::FrameSetup::Sample sample = {});
  // How many renders of the whole frame the chosen rungs ask for, and the effect that asks
  // (null: one render).
  std::pair<uint32_t, const effects::Effect*> frame_samples(const FrameSettings& params) const;
  // `params` with the rung that renders `count` samples (frame_samples), for refine(); nullopt: none does.
  std::optional<FrameSettings> with_samples(const FrameSettings& params, uint32_t count) const;
  // One render of the frame: sample `s` (prepare_frame), reading back params.outputs.
  RenderResult render_sample(const GpuScene& gpu, const FrameSettings& params, const passes::FrameSetup::Sample& s);
  // Adds sample acc.samples into acc (refine, and render() with several samples): reads the
  // outputs other than colour at sample 0, and everything at the `count`th, which resolves.
  std::optional<RenderResult> add_sample(const GpuScene& gpu, Refinement& acc, uint32_t count, const effects::Effect& sampler);
  // Records the frame's graph and then `copies` (its readback), submits, waits, and answers the
  // GPU time of every pass that ran.
  std::vector<PassTiming> run_frame(Frame& fr, const std::function<void(VkCommandBuffer)>& copies);
  void count_nonfinite_images(const Frame& fr);
  // Host stages (CPU references) of the rungs this frame runs: the G-buffer read back, then the
  // effects compute what their passes will upload.
  std::vector<effects::HostTrace> prepare_host_stages(const GpuScene& gpu, const FrameSettings& params);
  // The host stages staged for the frame about to render (on this thread, in the same slice):
  // their rays' wall time, appended to its passes as CPU stages.
  std::vector<PassTiming> host_timings_;
  bool has_host_stages(const FrameSettings& params) const;  // a chosen rung traces on the CPU
  void run_host_stages(const GpuScene& gpu, const FrameSettings& params);
  // budget_ms: the settings with each effect's rung chosen by measured cost (costs_), measuring
  // a rung no frame has measured yet on a small calibration frame first.
  FrameSettings apply_budget(const GpuScene& gpu, const FrameSettings& params);
  // The GPU ms of an effect's rung at `pixels`: measured at that size for this scene, else scaled
  // by pixel count from the nearest size measured (this scene first, then any).
  std::optional<double> rung_cost(const GpuScene& gpu, const std::string& effect, const std::string& rung, uint64_t pixels) const;
  void record_costs(const GpuScene& gpu, const RenderResult& r);
  // Measured GPU ms of each effect rung: (scene, effect, rung) -> pixels -> ms.
  std::map<std::tuple<uint64_t, std::string, std::string>, std::map<uint64_t, double>> costs_;  // by GpuScene::uid()

  std::unique_ptr<DeviceResources> dev_;  // first: destroyed after everything made on it
  vk::Buffer readback_;  // host-visible, grown as needed, kept between frames
  vk::Buffer inspect_buffer_;  // the non-finite check's copies (validation only)
  uint64_t nonfinite_values_ = 0;
  size_t inspected_last_ = 0;
  vk::UniqueQueryPool queries_;  // sized to the largest frame so far (run_frame)
  uint32_t query_capacity_ = 0;
  std::unique_ptr<passes::GBufferPass> gbuffer_;
  std::unique_ptr<passes::StagePass> stage_;
  std::unique_ptr<passes::LightingPass> lighting_;
  std::unique_ptr<passes::CombinePass> combine_;
  std::unique_ptr<passes::ForwardBlendPass> forward_;
  std::unique_ptr<passes::TonemapPass> tonemap_;
  std::unique_ptr<passes::IdsPass> ids_;
  std::unique_ptr<passes::AovPasses> aovs_;
  std::unique_ptr<passes::ConstantPass> constant_;
  std::vector<std::unique_ptr<effects::Effect>> effects_;  // the registry's, in its order
  std::unique_ptr<environment::EnvironmentBaker> baker_;
  std::map<std::string, std::unique_ptr<environment::GpuEnvironment>> environments_;
  // The environment a frame is lit with (null: none); throws invalid_input for an unknown id.
  const environment::GpuEnvironment* frame_environment(const EnvironmentSettings& s);
};

// An upper bound of the host memory one frame of `params` takes, for the per-request budget: every
// image of the graph unaliased, the readback, the float layers of EXR outputs and the encoder's
// copies. (On lavapipe device memory is host memory.)
uint64_t estimate_frame_bytes(const FrameSettings& params);
// What a path-traced colour adds per pixel: its two half sums (2 x RGBA32F), the half-float texels
// and their staging, and the G-buffer read back first.
constexpr uint64_t kPathTracedBytesPerPixel = 32 + 8 + 8 + 28;
// What a refinement of `params` keeps between its samples (Refinement: the colour's sums in the
// graph pool, 40 bytes a pixel, and the other outputs' sums or centre values).
uint64_t estimate_refinement_bytes(const FrameSettings& params);
// The same for a ladder of an effect measured on `measured` with `rungs` rungs (Renderer::ladder).
uint64_t estimate_ladder_bytes(const FrameSettings& base, Output measured, size_t rungs);

// The effect report as JSON (explain, responses).
nlohmann::json effects_json(const std::vector<effects::EffectRun>& runs);




}  // namespace showroom
