#pragma once
// The ladder: what each rung of an effect costs and how far it is from the effect's reference
// on the same frame (renderer/ladder.cpp measures; protocol/ladder.cpp writes JSON and SVG).
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace showroom {

// What the rungs are measured against. model: the effect's own reference rung on the effect's own
// output (AO with the same reach, computed exactly). path, direct: the frame's colour path traced
// (the pathtrace effect: global illumination, or direct light only, the rasterizer's light model),
// each rung's frame measured in colour beside it. automatic: path for an effect that approximates
// light transport (EffectInfo::light_transport) and for the quality levels, else model.
enum class LadderTruth { automatic, model, path, direct };
const char* to_string(LadderTruth t);
std::optional<LadderTruth> ladder_truth_from(const std::string& name);  // "auto", "model", "path", "direct"

// The ladder of the quality levels as whole frames (off, draft, balanced, high), GET
// /v1/ladder?effect=quality: each level's cost is its whole frame's.
constexpr const char* kQualityLadder = "quality";

// Frames measured per rung: at most this many, for every caller (GET /v1/ladder, the stream's
// ladder message, showroom-ladder).
constexpr uint32_t kMaxLadderFrames = 20;

struct LadderError {
  double rmse = 0, psnr_db = 0, max_abs = 0, ssim = 1;
  double mean = 0;  // (mean of the rung - mean of the truth) / mean of the truth: how much too bright
};

struct LadderRung {
  std::string rung;
  // The effect's own passes, GPU ms, and against a path-traced truth its CPU stages' wall ms too
  // (what a client waits for a CPU reference rung).
  double median_ms = 0, min_ms = 0, max_ms = 0;
  double cpu_median_ms = 0;  // of which CPU stages (0 for a rung that is all GPU passes)
  // A rung at most as costly (strictly less, or equal and earlier) and at least as accurate
  // (RMSE): this one does not pay for itself. Empty when none.
  std::string dominated_by;
  LadderError error;
  std::vector<float> abs_error;  // |rung - reference| per pixel (0 where the effect does not apply)
};

struct LadderResult {
  std::string effect;
  std::string output;  // the effect's own output the errors are measured on
  uint32_t width = 0, height = 0;
  uint32_t frames = 0;
  size_t pixels = 0;          // where the effect applies (for AO: every pixel with geometry)
  std::string reference_rung = "reference";  // what the others are measured against (EffectInfo::reference, or pathtrace:path)
  std::string truth = "model";  // LadderTruth, resolved
  uint32_t block = 1;  // the errors are of block x block means (a path-traced truth's noise averaged down)
  double reference_ms = 0;    // wall time of the reference frame (CPU rays included)
  std::vector<LadderRung> rungs;  // the reference not among them, unless it is a model (EffectInfo::reference)
};

// Reported after the reference and after each rung, since a ladder takes seconds: what was just
// measured (`rung` null for the reference), how many of `total` steps are done, the time so far.
struct LadderStep {
  std::string name;
  const LadderRung* rung = nullptr;
  size_t done = 0, total = 0;
  double elapsed_ms = 0;
};
using LadderProgress = std::function<void(const LadderStep&)>;

}  // namespace showroom
