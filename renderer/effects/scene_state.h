#pragma once
// A cache key for what a frame's light depends on beside the camera: the scene and the materials
// its variant gives each draw, the environment with its intensity and rotation, the lights, the stage and the
// request's material overrides. The probes effect keeps its captures by it, the bounce effect its
// probe grid's bake.
#include <optional>
#include <string>
#include <type_traits>

#include "effects/effect.h"

namespace showroom::effects {

template <class T>
void append_key(std::string& key, const T& value) {
  static_assert(std::is_trivially_copyable_v<T>);
  key.append(reinterpret_cast<const char*>(&value), sizeof(T));
}
template <class T>
void append_key(std::string& key, const std::optional<T>& value) {
  append_key(key, value.has_value());
  if (value) append_key(key, *value);
}

std::string scene_state_key(const EffectFrame& frame);

}  // namespace showroom::effects
