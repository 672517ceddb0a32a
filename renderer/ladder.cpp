// The ladder (core/ladder.h): every rung of an effect and its reference on one frame.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/image_metrics.h"
#include "core/memory_budget.h"
#include "ladder_run.h"
#include "renderer.h"

namespace showroom {

namespace {
double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// The values compared: a scalar output as it is, colour as its linear luminance (Rec. 709).
std::vector<float> measured(const OutputLayer& layer) {
  size_t nc = layer.channels.size();
  if (nc == 1) return layer.data;
  std::vector<float> out(layer.data.size() / nc);
  for (size_t i = 0; i < out.size(); ++i)
    out[i] = 0.2126f * layer.data[i * nc] + 0.7152f * layer.data[i * nc + 1] + 0.0722f * layer.data[i * nc + 2];
  return out;
}
// The display image's linear luminance: its sRGB bytes decoded.
std::vector<float> display_luminance(const RenderResult& r) {
  auto linear = [](uint8_t b) {
    float c = b / 255.0f;
    return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
  };
  std::vector<float> out(r.rgba8.size() / 4);
  for (size_t i = 0; i < out.size(); ++i)
    out[i] = 0.2126f * linear(r.rgba8[i * 4]) + 0.7152f * linear(r.rgba8[i * 4 + 1]) + 0.0722f * linear(r.rgba8[i * 4 + 2]);
  return out;
}
}  // namespace

uint64_t estimate_ladder_bytes(const FrameSettings& base, Output measured, size_t rungs) {
  FrameSettings f = base;
  f.outputs = {measured, Output::depth};
  f.format = ImageFormat::exr;
  // The reference's frame and a rung's at once, then per pixel the truth, the mask and each
  // rung's error map, kept for the answer.
  uint64_t pixels = uint64_t(base.width) * uint64_t(base.height);
  uint64_t frames = mul_sat(2, estimate_frame_bytes(f)), kept = mul_sat(pixels, 4 * (uint64_t(rungs) + 3));
  return frames > UINT64_MAX - kept ? UINT64_MAX : frames + kept;
}

LadderRun::LadderRun(const Renderer& renderer, const FrameSettings& base, const std::string& effect, uint32_t frames)
    : info_(&renderer.effect_info(effect)), frames_(frames) {
  const effects::EffectInfo& info = *info_;
  if (!info.output) throw invalid_input("effect " + effect + " has no output of its own to measure");
  if (!info.rung(info.reference)) throw invalid_input("effect " + effect + " has no reference rung to measure against");
  if (frames < 1 || frames > kMaxLadderFrames)
    throw invalid_input("frames must be from 1 to " + std::to_string(kMaxLadderFrames) + ", got " + std::to_string(frames));
  f_ = base;
  f_.outputs = {*info.output, Output::depth};
  f_.color = info.display_output ? ColorEncoding::display : ColorEncoding::linear_hdr;
  f_.format = ImageFormat::exr;
  out_.effect = effect;
  out_.output = std::string(to_string(*info.output)) + (info.display_output ? " (display)" : "");
  out_.reference_rung = info.reference;
  out_.width = f_.width;
  out_.height = f_.height;
  out_.frames = frames;
  f_.effects[effect].enabled = true;
  f_.effects[effect].rung = info.reference;
  // A reference that is one of the effect's models rather than ground truth computed another way
  // (specular's ggx) is timed as a rung too, at no error: the chart shows what it costs.
  reference_is_model_ = info.reference != "reference";
  total_ = info.rungs.size() + reference_is_model_;  // every rung, the reference among them
}

void LadderRun::skip_reference() {
  // The reference is measured as a rung only when it is one of the effect's models.
  const auto& rungs = info_->rungs;
  while (rung_ < rungs.size() && rungs[rung_].name == info_->reference && !reference_is_model_) ++rung_;
}

LadderRun::Next LadderRun::next() const {
  switch (phase_) {
    case Phase::tracing: return Next::trace;
    case Phase::done: return Next::done;
    default: return Next::render;
  }
}

std::vector<float> LadderRun::values(const RenderResult& r) const {
  return info_->display_output ? display_luminance(r) : measured(*r.layer(*info_->output));
}

void LadderRun::trace() {
  host_.trace();
  phase_ = Phase::traced;
}

void LadderRun::reference_frame(Renderer& renderer, const GpuScene& gpu, const LadderProgress& progress, Renderer::HostStages host) {
  auto t = Clock::now();
  RenderResult ref = renderer.render(gpu, f_, host);
  reference_work_ms_ += ms_since(t);
  out_.reference_ms = reference_work_ms_;
  if (progress) progress({info_->reference, nullptr, ++done_, total_, since_start()});
  truth_ = values(ref);
  const std::vector<float>& depth = ref.layer(Output::depth)->data;
  // Where the effect applies: pixels with geometry, or every pixel for one measured as seen (an
  // edge pixel whose centre is background is still an aliased pixel).
  mask_.assign(depth.size(), false);
  for (size_t i = 0; i < depth.size(); ++i) out_.pixels += (mask_[i] = info_->display_output || depth[i] > 0.0f);
  phase_ = Phase::rungs;
  rung_ = 0;
  frame_ = 0;
}

void LadderRun::step(Renderer& renderer, const GpuScene& gpu, const LadderProgress& progress) {
  const effects::EffectInfo& info = *info_;
  if (phase_ == Phase::reference) {
    // The reference's G-buffer, and what its CPU rays will trace: on a worker when it has any.
    auto t = Clock::now();
    host_.traces = renderer.host_traces(gpu, f_);
    reference_work_ms_ += ms_since(t);
    if (host_.pending()) {
      phase_ = Phase::tracing;
      return;
    }
    return reference_frame(renderer, gpu, progress, Renderer::HostStages::staged);
  }
  if (phase_ == Phase::tracing) trace();  // a caller without a worker
  if (phase_ == Phase::traced) {
    auto t = Clock::now();
    host_.stage();
    reference_work_ms_ += host_.trace_ms + ms_since(t);
    host_.trace_ms = 0;
    return reference_frame(renderer, gpu, progress, Renderer::HostStages::staged);
  }
  if (phase_ != Phase::rungs) return;
  skip_reference();
  if (rung_ == info.rungs.size()) {
    phase_ = Phase::done;
    return;
  }
  const effects::Rung& rung = info.rungs[rung_];
  f_.effects[out_.effect].rung = rung.name;
  RenderResult r = renderer.render(gpu, f_);
  // The first frame of a rung makes pipelines and memory: not counted.
  if (frame_++ > 0) ms_.push_back(effects::effect_gpu_ms(r.passes, info));
  if (frame_ < frames_ + 1) return;
  LadderRung lr;
  lr.rung = rung.name;
  lr.median_ms = median_of(ms_);
  lr.min_ms = *std::min_element(ms_.begin(), ms_.end());
  lr.max_ms = *std::max_element(ms_.begin(), ms_.end());
  lr.error = compare_images(values(r), truth_, mask_, f_.width, f_.height, &lr.abs_error);
  out_.rungs.push_back(std::move(lr));
  ms_.clear();
  frame_ = 0;
  ++rung_;
  if (progress) progress({rung.name, &out_.rungs.back(), ++done_, total_, since_start()});
  skip_reference();
  if (rung_ == info.rungs.size()) phase_ = Phase::done;
}

LadderResult Renderer::ladder(const GpuScene& gpu, const FrameSettings& base, const std::string& effect, uint32_t frames,
                             const LadderProgress& progress) {
  LadderRun run(*this, base, effect, frames);
  for (LadderRun::Next n; (n = run.next()) != LadderRun::Next::done;)
    if (n == LadderRun::Next::trace) run.trace();
    else run.step(*this, gpu, progress);
  return run.take();
}

}  // namespace showroom
