#pragma once
// A ladder (core/ladder.h) measured a slice at a time, so that a scheduler can put other jobs
// between its frames (server/render_queue.h: a ladder is a sequence of batch jobs). A slice is one
// render of the frame: the reference's G-buffer, then the reference frame, then each rung's frames
// one by one. A reference traced on the CPU is a slice of its own, for any thread: trace() runs it
// on a worker beside the render thread, which takes other jobs meanwhile. Against a path-traced
// truth (LadderTruth) the truth is that reference, and a rung that itself traces on the CPU (ao's
// reference) is traced the same way and measured in one frame.
#include <chrono>
#include <exception>
#include <vector>

#include "core/clock.h"
#include "core/ladder.h"
#include "renderer.h"

namespace showroom {

class LadderRun {
 public:
  // Checks the effect (an output, a reference rung) and the frame count: throws invalid input.
  // `effect` may be kQualityLadder: the quality levels as whole frames.
  LadderRun(const Renderer& renderer, const FrameSettings& base, const std::string& effect, uint32_t frames,
            LadderTruth truth = LadderTruth::automatic);
  LadderRun(const LadderRun&) = delete;  // info_ may point at its own quality_info_
  LadderRun& operator=(const LadderRun&) = delete;
  enum class Next { render, trace, done };
  // What the next slice is: render, step() on the render thread; trace, trace() on any thread.
  Next next() const;
  // One slice on the render thread, against `gpu` (the caller's scene, looked up again for each
  // slice: the same scene, though perhaps uploaded anew). `progress` hears each step measured.
  void step(Renderer& renderer, const GpuScene& gpu, const LadderProgress& progress = {});
  // The reference's CPU rays (Next::trace), on any thread; what it throws, step() rethrows.
  void trace();
  LadderResult take() { return std::move(out_); }
  const std::string& effect() const { return out_.effect; }

 private:
  double since_start() const { return ms_since(start_); }
  void skip_reference();  // past the reference rung when it is not measured as one
  void reference_frame(Renderer& renderer, const GpuScene& gpu, const LadderProgress& progress, Renderer::HostStages host);
  void rung_measured(const RenderResult& r, const LadderProgress& progress);
  void measure(const std::vector<PassTiming>& passes, bool with_cpu);  // one counted frame of a rung
  std::vector<float> values(const RenderResult& r) const;
  FrameSettings rung_settings(const effects::Rung& rung) const;
  bool against_path() const { return truth_kind_ == LadderTruth::path || truth_kind_ == LadderTruth::direct; }
  effects::EffectInfo quality_info_;  // kQualityLadder's rungs: the levels
  const effects::EffectInfo* info_;
  LadderTruth truth_kind_ = LadderTruth::model;
  bool display_ = false;  // measured on the display image (aa; a path-traced truth)
  uint32_t block_ = 1;    // errors on block_ x block_ means (a path-traced truth)
  FrameSettings f_, truth_settings_;
  uint32_t frames_;
  LadderResult out_;
  bool reference_is_model_ = false;
  enum class Phase { reference, tracing, traced, rungs, rung_tracing, rung_traced, done } phase_ = Phase::reference;
  HostStageRun host_;
  double reference_work_ms_ = 0;  // the reference's slices, not the waits between them
  std::vector<float> truth_;
  std::vector<bool> mask_;
  size_t rung_ = 0;  // the rung being measured (index into info_->rungs)
  uint32_t frame_ = 0;  // its frames so far (the first, uncounted, among them)
  std::vector<double> ms_;
  std::vector<double> cpu_ms_;  // the part of each of ms_ that CPU stages took
  size_t done_ = 0, total_ = 0;
  Clock::time_point start_ = Clock::now();
};

}  // namespace showroom
