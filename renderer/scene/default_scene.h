#pragma once
#include "scene/scene.h"

namespace showroom::scene {
// The scene GET /v1/render shows when no glTF is sent: a row of spheres that shows off metals,
// glossy and rough dielectrics, glass and emission over a floor, lit by the studio rig.
Scene default_scene();
}  // namespace showroom::scene
