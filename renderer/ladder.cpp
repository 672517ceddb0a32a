// The ladder (core/ladder.h): every rung of an effect and its reference on one frame.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/image_metrics.h"
#include "core/srgb.h"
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
  const auto& linear = srgb8_to_linear();
  std::vector<float> out(r.rgba8.size() / 4);
  for (size_t i = 0; i < out.size(); ++i)
    out[i] = 0.2126f * linear[r.rgba8[i * 4]] + 0.7152f * linear[r.rgba8[i * 4 + 1]] + 0.0722f * linear[r.rgba8[i * 4 + 2]];
  return out;
}

// b x b block means of the masked pixels of a w x h image (a block with fewer than half its pixels
// masked is out of the mask): where a path-traced truth's noise averages down by b.
struct Blocks {
  uint32_t w, h;
  std::vector<float> v;
  std::vector<bool> mask;
};
Blocks block_means(const std::vector<float>& img, const std::vector<bool>& mask, uint32_t w, uint32_t h, uint32_t b) {
  Blocks out{(w + b - 1) / b, (h + b - 1) / b, {}, {}};
  out.v.assign(size_t(out.w) * out.h, 0.0f);
  out.mask.assign(out.v.size(), false);
  std::vector<uint32_t> n(out.v.size(), 0), all(out.v.size(), 0);
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      size_t k = size_t(y / b) * out.w + x / b, i = size_t(y) * w + x;
      ++all[k];
      if (mask[i]) out.v[k] += img[i], ++n[k];
    }
  for (size_t k = 0; k < out.v.size(); ++k) {
    out.mask[k] = 2 * n[k] >= all[k] && n[k] > 0;
    out.v[k] = n[k] ? out.v[k] / float(n[k]) : 0.0f;
  }
  return out;
}

// The quality levels a quality ladder measures (reference is the truth's).
constexpr Quality kLadderLevels[] = {Quality::off, Quality::draft, Quality::balanced, Quality::high};

// The quality levels as the rungs of one ladder: their whole frames, every pass counted.
effects::EffectInfo quality_levels() {
  effects::EffectInfo q;
  q.name = kQualityLadder;
  q.help = "the quality levels as whole frames";
  q.stage = effects::Stage::post;
  for (Quality l : kLadderLevels)
    q.rungs.push_back({to_string(l), std::string("quality=") + to_string(l), {}});
  q.output = Output::color;
  q.reference = "";
  q.measured_passes = {"*"};
  q.light_transport = true;
  return q;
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

LadderRun::LadderRun(const Renderer& renderer, const FrameSettings& base, const std::string& effect, uint32_t frames,
                     LadderTruth truth)
    : quality_info_(quality_levels()),
      info_(effect == kQualityLadder ? &quality_info_ : &renderer.effect_info(effect)),
      frames_(frames) {
  const effects::EffectInfo& info = *info_;
  truth_kind_ = truth != LadderTruth::automatic ? truth : info.light_transport ? LadderTruth::path : LadderTruth::model;
  if (info_ == &quality_info_ && !against_path()) throw invalid_input("the quality ladder is measured against truth=path or direct");
  if (!against_path()) {
    if (!info.output) throw invalid_input("effect " + effect + " has no output of its own to measure");
    if (!info.rung(info.reference)) throw invalid_input("effect " + effect + " has no reference rung to measure against");
  }
  if (frames < 1 || frames > kMaxLadderFrames)
    throw invalid_input("frames must be from 1 to " + std::to_string(kMaxLadderFrames) + ", got " + std::to_string(frames));
  f_ = base;
  f_.format = ImageFormat::exr;
  out_.effect = effect;
  out_.truth = to_string(truth_kind_);
  out_.width = f_.width;
  out_.height = f_.height;
  out_.frames = frames;
  if (against_path()) {
    // Every rung's frame as shown (tone-mapped, decoded to linear luminance) beside the path-traced
    // one: in linear HDR one firefly of a caustic (2638 against a mean of 0.3 at 1024x768) made
    // every rung's RMSE the same. Effects that are not light transport (bloom, glow, aa, the path
    // tracer itself) are off in both, the measured one aside.
    f_.outputs = {Output::color, Output::depth};
    f_.color = ColorEncoding::display;
    display_ = true;
    for (const effects::EffectInfo* e : renderer.effect_infos())
      if (!e->light_transport && e->name != effect) f_.effects[e->name] = EffectSettings{false, "", {}, ""};
    truth_settings_ = f_;
    truth_settings_.effects["pathtrace"] = EffectSettings{true, truth_kind_ == LadderTruth::direct ? "direct" : "path", {}, ""};
    if (auto p = base.effects.find("pathtrace"); p != base.effects.end()) truth_settings_.effects["pathtrace"].params = p->second.params;
    // The truth may trace 4 times a render's path vertices (a batch job's, on the CPU worker), and
    // the errors are taken on b x b block means, b = the shorter side / 192 (4 at 1024x768): the
    // truth's noise, which would otherwise weigh the same on every rung, averages down by b.
    truth_settings_.effects["pathtrace"].params["vertex_budget"] = double(uint64_t(1) << 29);
    if (truth_kind_ == LadderTruth::direct) truth_settings_.effects["pathtrace"].params["bounces"] = 0;  // whatever the request's
    block_ = std::max(1u, std::min(f_.width, f_.height) / 192);
    out_.block = block_;
    out_.output = "color";
    out_.reference_rung = std::string("pathtrace:") + (truth_kind_ == LadderTruth::direct ? "direct" : "path");
    total_ = info.rungs.size() + 1;  // every rung, and the truth
    return;
  }
  f_.outputs = {*info.output, Output::depth};
  f_.color = info.display_output ? ColorEncoding::display : ColorEncoding::linear_hdr;
  display_ = info.display_output;
  out_.output = std::string(to_string(*info.output)) + (info.display_output ? " (display)" : "");
  out_.reference_rung = info.reference;
  f_.effects[effect].enabled = true;
  f_.effects[effect].rung = info.reference;
  truth_settings_ = f_;
  // A reference that is one of the effect's models rather than ground truth computed another way
  // (specular's ggx) is timed as a rung too, at no error: the chart shows what it costs.
  reference_is_model_ = info.reference != "reference";
  total_ = info.rungs.size() + reference_is_model_;  // every rung, the reference among them
}

FrameSettings LadderRun::rung_settings(const effects::Rung& rung) const {
  FrameSettings f = f_;
  if (info_ == &quality_info_) {
    for (Quality l : kLadderLevels)
      if (rung.name == to_string(l)) f.quality = l;
    for (auto& [name, e] : f.effects)
      if (e.enabled) e.rung.clear();  // the level's own rungs (parameters kept); the off ones stay off
    return f;
  }
  f.effects[out_.effect].enabled = true;
  f.effects[out_.effect].rung = rung.name;
  f.effects_apart = true;  // the rung's cost is its own passes' (the quality levels' is the whole frame, as run)
  return f;
}

void LadderRun::skip_reference() {
  // The reference is measured as a rung only when it is one of the effect's models, or when the
  // truth is path traced (then the effect's own reference is one more approximation).
  if (against_path()) return;
  const auto& rungs = info_->rungs;
  while (rung_ < rungs.size() && rungs[rung_].name == info_->reference && !reference_is_model_) ++rung_;
}

LadderRun::Next LadderRun::next() const {
  switch (phase_) {
    case Phase::tracing:
    case Phase::rung_tracing: return Next::trace;
    case Phase::done: return Next::done;
    default: return Next::render;
  }
}

std::vector<float> LadderRun::values(const RenderResult& r) const {
  return display_ ? display_luminance(r) : measured(*r.layer(*info_->output));
}

void LadderRun::trace() {
  host_.trace();
  phase_ = phase_ == Phase::rung_tracing ? Phase::rung_traced : Phase::traced;
}

void LadderRun::reference_frame(Renderer& renderer, const GpuScene& gpu, const LadderProgress& progress, Renderer::HostStages host) {
  auto t = Clock::now();
  RenderResult ref = renderer.render(gpu, truth_settings_, host);
  reference_work_ms_ += ms_since(t);
  out_.reference_ms = reference_work_ms_;
  if (progress) progress({out_.reference_rung, nullptr, ++done_, total_, since_start()});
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

void LadderRun::rung_measured(const RenderResult& r, const LadderProgress& progress) {
  const effects::Rung& rung = info_->rungs[rung_];
  LadderRung lr;
  lr.rung = rung.name;
  lr.median_ms = median_of(ms_);
  lr.min_ms = *std::min_element(ms_.begin(), ms_.end());
  lr.max_ms = *std::max_element(ms_.begin(), ms_.end());
  lr.cpu_median_ms = median_of(cpu_ms_);
  std::vector<float> v = values(r);
  if (block_ > 1) {  // on block means, the heat map drawn at full size
    Blocks a = block_means(v, mask_, f_.width, f_.height, block_), t = block_means(truth_, mask_, f_.width, f_.height, block_);
    std::vector<float> err;
    lr.error = compare_images(a.v, t.v, a.mask, a.w, a.h, &err);
    lr.abs_error.assign(size_t(f_.width) * f_.height, 0.0f);
    for (uint32_t y = 0; y < f_.height; ++y)
      for (uint32_t x = 0; x < f_.width; ++x)
        if (mask_[size_t(y) * f_.width + x]) lr.abs_error[size_t(y) * f_.width + x] = err[size_t(y / block_) * a.w + x / block_];
  } else {
    lr.error = compare_images(v, truth_, mask_, f_.width, f_.height, &lr.abs_error);
  }
  double sum = 0, sum_truth = 0;
  for (size_t i = 0; i < v.size(); ++i)
    if (mask_[i]) sum += v[i], sum_truth += truth_[i];
  lr.error.mean = sum_truth > 0 ? sum / sum_truth - 1.0 : 0.0;
  out_.rungs.push_back(std::move(lr));
  ms_.clear();
  cpu_ms_.clear();
  frame_ = 0;
  ++rung_;
  if (progress) progress({rung.name, &out_.rungs.back(), ++done_, total_, since_start()});
  skip_reference();
  if (rung_ == info_->rungs.size()) {
    phase_ = Phase::done;
    // A rung no cheaper than another and no more accurate does not pay for itself.
    auto& rs = out_.rungs;
    for (size_t i = 0; i < rs.size(); ++i) {
      const LadderRung* best = nullptr;
      for (size_t j = 0; j < rs.size(); ++j) {
        if (j == i || !(rs[j].error.rmse <= rs[i].error.rmse)) continue;
        if (rs[j].median_ms < rs[i].median_ms || (rs[j].median_ms == rs[i].median_ms && j < i))
          if (!best || rs[j].median_ms < best->median_ms) best = &rs[j];
      }
      if (best) rs[i].dominated_by = best->rung;
    }
  }
}

void LadderRun::measure(const std::vector<PassTiming>& passes, bool with_cpu) {
  const double all = effects::effect_gpu_ms(passes, *info_, nullptr, with_cpu);
  ms_.push_back(all);
  cpu_ms_.push_back(with_cpu ? all - effects::effect_gpu_ms(passes, *info_, nullptr, false) : 0.0);
}

void LadderRun::step(Renderer& renderer, const GpuScene& gpu, const LadderProgress& progress) {
  const effects::EffectInfo& info = *info_;
  if (phase_ == Phase::reference) {
    // The reference's G-buffer, and what its CPU rays will trace: on a worker when it has any.
    auto t = Clock::now();
    host_.traces = renderer.host_traces(gpu, truth_settings_);
    reference_work_ms_ += ms_since(t);
    if (host_.pending()) {
      phase_ = Phase::tracing;
      return;
    }
    return reference_frame(renderer, gpu, progress, Renderer::HostStages::staged);
  }
  if (phase_ == Phase::tracing || phase_ == Phase::rung_tracing) trace();  // a caller without a worker
  if (phase_ == Phase::traced) {
    auto t = Clock::now();
    host_.stage();
    reference_work_ms_ += host_.trace_ms + ms_since(t);
    host_.trace_ms = 0;
    return reference_frame(renderer, gpu, progress, Renderer::HostStages::staged);
  }
  if (phase_ == Phase::rung_traced) {  // a rung that traces on the CPU: its one frame
    phase_ = Phase::rungs;  // the next rung starts over (it may trace, or not)
    host_.stage();
    host_.trace_ms = 0;
    RenderResult r = renderer.render(gpu, rung_settings(info.rungs[rung_]), Renderer::HostStages::staged);
    measure(r.passes, true);
    return rung_measured(r, progress);
  }
  if (phase_ != Phase::rungs) return;
  skip_reference();
  if (rung_ == info.rungs.size()) {
    phase_ = Phase::done;
    return;
  }
  const FrameSettings f = rung_settings(info.rungs[rung_]);
  if (against_path() && frame_ == 0) {
    // A rung with CPU stages is traced on a worker and measured in one frame, its wall time counted.
    host_.traces = renderer.host_traces(gpu, f);
    if (host_.pending()) {
      phase_ = Phase::rung_tracing;
      return;
    }
  }
  RenderResult r = renderer.render(gpu, f);
  // The first frame of a rung makes pipelines and memory: not counted.
  if (frame_++ > 0) measure(r.passes, against_path());
  if (frame_ < frames_ + 1) return;
  rung_measured(r, progress);
}

LadderResult Renderer::ladder(const GpuScene& gpu, const FrameSettings& base, const std::string& effect, uint32_t frames,
                             LadderTruth truth, const LadderProgress& progress) {
  LadderRun run(*this, base, effect, frames, truth);
  for (LadderRun::Next n; (n = run.next()) != LadderRun::Next::done;)
    if (n == LadderRun::Next::trace) run.trace();
    else run.step(*this, gpu, progress);
  return run.take();
}

}  // namespace showroom
