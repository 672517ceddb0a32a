#pragma once
// A showroom-batch manifest (clients/batch/manifest.schema.json): scenes by name, and jobs that
// each render one view of one scene. Read and checked whole before anything renders: unknown
// keys, missing files and paths that leave the manifest's folder are refused with the key named.
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace showroom::batch {

// A refused manifest; what() names the key at fault ("jobs[2].camera: ...").
struct ManifestError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The golden comparison's limits: a job differs when its linear RMSE is above `rmse` or its
// SSIM below `ssim`.
struct Threshold {
  double rmse = 0.01;
  double ssim = 0.98;
};

struct ManifestJob {
  std::string name;   // the image's file name without extension: [A-Za-z0-9._-], unique
  std::string scene;  // a key of Manifest::scenes
  nlohmann::json settings;  // defaults merged with the job's own keys (camera, variant, output, effects, width, ...)
  std::optional<Threshold> threshold;
};

struct Manifest {
  std::filesystem::path folder;  // the manifest's, which its paths are relative to
  // Scene name -> file (absolute), or "builtin:default" for the daemon's embedded scene.
  std::map<std::string, std::string> scenes;
  std::vector<ManifestJob> jobs;
};

constexpr const char* kBuiltinDefault = "builtin:default";

// The render settings a job may give (in "defaults" or the job): every /v1/render parameter of the
// option table except scene and explain, plus camera {eye,target,up,yfov | orbit | index} and
// material (a stream material message's object).
bool is_setting_key(const std::string& key);

// The manifest's JSON Schema (clients/batch/manifest.schema.json is this, written by
// `showroom-batch --schema`): the settings from the option table, each with its type, range,
// choices and help, so that an editor checks a manifest as the parser will.
nlohmann::json manifest_schema();

// Whether `canonical` (a weakly_canonical path: symlinks resolved) lies in `folder`.
bool inside(const std::filesystem::path& canonical, const std::filesystem::path& folder);

// Parses and checks `text`, the manifest at `path`. `allow_outside`: scene paths may leave the
// manifest's folder.
Manifest parse_manifest(const std::string& text, const std::filesystem::path& path, bool allow_outside);
Manifest load_manifest(const std::filesystem::path& path, bool allow_outside);

}  // namespace showroom::batch
