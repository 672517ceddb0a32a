// The time budget's cost model: each rung's measured GPU time per scene, and the rungs a
// budget leaves.
#include "core/clock.h"
#include "renderer.h"

#include "core/cancel.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <iomanip>
#include <array>
#include <bit>
#include <cstdio>
#include <cstring>
#include <glm/gtc/packing.hpp>

#include "camera.h"
#include "core/effect_param.h"
#include "core/memory_budget.h"
#include "device_resources.h"
#include "graph_pool.h"
#include "output_decoder.h"
#include "render_frame.h"
#include "shared_structs.h"
#include "studio.h"
#include "vk/pipeline.h"

namespace showroom {


std::optional<double> Renderer::rung_cost(const GpuScene& gpu, const std::string& effect, const std::string& rung,
                                          uint64_t pixels) const {
  auto scaled = [&](const std::map<uint64_t, double>& by_size) -> std::optional<double> {
    // The nearest size measured, by ratio; NaN marks a calibration that found the rung not called for.
    auto best = by_size.end();
    for (auto it = by_size.begin(); it != by_size.end(); ++it)
      if (!std::isnan(it->second) &&
          (best == by_size.end() || std::abs(std::log(double(it->first) / pixels)) < std::abs(std::log(double(best->first) / pixels))))
        best = it;
    if (best == by_size.end()) return std::nullopt;
    return best->second * double(pixels) / double(best->first);
  };
  if (auto it = costs_.find({gpu.uid(), effect, rung}); it != costs_.end())
    if (auto c = scaled(it->second)) return c;
  for (auto& [key, by_size] : costs_)
    if (std::get<1>(key) == effect && std::get<2>(key) == rung)
      if (auto c = scaled(by_size)) return c;
  return std::nullopt;
}

void Renderer::record_costs(const GpuScene& gpu, const RenderResult& r) {
  if (r.samples > 1) return;  // its passes' times sum over the samples: not one frame's cost
  uint64_t pixels = uint64_t(r.width) * r.height;
  for (auto& run : r.effects) {
    if (!run.added) continue;
    bool ran = false;
    double ms = effects::effect_gpu_ms(r.passes, effect_info(run.name), &ran);
    if (!ran) continue;  // culled: nothing measured
    double& slot = costs_[{gpu.uid(), run.name, run.rung}][pixels];
    slot = slot > 0 ? 0.5 * slot + 0.5 * ms : ms;  // a running average: frames vary
  }
}

FrameSettings Renderer::apply_budget(const GpuScene& gpu, const FrameSettings& params) {
  FrameSettings out = params;
  out.budget_ms.reset();
  if (!params.budget_ms) return out;
  uint64_t pixels = uint64_t(params.width) * params.height;
  double left = *params.budget_ms;
  std::ostringstream budget;
  budget << "budget_ms=" << *params.budget_ms;
  for (auto& e : effects_) {
    const effects::EffectInfo& info = e->info();
    auto named = params.effects.find(info.name);
    if (named != params.effects.end() && (!named->second.enabled || !named->second.rung.empty())) continue;  // the request's
    if (info.presets.empty()) continue;  // on only by name (the none effect)
    const effects::Rung* pick = nullptr;
    double pick_ms = 0, cheapest = -1;
    std::string cheapest_name;
    for (auto& rung : info.rungs) {
      if (e->has_host_stage(rung)) continue;  // CPU references are not GPU time
      if (e->frame_samples(rung, params) > 1) continue;  // whole frames again (aa's samples): not one frame's cost
      auto cost = rung_cost(gpu, info.name, rung.name, pixels);
      const auto known = costs_.find({gpu.uid(), info.name, rung.name});
      if (!cost && known != costs_.end() && known->second.count(pixels) && std::isnan(known->second.at(pixels))) continue;  // not called for
      if (!cost) {
        // Never measured on this device: one small frame of it (128 pixels high), then scaled.
        FrameSettings cal = params;
        cal.budget_ms.reset();
        cal.height = std::min<uint32_t>(params.height, 128);
        cal.width = std::max<uint32_t>(1, uint32_t(uint64_t(params.width) * cal.height / std::max<uint32_t>(1, params.height)));
        cal.quality = Quality::off;
        cal.effects = {{info.name, {true, rung.name, named == params.effects.end() ? std::map<std::string, double>{} : named->second.params, ""}}};
        cal.outputs = {info.output ? *info.output : Output::color};
        // What acts on the display image (fxaa) is measured on one.
        cal.color = info.display_output ? ColorEncoding::display : ColorEncoding::linear_hdr;
        cal.format = info.display_output ? ImageFormat::png : ImageFormat::exr;
        cal.effects_apart = true;  // its own passes, which record_costs reads (a real frame may fold it into the lighting)
        render(gpu, cal);
        cost = rung_cost(gpu, info.name, rung.name, pixels);
        if (!cost) {  // not called for in this scene: nothing to measure, and not measured again
          costs_[{gpu.uid(), info.name, rung.name}][pixels] = std::nan("");  // a real frame's measure replaces it
          continue;
        }
      }
      if (cheapest < 0 || *cost < cheapest) cheapest = *cost, cheapest_name = rung.name;
      // Rungs are listed from the lowest quality to the highest: the last that fits is the best.
      if (*cost <= left) pick = &rung, pick_ms = *cost;
    }
    EffectSettings& s = out.effects[info.name];
    std::ostringstream why;
    if (pick) {
      s.rung = pick->name;
      why << budget.str() << " picks " << pick->name << " (about " << std::fixed << std::setprecision(2) << pick_ms << " ms of "
          << left << " left, measured on this device)";
      left -= pick_ms;
    } else if (cheapest >= 0) {
      s.enabled = false;
      why << "off: no rung fits " << budget.str() << " (the cheapest, " << cheapest_name << ", takes about " << std::fixed
          << std::setprecision(2) << cheapest << " ms)";
    } else {
      continue;  // nothing measurable: the quality preset stands
    }
    s.why = why.str();
  }
  return out;
}

}  // namespace showroom
