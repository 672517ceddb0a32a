#include "core/settings.h"
#include "core/ladder.h"
#include "core/effect_param.h"

#include <stdexcept>

namespace showroom {

namespace {
// The effects' outputs in Output order, after the renderer's own.
const std::vector<const EffectOutput*>& effect_outputs() {
  static const std::vector<const EffectOutput*> all = [] {
    std::vector<const EffectOutput*> v;
    for (auto list : all_effect_outputs())
      for (const EffectOutput& o : list) v.push_back(&o);
    return v;
  }();
  return all;
}
}  // namespace

int output_count() { return kRendererOutputCount + int(effect_outputs().size()); }

const EffectOutput* effect_output(Output o) {
  int i = int(o) - kRendererOutputCount;
  return i >= 0 && i < int(effect_outputs().size()) ? effect_outputs()[size_t(i)] : nullptr;
}

const char* to_string(Output o) {
#define SHOWROOM_OUTPUT_NAME(name, help) #name,
  static const char* names[kRendererOutputCount] = {SHOWROOM_OUTPUTS(SHOWROOM_OUTPUT_NAME)};
#undef SHOWROOM_OUTPUT_NAME
  if (const EffectOutput* e = effect_output(o)) return e->name;
  return int(o) >= 0 && int(o) < kRendererOutputCount ? names[int(o)] : "unknown";
}

const char* output_help(Output o) {
#define SHOWROOM_OUTPUT_HELP(name, help) help,
  static const char* helps[kRendererOutputCount] = {SHOWROOM_OUTPUTS(SHOWROOM_OUTPUT_HELP)};
#undef SHOWROOM_OUTPUT_HELP
  if (const EffectOutput* e = effect_output(o)) return e->help;
  return int(o) >= 0 && int(o) < kRendererOutputCount ? helps[int(o)] : "";
}

std::optional<Output> find_output(std::string_view name) {
  for (int i = 0; i < output_count(); ++i)
    if (name == to_string(Output(i))) return Output(i);
  return std::nullopt;
}

Output output_named(std::string_view name) {
  if (auto o = find_output(name)) return *o;
  throw std::logic_error("no output named " + std::string(name));
}

bool averaged(Output o) {
  if (const EffectOutput* e = effect_output(o)) return e->averaged;
  switch (o) {
    case Output::albedo:
    case Output::emission:
    case Output::roughness:
    case Output::metallic:
    case Output::diffuse:
    case Output::specular:
    case Output::normal: return true;
    default: return false;
  }
}

std::vector<std::string> channel_names(Output o) {
  if (const EffectOutput* e = effect_output(o)) {
    if (e->channels == 1) return {std::string(e->name) + ".X"};
    std::string n = e->name;
    return {n + ".R", n + ".G", n + ".B"};
  }
  switch (o) {
    case Output::color: return {"R", "G", "B", "A"};
    case Output::depth: return {"Z"};
    case Output::normal: return {"N.X", "N.Y", "N.Z"};
    case Output::position: return {"P.X", "P.Y", "P.Z"};
    case Output::roughness:
    case Output::metallic:
    case Output::material_id:
    case Output::node_id: return {std::string(to_string(o)) + ".X"};
    default: {
      std::string n = to_string(o);
      return {n + ".R", n + ".G", n + ".B"};
    }
  }
}

const char* to_string(Tonemap t) {
  switch (t) {
    case Tonemap::aces: return "aces";
    case Tonemap::pbr_neutral: return "pbr-neutral";
    case Tonemap::linear: return "linear";
  }
  return "aces";
}

const char* to_string(Background b) {
  switch (b) {
    case Background::studio: return "studio";
    case Background::env: return "env";
    case Background::color: return "color";
    case Background::transparent: return "transparent";
  }
  return "env";
}

const char* to_string(LadderTruth t) {
  switch (t) {
    case LadderTruth::automatic: return "auto";
    case LadderTruth::model: return "model";
    case LadderTruth::path: return "path";
    case LadderTruth::direct: return "direct";
  }
  return "auto";
}

std::optional<LadderTruth> ladder_truth_from(const std::string& name) {
  for (LadderTruth t : {LadderTruth::automatic, LadderTruth::model, LadderTruth::path, LadderTruth::direct})
    if (name == to_string(t)) return t;
  return std::nullopt;
}

const char* to_string(LightRig l) {
  switch (l) {
    case LightRig::automatic: return "auto";
    case LightRig::studio: return "studio";
    case LightRig::scene: return "scene";
    case LightRig::none: return "none";
  }
  return "auto";
}

const char* to_string(StageKind s) {
  switch (s) {
    case StageKind::automatic: return "auto";
    case StageKind::none: return "none";
    case StageKind::floor: return "floor";
    case StageKind::reflective_floor: return "reflective-floor";
    case StageKind::shadow_catcher: return "shadow-catcher";
  }
  return "auto";
}

const char* to_string(Quality q) {
  static const char* names[kQualityCount] = {"off", "draft", "balanced", "high", "reference"};
  return names[int(q)];
}

const char* to_string(ImageFormat f) {
  switch (f) {
    case ImageFormat::png: return "png";
    case ImageFormat::jpeg: return "jpeg";
    case ImageFormat::exr: return "exr";
    case ImageFormat::webp: return "webp";
  }
  return "png";
}

}  // namespace showroom
