#include "manifest.h"

#include <cctype>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include "options.h"
#include "render_params.h"

namespace showroom::batch {

using nlohmann::json;

bool is_setting_key(const std::string& key) {
  if (key == "camera" || key == "material") return true;
  // priority: a batch job is batch work, whatever it asks for (the server mode sends priority=batch).
  if (key == "scene" || key == "explain" || key == "priority") return false;
  const protocol::OptionSpec* o = protocol::find_option(key);
  return o && !o->stream_only;
}

namespace {

std::string known_settings() {
  std::string s = "camera, material";
  for (auto& o : protocol::render_options())
    if (is_setting_key(o.name) && o.name != "camera") s += ", " + o.name;
  return s;
}

void check_settings(const json& obj, const std::string& where) {
  if (!obj.is_object()) throw ManifestError(where + ": must be an object");
  for (auto& [k, v] : obj.items())
    if (!is_setting_key(k))
      throw ManifestError(where + "." + k + ": unknown key; a render setting is one of " + known_settings());
}

Threshold parse_threshold(const json& v, const std::string& where) {
  Threshold t;
  if (v.is_number()) {
    t.rmse = v.get<double>();
  } else if (v.is_object()) {
    for (auto& [k, x] : v.items()) {
      if (k != "rmse" && k != "ssim") throw ManifestError(where + "." + k + ": unknown key; a threshold has rmse and ssim");
      if (!x.is_number()) throw ManifestError(where + "." + k + ": must be a number");
    }
    if (v.contains("rmse")) t.rmse = v["rmse"].get<double>();
    if (v.contains("ssim")) t.ssim = v["ssim"].get<double>();
  } else {
    throw ManifestError(where + ": must be a number (the RMSE) or {\"rmse\": R, \"ssim\": S}");
  }
  if (!(t.rmse >= 0 && t.rmse <= 1)) throw ManifestError(where + ": rmse must be in [0, 1]");
  if (!(t.ssim >= -1 && t.ssim <= 1)) throw ManifestError(where + ": ssim must be in [-1, 1]");
  return t;
}

bool good_name(const std::string& n) {
  if (n.empty() || n.size() > 128 || n[0] == '.') return false;
  if (n.size() >= 5 && n.compare(n.size() - 5, 5, ".diff") == 0) return false;  // NAME.diff.png is a heat map's
  for (char c : n)
    if (!std::isalnum((unsigned char)c) && c != '-' && c != '_' && c != '.') return false;
  return true;
}

}  // namespace

bool inside(const std::filesystem::path& canonical, const std::filesystem::path& folder) {
  auto rel = canonical.lexically_relative(folder);
  return !rel.empty() && *rel.begin() != ".." && !rel.is_absolute();
}

Manifest parse_manifest(const std::string& text, const std::filesystem::path& path, bool allow_outside) {
  json m = json::parse(text, nullptr, false);
  if (m.is_discarded()) {
    try {
      json again = json::parse(text);  // throws, with where and why
    } catch (const json::exception& e) {
      throw ManifestError(std::string("the manifest is not JSON: ") + e.what());
    }
    throw ManifestError("the manifest is not JSON");
  }
  if (!m.is_object()) throw ManifestError("the manifest must be a JSON object with scenes and jobs");
  for (auto& [k, v] : m.items())
    if (k != "defaults" && k != "scenes" && k != "jobs" && k != "$schema")
      throw ManifestError(k + ": unknown key; a manifest has defaults, scenes and jobs");
  Manifest out;
  std::error_code ec;
  out.folder = std::filesystem::weakly_canonical(std::filesystem::absolute(path, ec).parent_path(), ec);
  if (ec) throw ManifestError("the manifest's folder: " + ec.message());
  json defaults = m.value("defaults", json::object());
  check_settings(defaults, "defaults");

  if (!m.contains("scenes") || !m["scenes"].is_object() || m["scenes"].empty())
    throw ManifestError("scenes: must be an object of scene names and their files");
  for (auto& [name, v] : m["scenes"].items()) {
    std::string where = "scenes." + name;
    if (!v.is_string()) throw ManifestError(where + ": must be a path (relative to the manifest) or \"builtin:default\"");
    std::string p = v;
    if (p == kBuiltinDefault) {
      out.scenes[name] = p;
      continue;
    }
    std::filesystem::path file = std::filesystem::weakly_canonical(out.folder / p, ec);
    if (ec) throw ManifestError(where + ": " + p + ": " + ec.message());
    if (!allow_outside && !inside(file, out.folder))
      throw ManifestError(where + ": " + p + " is outside the manifest's folder (--allow-outside allows it)");
    if (!std::filesystem::is_regular_file(file, ec)) throw ManifestError(where + ": no file " + file.string());
    std::string ext = file.extension().string();
    for (char& c : ext) c = char(std::tolower((unsigned char)c));
    if (ext != ".glb" && ext != ".gltf" && ext != ".zip")
      throw ManifestError(where + ": " + p + " is not a .glb, .gltf or .zip");
    out.scenes[name] = file.string();
  }

  if (!m.contains("jobs") || !m["jobs"].is_array() || m["jobs"].empty())
    throw ManifestError("jobs: must be a non-empty array of jobs");
  std::set<std::string> names;
  for (size_t i = 0; i < m["jobs"].size(); ++i) {
    const json& j = m["jobs"][i];
    std::string where = "jobs[" + std::to_string(i) + "]";
    if (!j.is_object()) throw ManifestError(where + ": must be an object");
    ManifestJob job;
    if (!j.contains("name") || !j["name"].is_string() || !good_name(j["name"]))
      throw ManifestError(where + ".name: a job needs a name of letters, digits, '-', '_' and '.' (it names the image file)");
    job.name = j["name"];
    if (!names.insert(job.name).second) throw ManifestError(where + ".name: " + job.name + " is used twice");
    if (!j.contains("scene") || !j["scene"].is_string() || !out.scenes.count(j["scene"].get<std::string>()))
      throw ManifestError(where + ".scene: must name one of the manifest's scenes");
    job.scene = j["scene"];
    job.settings = defaults;
    for (auto& [k, v] : j.items()) {
      if (k == "name" || k == "scene") continue;
      if (k == "threshold") {
        job.threshold = parse_threshold(v, where + ".threshold");
        continue;
      }
      if (!is_setting_key(k)) throw ManifestError(where + "." + k + ": unknown key; a job has name, scene, threshold or a render setting (" + known_settings() + ")");
      job.settings[k] = v;
    }
    out.jobs.push_back(std::move(job));
  }
  return out;
}

Manifest load_manifest(const std::filesystem::path& path, bool allow_outside) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ManifestError("cannot read the manifest " + path.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_manifest(ss.str(), path, allow_outside);
}

namespace {
using Kind = protocol::OptionSpec::Kind;

// A setting's schema: the JSON values showroom-batch turns into the option's query text (a
// string as it is, a number as written, a boolean as true/false, an array joined by commas, an
// object as key:value pairs).
json setting_schema(const protocol::OptionSpec& o) {
  json s;
  switch (o.kind) {
    case Kind::integer:  // the sizes' ranges are the default limits' (showroom-batch's and the daemon's)
      s = {{"type", "integer"}, {"minimum", o.min}, {"maximum", o.upper(protocol::Limits{})}};
      break;
    case Kind::number: s = {{"type", "number"}, {"minimum", o.min}, {"maximum", o.max}}; break;
    case Kind::vec3: s = {{"$ref", "#/$defs/vec3"}}; break;
    case Kind::choice: {
      json numbers = json::array();
      for (const std::string& c : o.choices) {
        char* end = nullptr;
        long n = std::strtol(c.c_str(), &end, 10);
        if (c.empty() || *end) {
          numbers = nullptr;
          break;
        }
        numbers.push_back(n);
      }
      s = numbers.is_null() ? json{{"enum", o.choices}} : json{{"oneOf", {{{"enum", o.choices}}, {{"enum", numbers}}}}};
      break;
    }
    case Kind::flag: s = {{"enum", {true, false, 1, 0, "1", "0"}}}; break;
    case Kind::list:
      s = {{"oneOf", {{{"type", "string"}},
                      {{"type", "array"}, {"items", {{"enum", o.choices}}}, {"minItems", 1}, {"uniqueItems", true}}}}};
      break;
    case Kind::map:
      s = {{"oneOf", {{{"type", "string"}}, {{"type", "object"}, {"additionalProperties", {{"type", "string"}}}}}}};
      break;
    case Kind::text: s = {{"type", "string"}, {"minLength", 1}}; break;
  }
  s["description"] = o.help;
  if (!o.default_text.empty()) s["default"] = o.default_text;
  return s;
}
}  // namespace

json manifest_schema() {
  json vec3 = {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 3}, {"maxItems", 3}};
  json settings = json::object();
  for (const protocol::OptionSpec& o : protocol::render_options())
    if (is_setting_key(o.name)) settings[o.name] = setting_schema(o);
  settings["camera"] = {
      {"description",
       "a glTF camera's index, or {\"index\": N}, or a look-at {eye, target, up, yfov}, or {\"orbit\": {yaw, pitch, "
       "distance}} about the bounds' centre (the stream protocol's camera message)"},
      {"oneOf",
       {{{"type", "integer"}, {"minimum", 0}},
        {{"type", "object"}, {"properties", {{"index", {{"type", "integer"}, {"minimum", 0}}}}}, {"required", {"index"}},
         {"additionalProperties", false}},
        {{"type", "object"},
         {"properties", {{"eye", {{"$ref", "#/$defs/vec3"}}}, {"target", {{"$ref", "#/$defs/vec3"}}},
                         {"up", {{"$ref", "#/$defs/vec3"}}}, {"yfov", {{"type", "number"}}}}},
         {"required", {"eye", "target"}},
         {"additionalProperties", false}},
        {{"type", "object"},
         {"properties",
          {{"orbit",
            {{"type", "object"},
             {"properties", {{"yaw", {{"type", "number"}}}, {"pitch", {{"type", "number"}}},
                             {"distance", {{"type", "number"}, {"exclusiveMinimum", 0}}}}},
             {"required", {"yaw", "pitch", "distance"}},
             {"additionalProperties", false}}},
           {"yfov", {{"type", "number"}}}}},
         {"required", {"orbit"}},
         {"additionalProperties", false}}}}};
  settings["material"] = {{"description",
                           "factor overrides of one material, as the stream protocol's material message: {name or index, "
                           "baseColorFactor, metallicFactor, roughnessFactor, ...}"},
                          {"type", "object"}};
  json job = {{"name", {{"type", "string"}, {"pattern", "^[A-Za-z0-9_-][A-Za-z0-9._-]{0,127}$"}}},
              {"scene", {{"type", "string"}}},
              {"threshold", {{"$ref", "#/$defs/threshold"}}}};
  for (auto& [k, v] : settings.items()) job[k] = {{"$ref", "#/$defs/settings/properties/" + k}};
  json threshold = {
      {"oneOf",
       {{{"type", "number"}, {"minimum", 0}, {"maximum", 1}, {"description", "the largest linear RMSE"}},
        {{"type", "object"},
         {"properties", {{"rmse", {{"type", "number"}, {"minimum", 0}, {"maximum", 1}}},
                         {"ssim", {{"type", "number"}, {"minimum", -1}, {"maximum", 1}}}}},
         {"additionalProperties", false}}}}};
  return {{"$schema", "https://json-schema.org/draft/2020-12/schema"},
          {"$id", "https://showroom.invalid/batch-manifest.schema.json"},
          {"title", "showroom-batch manifest"},
          {"description",
           "Scenes by name and the jobs that render them (clients/batch/manifest.h). Render settings have the names of the "
           "/v1/render parameters and the stream messages; paths are relative to the manifest's folder. Generated by "
           "showroom-batch --schema from the option table; do not edit."},
          {"type", "object"},
          {"properties",
           {{"$schema", {{"type", "string"}}},
            {"defaults", {{"$ref", "#/$defs/settings"}}},
            {"scenes",
             {{"type", "object"},
              {"minProperties", 1},
              {"additionalProperties",
               {{"type", "string"}, {"description", "a .glb, .gltf or .zip relative to the manifest, or builtin:default"}}}}},
            {"jobs", {{"type", "array"}, {"minItems", 1}, {"items", {{"$ref", "#/$defs/job"}}}}}}},
          {"required", {"scenes", "jobs"}},
          {"additionalProperties", false},
          {"$defs",
           {{"vec3", vec3},
            {"threshold", threshold},
            {"settings", {{"type", "object"}, {"properties", settings}, {"additionalProperties", false}}},
            {"job", {{"type", "object"}, {"properties", job}, {"required", {"name", "scene"}}, {"additionalProperties", false}}}}}};
}

}  // namespace showroom::batch
