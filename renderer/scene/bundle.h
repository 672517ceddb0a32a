#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/memory_budget.h"

namespace showroom::scene {

// The files that arrived with a scene: a .gltf's external buffers and images resolve only here.
// The daemon never reads its own filesystem on a scene's behalf.
struct Bundle {
  std::map<std::string, std::vector<uint8_t>> files;  // key: normalized relative path

  // Checks a uri a glTF names and returns the bundle key it refers to; throws RenderError (invalid_scene)
  // for absolute paths, "..", or a scheme such as file: or http:.
  static std::string resolve_uri(const std::string& uri);
  // Adds a file, normalizing its name; throws RenderError for names that escape the bundle.
  void add(const std::string& name, std::vector<uint8_t> data);
  // The single .gltf or .glb the bundle holds; throws RenderError when there is none or several.
  std::string main_file() const;
};

// Reads a zip archive into a bundle (libzip); throws RenderError (invalid input or too large) for a broken archive, one
// that inflates beyond `max_total_bytes`, or one whose files pass the memory budget (checked from
// the sizes the archive declares, before inflating).
Bundle read_zip(const std::vector<uint8_t>& bytes, uint64_t max_total_bytes, MemoryBudget& budget);

}  // namespace showroom::scene
