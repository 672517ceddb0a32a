#include "core/settings.h"
#include "core/ladder.h"

namespace showroom {

const char* to_string(Output o) {
#define SHOWROOM_OUTPUT_NAME(name) #name,
  static const char* names[kOutputCount] = {SHOWROOM_OUTPUTS(SHOWROOM_OUTPUT_NAME)};
#undef SHOWROOM_OUTPUT_NAME
  return names[int(o)];
}

std::vector<std::string> channel_names(Output o) {
  switch (o) {
    case Output::color: return {"R", "G", "B", "A"};
    case Output::depth: return {"Z"};
    case Output::normal: return {"N.X", "N.Y", "N.Z"};
    case Output::position: return {"P.X", "P.Y", "P.Z"};
    case Output::roughness:
    case Output::metallic:
    case Output::material_id:
    case Output::node_id:
    case Output::ao:
    case Output::shadow: return {std::string(to_string(o)) + ".X"};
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
