#pragma once
// The ladder: what each rung of an effect costs and how far it is from the effect's reference
// on the same frame (renderer/ladder.cpp measures; protocol/ladder.cpp writes JSON and SVG).
#include <functional>
#include <string>
#include <vector>

namespace showroom {

// Frames measured per rung: at most this many, for every caller (GET /v1/ladder, the stream's
// ladder message, showroom-ladder).
constexpr uint32_t kMaxLadderFrames = 20;

struct LadderError {
  double rmse = 0, psnr_db = 0, max_abs = 0, ssim = 1;
};

struct LadderRung {
  std::string rung;
  double median_ms = 0, min_ms = 0, max_ms = 0;  // GPU ms of the effect's own passes
  LadderError error;
  std::vector<float> abs_error;  // |rung - reference| per pixel (0 where the effect does not apply)
};

struct LadderResult {
  std::string effect;
  std::string output;  // the effect's own output the errors are measured on
  uint32_t width = 0, height = 0;
  uint32_t frames = 0;
  size_t pixels = 0;          // where the effect applies (for AO: every pixel with geometry)
  std::string reference_rung = "reference";  // what the others are measured against (EffectInfo::reference)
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
