#include "manifest.h"

#include <cctype>
#include <fstream>
#include <set>
#include <sstream>

#include "options.h"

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

}  // namespace showroom::batch
