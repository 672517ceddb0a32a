#pragma once
// The studio: the lights and ambient a frame is lit with, and their GPU packing.
#include <vector>

#include "core/settings.h"
#include "scene/scene.h"
#include "shared_structs.h"

namespace showroom {

// The scene's punctual lights, or a neutral three-point rig (key, fill, rim) for scenes that
// bring none.
std::vector<scene::Light> frame_lights(const scene::Scene& scene);

// The light whose shadows the `shadow` output shows and the shadows effect renders: the first
// casting directional light, else the first casting spot light; -1 for none.
int shadowed_light(const std::vector<scene::Light>& lights);

// Fills the frame constants that are not the view's: studio ambient and background, the tone
// mapper and exposure, the light count and the shadowed light.
void studio_constants(gpu::FrameUniforms& u, const scene::Scene& scene, const FrameSettings& settings,
                      const std::vector<scene::Light>& lights);

// Packs lights into the shaders' layout (shared_structs.h).
void pack_lights(const std::vector<scene::Light>& lights, gpu::LightData* out);

}  // namespace showroom
