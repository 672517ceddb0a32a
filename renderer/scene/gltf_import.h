#pragma once
#include <cstdint>
#include <string_view>
#include <vector>

#include "core/memory_budget.h"
#include "core/settings.h"
#include "scene/bundle.h"
#include "scene/scene.h"

namespace showroom::scene {

// Parses and validates a glTF 2.0 asset (.glb bytes, or .gltf JSON whose external files come
// from `bundle`) and flattens it. Every failure is a RenderError whose detail names
// the glTF object at fault; safe repairs are made and listed in Scene::warnings.
// Big allocations are charged to `budget` first (a 413 when it runs out); without one, a budget
// of limits.max_request_bytes.
Scene import_gltf(std::string_view bytes, const Bundle& bundle, const RenderLimits& limits, MemoryBudget* budget = nullptr);
Scene import_gltf(const std::vector<uint8_t>& bytes, const Bundle& bundle, const RenderLimits& limits,
                  MemoryBudget* budget = nullptr);

// The same for a bundle: its one .gltf/.glb is the scene.
Scene import_bundle(const Bundle& bundle, const RenderLimits& limits, MemoryBudget* budget = nullptr);

}  // namespace showroom::scene
