#pragma once
// A parameter an effect takes from the request (ao_radius), declared once in the effect's own
// renderer/effects/<effect>_params.h. The option table (protocol/render_params.cpp) makes a query
// parameter, a CLI flag and a stream key of each, and with it the OpenAPI document and
// docs/api.md; the effect reads its value and its fallback through effects::effect_param().
#include <cmath>
#include <limits>
#include <stdexcept>
#include <span>
#include <string_view>

namespace showroom {

struct EffectParam {
  const char* name;    // the query parameter: ao_radius
  const char* effect;  // the effect's registry name: ao
  const char* key;     // its key in FrameSettings::effects[effect].params: radius
  double min, max;     // the range a request may give
  // The value without the parameter; kComputed where the effect works it out (default_text says how).
  double fallback;
  const char* default_text;  // as the docs show it
  const char* help;
  bool integer = false;      // whole numbers only (a count: rays, samples, bounces)
};
inline constexpr double kComputed = std::numeric_limits<double>::quiet_NaN();

// Every effect's parameters, from the headers CMake found (effect_params_all.h, generated).
std::span<const std::span<const EffectParam>> all_effect_params();

// An image an effect adds to the outputs a request may ask for (output=ao), declared once in its
// <effect>_params.h, in namespace showroom::effects::outputs: the renderer serves the blackboard
// key `key` (at frame size), or where the effect does not run a constant image of `fallback`, the
// value the frame has without it. The output list, the option table and the docs take it from
// there (core/settings.h's Output numbers it after the renderer's own).
struct EffectOutput {
  const char* name;           // output=ao
  const char* effect;         // its registry name
  const char* key;            // the blackboard key of its image
  int channels;               // 1: <name>.X, from an R32F image; 3: <name>.R/G/B, from an HDR one
  double fallback;            // every channel where the effect did not run
  const char* fallback_pass;  // the name of the pass that fills it then (ao.unoccluded)
  bool averaged;              // a frame of several samples averages it, else it keeps sample 0's
  const char* help;
};

// Every effect's outputs, from the headers that declare some (generated, as all_effect_params).
std::span<const std::span<const EffectOutput>> all_effect_outputs();

// The declaration of the parameter `key` in `params` (a compile error where it is constant
// evaluated and missing): declared(params::ao, "rays").fallback.
constexpr const EffectParam& declared(std::span<const EffectParam> params, std::string_view key) {
  for (const EffectParam& p : params)
    if (key == p.key) return p;
  throw std::logic_error("an effect parameter that is not declared");
}

}  // namespace showroom
