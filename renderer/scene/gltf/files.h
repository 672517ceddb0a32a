#pragma once
// Stage 1, files and images: the bundle is the only filesystem tinygltf sees, and images are
// decoded by libpng and libjpeg-turbo from memory after their size is checked and charged.
#include <string>

#include "core/memory_budget.h"
#include "core/settings.h"
#include "scene/bundle.h"

namespace tinygltf {
class TinyGLTF;
}

namespace showroom::scene::gltf {

struct LoadContext {
  const Bundle* bundle;
  const RenderLimits* limits;
  MemoryBudget* budget;
  std::string refusal;         // why a uri or image was refused; tinygltf's own message is less precise
  std::string budget_refusal;  // a 413, not a 422: the image is fine, the limit is smaller
};

// Points the loader's file and image callbacks at `ctx`, which must outlive the load.
void install_callbacks(tinygltf::TinyGLTF& loader, LoadContext& ctx);

}  // namespace showroom::scene::gltf
