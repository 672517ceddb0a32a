#pragma once
// An effect of the render path: one file that says its name, its rungs (quality levels) with
// their parameters, when the scene calls for it, and the passes it adds; plus one line in
// registry.cpp. The render path asks the registry at each stage of the frame; nothing else
// names an effect.
#include <array>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/effect_param.h"
#include "core/settings.h"
#include "frame_graph.h"
#include "passes/passes.h"

namespace showroom::effects {

// Where in the frame an effect's passes go. before_lighting: inputs the lighting reads (AO,
// shadow maps); after_lighting: work on the light (SSS on diffuse); post: HDR to HDR (bloom);
// display: on the tone-mapped image ("display" on the blackboard; FXAA), which only display
// outputs (PNG, JPEG) read.
enum class Stage { before_lighting, after_lighting, post, display };

struct Rung {
  std::string name;
  std::string description;
  std::map<std::string, double> params;
  std::optional<Stage> stage = std::nullopt;  // where this rung's passes go, if not the effect's
};

struct EffectInfo {
  std::string name;
  std::string help;
  Stage stage;
  // From the lowest quality to the highest (the baseline first, the reference last): budget_ms
  // picks the last that fits.
  std::vector<Rung> rungs;
  // The rung each quality level picks (FrameSettings::quality); a level not listed leaves the
  // effect off unless the request names a rung.
  std::map<Quality, std::string> presets;
  // The output that shows the effect alone (the ladder measures rungs on it); none: the colour.
  std::optional<Output> output;
  // The rung the ladder measures the others against: ground truth computed another way, or for
  // an effect that swaps a model (specular), the model it approximates.
  std::string reference = "reference";
  // Passes of the frame the effect changes without owning them: their time counts as its cost
  // (the ladder's and budget_ms's) beside its own passes'. The specular effect changes the
  // lighting's BRDF, so its cost is the lighting pass's.
  std::vector<std::string> measured_passes;  // "*": every pass of the frame (aa renders it again)
  // The ladder measures the tone-mapped display image (decoded to linear) rather than linear HDR:
  // for anti-aliasing, what the eye sees, and where a display-stage rung acts.
  bool display_output = false;
  // It approximates light transport (occlusion, shadows, reflections, scattering): its ladder is
  // measured against the path-traced truth by default (core/ladder.h's LadderTruth), and a frame
  // measured that way keeps it while effects that are not (bloom, glow, aa) are off.
  bool light_transport = false;
  // Its blackboard keys (Effect::blackboard): what it reads, which the render path or an effect
  // that runs before it must write (create_effects checks the order); what it reads only where
  // present (the clear coat's image); what it writes or replaces (add_stage checks each frame).
  // A key ending in '*' stands for every key with that prefix ("probes.cube*").
  std::vector<std::string> reads, optional_reads, writes;
  const Rung* rung(const std::string& name) const;
  std::string rung_names() const;  // "ssao, hbao-4, hbao-8" for error details
};

// The frame's named images, after Filament's blackboard: "gbuffer.depth", "gbuffer.normal",
// "lighting.diffuse", "hdr", ... An effect reads what it needs and may replace an entry with its
// own image (a post effect replaces "hdr"); passes declared later read the replacement.
using Blackboard = std::map<std::string, ResourceId>;

class Effect;

// What an effect sees when it adds its passes.
struct EffectFrame {
  FrameGraph& graph;
  passes::FrameSetup& setup;
  const FrameSettings& settings;
  Blackboard& board;
  std::string note;  // what add() wants explain=1 to say about this frame (a map's texel size)
  // What add() measured of this frame, name and value (the path tracer's samples and noise): the
  // response's Server-Timing metrics "<effect>.<name>;desc=value" and the stream frame's "facts".
  std::vector<std::pair<std::string, std::string>> facts;
  // Facts that hold only where a pass of the frame runs, which the graph may cull (the ibl's
  // lookup inside "lighting" for a frame of AOVs only): pass, name, value.
  std::vector<std::array<std::string, 3>> pass_facts;
  // The registry, for read_elsewhere (set by the render path).
  const std::vector<std::unique_ptr<Effect>>* effects = nullptr;
};

// What an effect may create its device objects with.
struct EffectDevice {
  VkDevice device;
  const passes::SharedLayouts& layouts;
  const vk::Context& context;  // for buffers of their own (a host stage's upload)
};

// A rung computed on the CPU (a reference) starts from the frame's own G-buffer, read back:
// world positions and normals per pixel, depth 0 where nothing was drawn.
struct HostFrame {
  const GpuScene& gpu;
  const FrameSettings& settings;
  uint32_t width, height;
  const std::vector<float>& position;  // 3 per pixel
  const std::vector<float>& normal;    // 3 per pixel
  const std::vector<float>& depth;     // 1 per pixel, linear; 0: background
  const environment::GpuEnvironment* environment = nullptr;  // the frame's (env=none: null)
};

// A host stage's rays, traced on any thread: what it reads it holds (shared, immutable scene data,
// copies of the G-buffer's samples), never the GpuScene, which the render thread may drop meanwhile.
// Its answer stages the result for the frame's upload pass, on the render thread.
using HostStaging = std::function<void()>;
using HostTrace = std::function<HostStaging()>;

class Effect {
 public:
  explicit Effect(EffectInfo info) : info_(std::move(info)) {}
  // EffectInfo::light_transport, said in the effect's constructor.
  Effect& light_transport() {
    info_.light_transport = true;
    return *this;
  }
  // EffectInfo's blackboard keys, said where the effect is made (registry.cpp's make_<name>).
  Effect& blackboard(std::vector<std::string> reads, std::vector<std::string> writes, std::vector<std::string> optional_reads = {}) {
    info_.reads = std::move(reads), info_.writes = std::move(writes), info_.optional_reads = std::move(optional_reads);
    return *this;
  }
  virtual ~Effect() = default;
  const EffectInfo& info() const { return info_; }
  // Whether this frame calls for the effect: its scene content and settings (a requested
  // effect the scene does not call for costs nothing).
  virtual bool called_for(const EffectFrame& frame) const = 0;
  // Why not, for explain=1, when called_for() says no.
  virtual std::string why_not(const EffectFrame&) const { return "off: nothing in this frame calls for it"; }
  // The same at the rung the frame chose, for an effect whose rungs call for different things
  // (the probes' `scene` rung needs no SHOWROOM_reflection_probe); the registry asks these.
  virtual bool called_for_at(const EffectFrame& frame, const Rung&) const { return called_for(frame); }
  virtual std::string why_not_at(const EffectFrame& frame, const Rung&) const { return why_not(frame); }
  // Declares the effect's passes at `rung`.
  virtual void add(EffectFrame& frame, const Rung& rung) const = 0;
  // Rungs with a host stage: before the frame, the render path reads its G-buffer back and calls
  // host(); the passes add() declares then upload what it computed. `host_pass` names the pass
  // that does, so the host stage runs only when the graph keeps that pass.
  // host() runs on the render thread and answers the stage's two other parts (HostTrace), so that
  // a caller may trace on a CPU worker while the render thread takes other jobs.
  virtual bool has_host_stage(const Rung&) const { return false; }
  virtual std::string host_pass(const Rung&) const { return ""; }
  virtual HostTrace host(const HostFrame&, const Rung&) const { return {}; }
  // How many renders of the whole frame the rung asks for (aa's jittered samples). The render
  // path renders them all, each with its own FrameSetup::sample: the outputs other than colour
  // are read from the first, the colour from the last, which resolves them.
  virtual uint32_t frame_samples(const Rung&, const FrameSettings&) const { return 1; }
  // Sample i's offset in pixels (i = 0, the first, at the pixel centre).
  virtual glm::vec2 sample_jitter(uint32_t) const { return glm::vec2(0.0f); }
  // A rung that accumulates across frames (FrameSettings::accumulate: the path tracer's samples):
  // the bytes a pixel it keeps between frames costs; 0, it keeps nothing. drop_accumulated frees
  // what it keeps under a name (on the render thread).
  virtual uint64_t accumulated_bytes_per_pixel(const Rung&) const { return 0; }
  virtual void drop_accumulated(const std::string& /*name*/) const {}
  // After a render's command buffer was submitted (Renderer::run_frame): `ran`, it ran to
  // completion and what its passes wrote is there now; else recording or submitting failed (the
  // probes effect keeps a capture only when it ran).
  virtual void frame_done(bool /*ran*/) const {}

 private:
  EffectInfo info_;
};

// Every effect of the registry, made for this device (registry.cpp); their blackboard order is
// checked (check_blackboard).
std::vector<std::unique_ptr<Effect>> create_effects(const EffectDevice& device);

// Throws std::logic_error naming the effect and the key when an effect, in the frame's order
// (by stage, then registry order), reads a key that neither the render path nor an effect before
// it writes. The render path writes the G-buffer's keys before the effects, lighting.diffuse and
// lighting.specular before Stage::after_lighting, hdr before Stage::post, display before
// Stage::display.
void check_blackboard(const std::vector<const EffectInfo*>& effects);

// What the render path did with an effect in one frame.
struct EffectRun {
  std::string name;
  bool added = false;  // its passes were declared (the graph may still cull them)
  std::string rung;
  std::string why;
  std::vector<std::pair<std::string, std::string>> facts;  // EffectFrame::facts
  std::vector<std::array<std::string, 3>> pass_facts;       // EffectFrame::pass_facts, until the graph is compiled
};

// The registry's effect called `name`; a RenderError (invalid input) listing the effects if none.
const Effect& find_effect(const std::vector<std::unique_ptr<Effect>>& effects, const std::string& name);

// The whole pixels of a w x h image that the box [lo, hi] (pixels) touches, clamped to the image
// (0 wide or high where it misses it): where an effect's pass need render (render_area, a dispatch).
VkRect2D pixel_rect(glm::vec2 lo, glm::vec2 hi, uint32_t w, uint32_t h);

// Whether a world box may show through `view_proj`: not all of its corners beyond one clip plane
// (or behind the eye).
bool box_in_view(glm::vec3 lo, glm::vec3 hi, const glm::mat4& view_proj);

// How many of the frame's opaque draws may show and have a material that `wanted` picks: what
// calls an effect for (sss: a scattering material in view).
size_t opaque_draws_in_view(const passes::FrameSetup& f, const std::function<bool(uint32_t material)>& wanted);

// A parameter the request gave an effect (ao_radius: "ao", "radius"), or `fallback`.
double effect_param(const FrameSettings& settings, const std::string& effect, const std::string& name, double fallback);
// The same for a declared parameter (core/effect_param.h): the request's value, else the
// declaration's fallback, else (a computed default: kComputed) `computed`.
double effect_param(const FrameSettings& settings, const EffectParam& param, double computed = kComputed);

// The GPU ms of an effect's own passes (named "<effect>.<pass>") and its measured_passes among
// `passes`; `ran`: any of them ran. `with_cpu`: its CPU stages' wall ms too.
double effect_gpu_ms(const std::vector<PassTiming>& passes, const EffectInfo& effect, bool* ran = nullptr, bool with_cpu = false);

// Refuses (RenderError, invalid input) settings that name an effect the registry lacks or a rung
// the effect lacks; the detail lists the valid ones.
void validate(const std::vector<std::unique_ptr<Effect>>& effects, const FrameSettings& settings);

// The rung the settings pick for an effect (the request's, else the quality preset's), or null
// with the reason it is off.
const Rung* chosen_rung(const EffectInfo& info, const FrameSettings& settings, std::string* why);

// Whether add_stage(stage) would add any effect to this frame (the frame's settings and content
// as they are now).
bool stage_called_for(const std::vector<std::unique_ptr<Effect>>& effects, Stage stage, const EffectFrame& frame);

// Whether an effect this frame calls for, other than `asker`, reads `key` from the blackboard
// (EffectInfo::reads or optional_reads): what an effect asks before it leaves a key unwritten
// because the lighting does its work inline (the ibl's lookup).
bool read_elsewhere(const EffectFrame& frame, const std::string& key, const std::string& asker);

// Adds the effects of `stage` that the settings enable and the frame calls for, in registry
// order, and says for each what happened.
void add_stage(const std::vector<std::unique_ptr<Effect>>& effects, Stage stage, EffectFrame& frame,
               std::vector<EffectRun>& report);

}  // namespace showroom::effects
