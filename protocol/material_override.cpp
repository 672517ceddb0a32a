// A material's factor overrides from JSON (the stream's material message, a batch job's).
#include <cmath>

#include "problem.h"
#include "query_decode.h"
#include "render_params.h"

namespace showroom::protocol {

MaterialOverride MaterialOverride::from_json(const nlohmann::json& j, uint32_t material) {
  if (!j.is_object()) throw bad_request("material overrides must be an object of factors");
  MaterialOverride o;
  o.material = material;
  auto number = [&](const char* key, double lo, double hi) {
    const auto& v = j.at(key);
    if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < lo || v.get<double>() > hi)
      throw bad_request(std::string("'") + key + "' must be a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return float(v.get<double>());
  };
  auto array = [&](const char* key, size_t n, double hi) {
    const auto& v = j.at(key);
    if (!v.is_array() || v.size() != n) throw bad_request(std::string("'") + key + "' must be an array of " + std::to_string(n) + " numbers");
    std::array<float, 4> out{};
    for (size_t i = 0; i < n; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>()) || v[i].get<double>() < 0 || v[i].get<double>() > hi)
        throw bad_request(std::string("'") + key + "' values must be finite numbers in [0, " + std::to_string(hi) + "]");
      out[i] = float(v[i].get<double>());
    }
    return out;
  };
  for (auto& [k, v] : j.items()) {
    if (k == "baseColorFactor") o.base_color = array("baseColorFactor", 4, 1.0);
    else if (k == "metallicFactor") o.metallic = number("metallicFactor", 0, 1);
    else if (k == "roughnessFactor") o.roughness = number("roughnessFactor", 0, 1);
    else if (k == "emissiveFactor") {
      auto a = array("emissiveFactor", 3, 1e6);
      o.emissive = std::array<float, 3>{a[0], a[1], a[2]};
    } else if (k == "clearcoatFactor") o.clearcoat = number("clearcoatFactor", 0, 1);
    else if (k == "clearcoatRoughnessFactor") o.clearcoat_roughness = number("clearcoatRoughnessFactor", 0, 1);
    else if (k == "flakeDensity") o.flake_density = number("flakeDensity", 0, 1);
    else if (k == "flakeSize") o.flake_size = number("flakeSize", 1e-6, 1);
    else if (k == "flakeRoughness") o.flake_roughness = number("flakeRoughness", 0, 1);
    else if (k == "flipStrength") o.flip_strength = number("flipStrength", 0, 1);
    else if (k == "flakeColor") {
      auto a = array("flakeColor", 3, 1.0);
      o.flake_color = std::array<float, 3>{a[0], a[1], a[2]};
    } else if (k == "flipColor") {
      auto a = array("flipColor", 3, 1.0);
      o.flip_color = std::array<float, 3>{a[0], a[1], a[2]};
    } else if (k == "sheenColorFactor") {
      auto a = array("sheenColorFactor", 3, 1.0);
      o.sheen_color = std::array<float, 3>{a[0], a[1], a[2]};
    } else if (k == "sheenRoughnessFactor") o.sheen_roughness = number("sheenRoughnessFactor", 0, 1);
    else if (k != "name" && k != "index")
      throw bad_request("unknown material factor " + quote(k) +
                        "; known: baseColorFactor, metallicFactor, roughnessFactor, emissiveFactor, clearcoatFactor, "
                        "clearcoatRoughnessFactor, sheenColorFactor, sheenRoughnessFactor, and SHOWROOM_materials_carpaint's flakeDensity, flakeSize, flakeRoughness, "
                        "flakeColor, flipColor, flipStrength");
  }
  return o;
}


}  // namespace showroom::protocol
