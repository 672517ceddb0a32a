#pragma once
#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace showroom::protocol {

enum class ImageFormat { png, jpeg, exr };
enum class Tonemap { aces, pbr_neutral, linear };

// What a request can ask for (`output=`, a comma list). Everything but colour is float data
// and comes as EXR; several outputs come as one multi-layer EXR.
enum class Output { color, depth, position, normal, albedo, emission, roughness, metallic, diffuse, specular, material_id, node_id };
constexpr int kOutputCount = 12;
const char* to_string(Output o);
// EXR channel names of an output, in order: R,G,B,A; Z; N.X..; P.X..; <name>.R/G/B; <name>.X for scalars.
std::vector<std::string> channel_names(Output o);

const char* to_string(ImageFormat f);
const char* to_string(Tonemap t);
const char* content_type(ImageFormat f);

// Ranges of the camera and tone-mapping parameters, the same for query strings and stream messages.
constexpr double kMaxCoordinate = 1e30;  // |eye|, |target|, |up| components, meters
constexpr double kMinYfovDegrees = 1e-3, kMaxYfovDegrees = 179.9;
constexpr double kMinExposure = 1e-9, kMaxExposure = 1e9;

// Limits every request is checked against before anything reaches the GPU.
struct Limits {
  int max_width = 4096;
  int max_height = 4096;
  long long max_triangles = 4'000'000;
  int max_texture_size = 8192;
  long long max_body_bytes = 256ll << 20;
  // What one request may allocate, estimated before the work (--max-request-mb).
  long long max_request_bytes = 3072ll << 20;
};

// Factor overrides of one material (a configurator's paint or leather change). Unset fields keep
// the glTF's value. Only factors: textures and geometry stay as uploaded.
struct MaterialOverride {
  uint32_t material = 0;
  std::optional<std::array<float, 4>> base_color;
  std::optional<float> metallic, roughness;
  std::optional<std::array<float, 3>> emissive;
  bool operator==(const MaterialOverride&) const = default;
  // Parses {"baseColorFactor":[r,g,b,a], "metallicFactor":m, "roughnessFactor":r, "emissiveFactor":[r,g,b]};
  // throws a 400 Problem naming the field at fault.
  static MaterialOverride from_json(const nlohmann::json& j, uint32_t material);
};

// Everything a render request may say, parsed and validated once; shared by the server and clients.
struct RenderParams {
  int width = 512;
  int height = 512;
  ImageFormat format = ImageFormat::png;
  Tonemap tonemap = Tonemap::aces;
  float exposure = 1.0f;
  std::optional<int> camera;  // index into the glTF's cameras
  std::optional<std::array<float, 3>> eye, target, up;
  std::optional<float> yfov_degrees;
  int jpeg_quality = 90;
  std::vector<Output> outputs{Output::color};  // in request order, no repeats
  bool explain = false;  // answer the frame graph as JSON instead of rendering
  std::string variant;   // KHR_materials_variants name; empty: the default materials
  std::string scene;     // a stored scene's id (POST /v1/scenes); empty: the body or the default scene
  std::vector<MaterialOverride> materials;  // from streaming sessions, not the query

  bool color_only() const { return outputs.size() == 1 && outputs[0] == Output::color; }

  // Parses URL query parameters; throws Problem (400) naming the parameter at fault.
  static RenderParams from_query(const std::map<std::string, std::string>& query, const Limits& limits);
  // The inverse, for clients building a request.
  std::map<std::string, std::string> to_query() const;
  nlohmann::json to_json() const;
};

// Splits "a=1&b=2" with percent-decoding; a key given twice is a 400.
std::map<std::string, std::string> parse_query_string(const std::string& query);

}  // namespace showroom::protocol
