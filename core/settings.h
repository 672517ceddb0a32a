#pragma once
// What a frame asks of the renderer, in the renderer's own terms: its size, view, outputs, tone
// mapping, materials and effects. protocol/ fills it from query strings, stream messages and
// CLI flags (its one table of options); nothing here knows of HTTP.
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace showroom {

// Everything but colour is float data; several outputs of one frame share its graph.
// The renderer's own outputs, once: the enum, its count and the names (to_string) come from it.
// An effect's outputs (ao, shadow) are its own declarations (core/effect_param.h's
// EffectOutput), numbered after these in the order all_effect_outputs() lists them.
#define SHOWROOM_OUTPUTS(X)                                                                                           \
  X(color, "the frame (PNG/JPEG/WebP: tone-mapped sRGB; EXR: linear HDR)")                                           \
  X(depth, "linear depth along the camera's view axis, meters (reversed-Z float depth underneath); background 0")    \
  X(position, "world position, meters, rebuilt from depth (the G-buffer has no position target); background 0")      \
  X(normal, "world normal, unit length; background 0")                                                               \
  X(albedo, "linear base colour (stored in half floats: within 0.05% of the material's)")                           \
  X(emission, "emitted radiance")                                                                                    \
  X(roughness, "as stored in the G-buffer (8 bits)")                                                                 \
  X(metallic, "as stored in the G-buffer (8 bits)")                                                                  \
  X(diffuse, "light accumulation: diffuse before albedo")                                                            \
  X(specular, "light accumulation: specular")                                                                        \
  X(material_id, "glTF material index of the visible opaque surface; background -1")                                \
  X(node_id, "glTF node index of the visible opaque surface; background -1")
#define SHOWROOM_OUTPUT_ENUM(name, help) name,
enum class Output : int { SHOWROOM_OUTPUTS(SHOWROOM_OUTPUT_ENUM) };
#undef SHOWROOM_OUTPUT_ENUM
#define SHOWROOM_OUTPUT_ONE(name, help) +1
constexpr int kRendererOutputCount = 0 SHOWROOM_OUTPUTS(SHOWROOM_OUTPUT_ONE);
#undef SHOWROOM_OUTPUT_ONE
int output_count();  // the renderer's own and every effect's: Output(0 .. output_count() - 1)
const char* to_string(Output o);
const char* output_help(Output o);  // what it holds, for the docs (docs/api.md's outputs)
// The effect's declaration of an effect output, nullptr for the renderer's own.
const struct EffectOutput* effect_output(Output o);
// The output of that name, if there is one.
std::optional<Output> find_output(std::string_view name);
// The same where the name is the program's own (an effect's, a test's): std::logic_error if none.
Output output_named(std::string_view name);
// Whether a frame of several samples averages the output (the mean of its samples in the pixel, a
// box, not the colour's Blackman-Harris; normals renormalized), or keeps its pixel centre's
// (depth, position, ids: the mean of two depths or two ids is neither). Colour is resolved.
bool averaged(Output o);
// Channel names of an output, in order (EXR convention): R,G,B,A; Z; N.X..; P.X..;
// <name>.R/G/B; <name>.X for scalars.
std::vector<std::string> channel_names(Output o);

enum class Tonemap { aces, pbr_neutral, linear };
const char* to_string(Tonemap t);

// The stage under the scene (renderer/passes/stage.cpp): a ground plane at the bounds' lowest y
// that receives shadows and AO (`floor`), or only their darkening over the backdrop, with alpha
// where the format has it (`shadow_catcher`). `automatic`: a floor unless the scene has its own.
enum class StageKind { automatic, none, floor, shadow_catcher, reflective_floor };
const char* to_string(StageKind s);

// What lights a frame besides the environment (studio.h's frame_lights): the scene's punctual
// lights, the studio's three-point rig, or none; automatic: the scene's, else the rig when the
// environment is the studio's (a request's own environment lights a scene without lights alone).
enum class LightRig { automatic, studio, scene, none };
const char* to_string(LightRig l);

// What is behind the scene: the environment's image, a colour (or the studio gradient), or
// nothing (alpha 0 where the format has alpha; JPEG gets the colour).
enum class Background { studio, env, color, transparent };
const char* to_string(Background b);

// The light around the scene (renderer/environment/): a stored environment's id, the built-in
// studio, or none; turned about +Y and scaled.
struct EnvironmentSettings {
  std::string id = "studio";  // "studio", "none" or an id from POST /v1/environments
  float intensity = 1.0f;
  float rotation_degrees = 0.0f;
  Background background = Background::studio;
  std::optional<std::array<float, 3>> background_color;  // linear rgb; none: the studio gradient
  bool operator==(const EnvironmentSettings&) const = default;
};

// What `color` is: the tone-mapped display image (sRGB RGBA8) or the linear HDR light.
enum class ColorEncoding { display, linear_hdr };

// The files encode_image writes: PNG, JPEG or WebP of the display image, EXR of float layers.
enum class ImageFormat { png, jpeg, exr, webp };
constexpr ImageFormat kImageFormats[] = {ImageFormat::png, ImageFormat::jpeg, ImageFormat::webp, ImageFormat::exr};
const char* to_string(ImageFormat f);

// How the display formats are compressed (the request's jpeg_quality, webp_quality, webp_lossless).
struct EncodeSettings {
  int jpeg_quality = 90;
  int webp_quality = 85;
  bool webp_lossless = false;
};

// Factor overrides of one material (a configurator's paint). Unset fields keep the glTF's.
struct MaterialOverride {
  uint32_t material = 0;
  std::optional<std::array<float, 4>> base_color;
  std::optional<float> metallic, roughness;
  std::optional<std::array<float, 3>> emissive;
  std::optional<float> clearcoat, clearcoat_roughness;  // KHR_materials_clearcoat's factors
  // SHOWROOM_materials_carpaint's parameters; any of them makes the material car paint.
  std::optional<float> flake_density, flake_size, flake_roughness, flip_strength;
  std::optional<std::array<float, 3>> flake_color, flip_color;
  std::optional<std::array<float, 3>> sheen_color;  // KHR_materials_sheen's factors
  std::optional<float> sheen_roughness;
  bool operator==(const MaterialOverride&) const = default;
};

// The camera: a glTF camera, or a look-at; neither frames the scene's bounds.
struct ViewSettings {
  std::optional<int> camera;  // index into the glTF's cameras
  std::optional<std::array<float, 3>> eye, target, up;
  std::optional<float> yfov_degrees;
  // Without eye or camera: the distance fits the bounds' projected corners (box: 5% margins) or,
  // as before issue 39, their bounding sphere (sphere).
  bool fit_sphere = false;
};

// Every effect's rung at once: each effect maps a level to one of its rungs (EffectInfo::presets);
// `off` is the bare frame.
enum class Quality { off, draft, balanced, high, reference };
constexpr int kQualityCount = 5;
const char* to_string(Quality q);

// One effect of the registry: whether it may run, at which rung, with which parameters. Given,
// it overrides the quality preset for that effect.
struct EffectSettings {
  bool enabled = true;
  std::string rung;  // empty: the effect's default rung
  std::map<std::string, double> params;
  std::string why;   // who chose the rung, when not the request (the time budget)
};

struct FrameSettings {
  uint32_t width = 512, height = 512;
  ViewSettings view;
  std::vector<Output> outputs{Output::color};  // in request order, no repeats
  ColorEncoding color = ColorEncoding::display;
  ImageFormat format = ImageFormat::png;  // what the result is encoded as (RenderResult::format)
  Tonemap tonemap = Tonemap::pbr_neutral;
  // A multiplier before tone mapping; none: the studio's (studio.cpp's auto_exposure), which shows an
  // upward face of albedo c as c under PBR Neutral (issue 39).
  std::optional<float> exposure;
  StageKind stage = StageKind::automatic;
  LightRig lights = LightRig::automatic;
  float floor_roughness = 0.2f;  // stage=reflective-floor: its GGX roughness (the floor_reflection effect blurs by it)
  // The studio sweep (issue 39): the stage's albedo, and the backdrop's at the top of the sweep
  // (background=studio: one paper, lit as the stage is, from the floor up into the backdrop).
  std::array<float, 3> floor_color{0.8f, 0.8f, 0.8f};
  std::array<float, 3> backdrop_color{0.35f, 0.35f, 0.36f};
  EnvironmentSettings environment;
  std::string variant;  // KHR_materials_variants name; empty: the default materials
  std::vector<MaterialOverride> materials;
  Quality quality = Quality::balanced;
  // A GPU time budget for the effects: per effect, in registry order, the best rung whose
  // measured cost fits what is left (Renderer::apply_budget). Rungs the request names stay.
  std::optional<double> budget_ms;
  std::map<std::string, EffectSettings> effects;  // by effect name; absent: the quality preset
  // Dynamic resolution: the frame is rendered at this fraction of width and height (at least one
  // pixel each) and upscaled on the GPU to the full size before readback (passes/upscale.cpp).
  // A stream sets it for frames that answer camera moves (interactive_ms); 1: full size.
  float render_scale = 1.0f;
  // Frames that go on where the last one stopped (a stream's resting view): an effect that
  // accumulates across frames (the path tracer's samples) keeps what it traced under this name,
  // and with `resume` adds to what it kept instead of starting over. Empty: every frame is whole.
  // Never a request option; Renderer::end_refinement of a Refinement of the same history frees it.
  std::string accumulate;
  bool resume = false;
  // Every effect in passes of its own, none folded into another pass (the ibl's lookup into the
  // lighting), so that a rung's cost is its own passes': the ladder's rung frames and budget_ms's
  // calibration frames. Never a request option.
  bool effects_apart = false;
  bool color_only() const { return outputs.size() == 1 && outputs[0] == Output::color; }
};

// What import and rendering refuse beyond; the server adds its own (request size, output size).
struct RenderLimits {
  long long max_triangles = 4'000'000;
  int max_texture_size = 8192;
  // What one request may allocate, estimated before the work (--max-request-mb).
  long long max_request_bytes = 3072ll << 20;
};

}  // namespace showroom
