// Frames of several samples (aa's jittered renders, the path tracer's accumulation) and the
// stream's refinement, which adds samples while a view rests.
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


std::optional<Renderer::Sampled> Renderer::begin_sampled(const GpuScene& gpu, const FrameSettings& requested,
                                                         const std::string& history) {
  effects::validate(effects_, requested);
  FrameSettings params = apply_budget(gpu, requested);
  auto [samples, sampler] = frame_samples(params);
  if (samples <= 1 || has_host_stages(params)) return std::nullopt;
  params.render_scale = 1.0f;  // the sums are full-size
  Sampled s;
  s.acc.history = history;
  s.acc.settings = params;
  s.count = samples;
  s.sampler = sampler;
  return s;
}

std::optional<RenderResult> Renderer::render_sampled(const GpuScene& gpu, Sampled& s) {
  std::optional<RenderResult> r = add_sample(gpu, s.acc, s.count, *s.sampler);
  if (r) end_refinement(s.acc);
  return r;
}

RenderResult Renderer::render_sample(const GpuScene& gpu, const FrameSettings& params, const passes::FrameSetup::Sample& s) {
  cancellation_point();  // a render of the frame is the slice a cancelled job finishes
  auto t0 = Clock::now();
  Frame fr;
  prepare_frame(fr, gpu, params, false, s);
  FrameGraph& g = *fr.graph;
  // One readback buffer for every distinct output image, each at its own offset.
  ReadbackPlan readback = plan_readback(g, fr.sources);
  if (readback_.size() < readback.total)
    readback_ = vk::Buffer(dev_->context(), std::max<VkDeviceSize>(readback.total, 1), VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  auto t_submit = Clock::now();
  std::vector<PassTiming> passes =
      run_frame(fr, [&](VkCommandBuffer cmd) { record_readback(cmd, g, readback, readback_); });
  count_nonfinite_images(fr);
  RenderResult r;
  r.submit_ms = ms_since(t_submit);
  auto t_convert = Clock::now();
  r.format = params.format;
  r.width = uint32_t(params.width);
  r.height = uint32_t(params.height);
  r.render_scale = float(g.width()) / float(std::max(1u, r.width));
  r.compile_ms = fr.compile_ms;
  r.transient_bytes = g.transient_bytes();
  r.unaliased_bytes = g.unaliased_bytes();
  r.passes = std::move(passes);
  r.samples = s.count;
  r.effects = fr.effects;
  DecodedOutputs d = decode_outputs(g, readback, static_cast<const uint8_t*>(readback_.mapped()), params.outputs,
                                    fr.sources, params.color);
  r.rgba8 = std::move(d.rgba8);
  r.layers = std::move(d.layers);
  r.convert_ms = ms_since(t_convert);
  r.wall_ms = ms_since(t0);
  return r;
}


std::optional<RenderResult> Renderer::add_sample(const GpuScene& gpu, Refinement& acc, uint32_t count,
                                                 const effects::Effect& sampler) {
  const FrameSettings& params = acc.settings;
  uint32_t k = acc.samples;
  bool resolve = k + 1 >= count;
  if (k == 0) {
    acc.centre.clear();
    acc.passes.clear();
    acc.wall_ms = 0.0;
  }
  // Sample 0 reads the outputs other than colour (at the pixel centre); every later one the
  // averaged outputs; the last, the colour it resolves too.
  FrameSettings s = params;
  s.outputs.clear();
  for (Output o : params.outputs)
    if (k == 0 ? (o != Output::color || resolve) : ((resolve && o == Output::color) || averaged(o))) s.outputs.push_back(o);
  RenderResult r = render_sample(gpu, s, {k, count, sampler.sample_jitter(k), resolve, acc.history});
  acc.samples = k + 1;
  acc.wall_ms += r.wall_ms;
  for (auto& p : r.passes) {
    auto it = std::find_if(acc.passes.begin(), acc.passes.end(), [&](auto& q) { return q.name == p.name; });
    if (it == acc.passes.end()) acc.passes.push_back(p);
    else it->gpu_ms += p.gpu_ms;
  }
  if (k == 0 && !resolve) acc.centre = std::move(r.layers);
  if (k > 0)  // the averaged outputs' sums (acc.centre holds sample 0's values, then the sums)
    for (auto& l : r.layers) {
      if (!averaged(l.output)) continue;
      for (auto& c : acc.centre)
        if (c.output == l.output && c.data.size() == l.data.size())
          for (size_t i = 0; i < l.data.size(); ++i) c.data[i] += l.data[i];
    }
  if (!resolve) return std::nullopt;
  // Every output in request order: the colour from this render, the averaged ones from their
  // sums, the others from sample 0.
  std::vector<OutputLayer> layers;
  for (Output o : params.outputs) {
    if (o == Output::color || k == 0) {
      for (auto& l : r.layers)
        if (l.output == o) layers.push_back(std::move(l));
      continue;
    }
    for (auto& l : acc.centre) {
      if (l.output != o) continue;
      layers.push_back(l);  // copied: a refinement's later frames need them again
      if (!averaged(o)) continue;
      std::vector<float>& d = layers.back().data;
      for (float& x : d) x /= float(acc.samples);
      size_t nc = layers.back().channels.size();
      if (o == Output::normal && nc >= 3)  // a mean of unit vectors is shorter: renormalized
        for (size_t i = 0; i + nc <= d.size(); i += nc) {
          float len = std::sqrt(d[i] * d[i] + d[i + 1] * d[i + 1] + d[i + 2] * d[i + 2]);
          if (len > 1e-6f)
            for (size_t c = 0; c < 3; ++c) d[i + c] /= len;
        }
    }
  }
  r.layers = std::move(layers);
  r.passes = acc.passes;
  r.samples = acc.samples;
  r.wall_ms = acc.wall_ms;
  return r;
}

std::optional<FrameSettings> Renderer::with_samples(const FrameSettings& params, uint32_t count) const {
  for (auto& e : effects_)
    for (auto& rung : e->info().rungs) {
      uint32_t n = 1;
      try {
        n = e->frame_samples(rung, params);
      } catch (const RenderError&) {
        continue;  // too many pixel samples at this size
      }
      if (n != count) continue;
      FrameSettings s = params;
      EffectSettings& es = s.effects[e->info().name];
      es.enabled = true;
      es.rung = rung.name;
      return s;
    }
  return std::nullopt;
}

namespace {
// Only the colour accumulates across samples or frames; the other outputs are read at the pixel
// centre (refine_limit, accumulated_bytes).
bool has_color(const FrameSettings& params) {
  return std::find(params.outputs.begin(), params.outputs.end(), Output::color) != params.outputs.end();
}
}  // namespace

uint32_t Renderer::refine_limit(const FrameSettings& params, uint32_t cap) const {
  if (!has_color(params)) return 1;
  if (frame_samples(params).first > 1) return 1;
  for (auto& e : effects_) {
    std::string why;
    const effects::Rung* rung = effects::chosen_rung(e->info(), params, &why);
    if (rung && e->has_host_stage(*rung)) return 1;
  }
  uint32_t best = 1;
  for (uint32_t n = 4; n <= cap; n *= 4)
    if (with_samples(params, n)) best = n;
  return best;
}

std::optional<RenderResult> Renderer::refine(const GpuScene& gpu, const FrameSettings& requested, Refinement& acc,
                                             uint32_t count) {
  if (acc.history.empty()) throw std::logic_error("a Refinement needs a history name of its own");
  if (acc.samples == 0) {
    effects::validate(effects_, requested);
    // The rungs are chosen once, at sample 0: costs measured meanwhile do not change them midway.
    acc.settings = apply_budget(gpu, requested);
  }
  std::optional<FrameSettings> s = with_samples(acc.settings, count);
  if (!s || acc.samples >= count) throw invalid_input("no rung renders " + std::to_string(count) + " samples");
  const effects::Effect* sampler = frame_samples(*s).second;
  FrameSettings view = acc.settings;
  acc.settings = *s;  // the rung of `count` samples: what the frame's effect report names
  std::optional<RenderResult> r = add_sample(gpu, acc, count, *sampler);
  acc.settings = view;
  return r;
}

uint64_t Renderer::accumulated_bytes(const FrameSettings& params) const {
  if (!has_color(params)) return 0;  // a frame of AOVs alone traces nothing
  uint64_t per_pixel = 0;
  for (auto& e : effects_) {
    std::string why;
    if (const effects::Rung* rung = effects::chosen_rung(e->info(), params, &why)) per_pixel += e->accumulated_bytes_per_pixel(*rung);
  }
  return mul_sat(uint64_t(params.width) * uint64_t(params.height), per_pixel);
}

void Renderer::end_refinement(Refinement& acc) {
  dev_->graph_pool().drop_histories_ending(acc.history);
  if (!acc.history.empty())
    for (auto& e : effects_) e->drop_accumulated(acc.history);
  acc.samples = 0;
  acc.centre.clear();
}


}  // namespace showroom
