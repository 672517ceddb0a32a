#pragma once
#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/settings.h"

namespace showroom::protocol {

// The renderer's image formats, outputs and tone mappers, under the protocol's names. Everything but colour is
// float data and comes as EXR; several outputs come as one multi-layer EXR.
using showroom::channel_names;
using showroom::ImageFormat;
using showroom::output_count;
using showroom::EffectSettings;
using showroom::Output;
using showroom::Quality;
using showroom::Tonemap;
using showroom::to_string;

const char* content_type(ImageFormat f);

// Ranges of the camera and tone-mapping parameters, the same for query strings and stream messages.
constexpr double kMaxCoordinate = 1e30;  // |eye|, |target|, |up| components, meters
constexpr double kMinYfovDegrees = 1e-3, kMaxYfovDegrees = 179.9;
constexpr double kMinExposure = 1e-9, kMaxExposure = 1e9;
constexpr int kMaxWebpSide = 16383;  // WebP stores each side in 14 bits

// Limits every request is checked against before anything reaches the GPU: the renderer's
// (triangles, textures, memory) and the wire's (output size, body).
struct Limits : RenderLimits {
  int max_width = 4096;
  int max_height = 4096;
  long long max_body_bytes = 256ll << 20;
};

// Factor overrides of one material (a configurator's paint or leather change), as the renderer
// takes them, with their wire form. Only factors: textures and geometry stay as uploaded.
struct MaterialOverride : showroom::MaterialOverride {
  // Parses {"baseColorFactor":[r,g,b,a], "metallicFactor":m, "roughnessFactor":r, "emissiveFactor":[r,g,b]};
  // throws a 400 Problem naming the field at fault.
  static MaterialOverride from_json(const nlohmann::json& j, uint32_t material);
};

// Everything a render request may say, parsed and validated once; shared by the server and clients.
struct RenderParams {
  int width = 512;
  int height = 512;
  ImageFormat format = ImageFormat::png;
  Tonemap tonemap = Tonemap::pbr_neutral;  // issue 39: base colours as picked (Khronos PBR Neutral)
  std::optional<float> exposure;  // none: auto (FrameSettings::exposure)
  float floor_roughness = 0.2f;
  std::array<float, 3> floor_color{0.8f, 0.8f, 0.8f};
  std::array<float, 3> backdrop_color{0.35f, 0.35f, 0.36f};
  StageKind stage = StageKind::automatic;
  LightRig lights = LightRig::automatic;
  EnvironmentSettings environment;  // env, env_intensity, env_rotation, background, background_color
  std::optional<int> camera;  // index into the glTF's cameras
  std::optional<std::array<float, 3>> eye, target, up;
  std::optional<float> yfov_degrees;
  bool fit_sphere = false;  // fit=sphere
  int jpeg_quality = 90;
  int webp_quality = 85;
  bool webp_lossless = false;
  Quality quality = Quality::balanced;              // every effect's rung at once
  std::optional<double> budget_ms;                 // effects' rungs by measured GPU cost
  std::map<std::string, EffectSettings> effects;  // per effect: rung or off, parameters
  std::vector<Output> outputs{Output::color};  // in request order, no repeats
  bool explain = false;  // answer the frame graph as JSON instead of rendering
  bool priority_batch = false;  // priority=batch: the render queue's batch class, whatever it asks for
  std::string variant;   // KHR_materials_variants name; empty: the default materials
  std::string scene;     // a stored scene's id (POST /v1/scenes); empty: the body or the default scene
  std::vector<MaterialOverride> materials;  // from streaming sessions, not the query
  uint32_t refine = 64;  // streams: the samples a resting view is refined to (1: not refined)
  // Streams: dynamic resolution, the frame time that frames answering camera moves aim at (off:
  // always full size); the session then sets render_scale for such a frame (never a query option).
  std::optional<double> interactive_ms;
  float render_scale = 1.0f;
  // Streams: FrameSettings::accumulate and resume (never a query option).
  std::string accumulate;
  bool resume = false;

  bool color_only() const { return outputs.size() == 1 && outputs[0] == Output::color; }
  // What the renderer is asked: the frame these parameters describe.
  FrameSettings frame_settings() const;
  // How its image is compressed.
  EncodeSettings encode_settings() const { return {jpeg_quality, webp_quality, webp_lossless}; }

  // Parses URL query parameters; throws Problem (400) naming the parameter at fault.
  // `stream`: the query of /v1/stream, which also takes the stream-only options (refine).
  static RenderParams from_query(const std::map<std::string, std::string>& query, const Limits& limits, bool stream = false);
  // The inverse, for clients building a request.
  std::map<std::string, std::string> to_query() const;
  nlohmann::json to_json() const;
};

// An effect's or a rung's name as the effects option takes it: 1-64 of a-z, 0-9, '-' and '_'.
bool is_effect_token(const std::string& t);

// Splits "a=1&b=2" with percent-decoding; a key given twice is a 400.
std::map<std::string, std::string> parse_query_string(const std::string& query);

}  // namespace showroom::protocol
