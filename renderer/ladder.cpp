// The ladder (core/ladder.h): every rung of an effect and its reference on one frame.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/image_metrics.h"
#include "core/memory_budget.h"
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

LadderResult Renderer::ladder(const GpuScene& gpu, const FrameSettings& base, const std::string& effect, uint32_t frames,
                             const LadderProgress& progress) {
  const effects::EffectInfo& info = effects::find_effect(effects_, effect).info();
  if (!info.output) throw invalid_input("effect " + effect + " has no output of its own to measure");
  if (!info.rung(info.reference)) throw invalid_input("effect " + effect + " has no reference rung to measure against");
  if (frames < 1 || frames > kMaxLadderFrames)
    throw invalid_input("frames must be from 1 to " + std::to_string(kMaxLadderFrames) + ", got " + std::to_string(frames));

  FrameSettings f = base;
  f.outputs = {*info.output, Output::depth};
  f.color = info.display_output ? ColorEncoding::display : ColorEncoding::linear_hdr;
  f.format = ImageFormat::exr;
  LadderResult out;
  out.effect = effect;
  out.output = std::string(to_string(*info.output)) + (info.display_output ? " (display)" : "");
  out.reference_rung = info.reference;
  out.width = f.width;
  out.height = f.height;
  out.frames = frames;

  f.effects[effect].enabled = true;
  f.effects[effect].rung = info.reference;
  auto t = std::chrono::steady_clock::now();
  auto since = [t] { return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count(); };
  // A reference that is one of the effect's models rather than ground truth computed another way
  // (specular's ggx) is timed as a rung too, at no error: the chart shows what it costs.
  const bool reference_is_model = info.reference != "reference";
  size_t total = info.rungs.size() + reference_is_model, done = 0;  // every rung, the reference among them
  RenderResult ref = render(gpu, f);
  out.reference_ms = since();
  if (progress) progress({info.reference, nullptr, ++done, total, since()});
  auto values = [&](const RenderResult& r) { return info.display_output ? display_luminance(r) : measured(*r.layer(*info.output)); };
  const std::vector<float> truth = values(ref);
  const std::vector<float>& depth = ref.layer(Output::depth)->data;
  // Where the effect applies: pixels with geometry, or every pixel for one measured as seen (an
  // edge pixel whose centre is background is still an aliased pixel).
  std::vector<bool> mask(depth.size());
  for (size_t i = 0; i < depth.size(); ++i) out.pixels += (mask[i] = info.display_output || depth[i] > 0.0f);

  for (auto& rung : info.rungs) {
    if (rung.name == info.reference && !reference_is_model) continue;
    f.effects[effect].rung = rung.name;
    std::vector<double> ms;
    RenderResult r;
    for (uint32_t k = 0; k < frames + 1; ++k) {  // the first frame makes pipelines and memory: not counted
      r = render(gpu, f);
      if (k == 0) continue;
      ms.push_back(effects::effect_gpu_ms(r.passes, info));
    }
    LadderRung lr;
    lr.rung = rung.name;
    lr.median_ms = median_of(ms);
    lr.min_ms = *std::min_element(ms.begin(), ms.end());
    lr.max_ms = *std::max_element(ms.begin(), ms.end());
    lr.error = compare_images(values(r), truth, mask, f.width, f.height, &lr.abs_error);
    out.rungs.push_back(std::move(lr));
    if (progress) progress({rung.name, &out.rungs.back(), ++done, total, since()});
  }
  return out;
}

}  // namespace showroom
