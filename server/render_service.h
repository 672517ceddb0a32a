#pragma once
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "gpu_scene.h"
#include "ladder_run.h"
#include "core/memory_budget.h"
#include "render_params.h"
#include "routes.h"
#include "renderer.h"
#include "environment_store.h"
#include "scene_archive.h"
#include "job_class.h"
#include "scene_store.h"

namespace showroom::server {

// What a render answers: the encoded image and what it cost.
struct RenderReply {
  std::string content_type;
  std::vector<uint8_t> body;
  std::vector<PassTiming> passes;
  std::map<std::string, std::string> effects;  // the effects that ran, at their rungs
  std::vector<std::pair<std::string, std::string>> facts;  // what they measured, by effect.name (pathtrace.samples)
  std::vector<std::string> warnings;
  double queue_ms = 0;  // waited in the render queue before the render thread took it
  JobClass job_class = JobClass::interactive;  // the class it was queued in (job_class.h)
  double import_ms = 0, upload_ms = 0, render_ms = 0, encode_ms = 0;
  uint64_t transient_bytes = 0;  // the frame graph's aliased image heap
  uint32_t samples = 1;          // renders of the frame accumulated (aa); `passes` sums over them
  float render_scale = 1.0f;     // dynamic resolution: the fraction of width and height rendered (RenderResult)
  // A rendered frame before encoding; encode() makes `body` of it and sets encode_ms. It runs
  // after the render thread is done with the frame (RenderQueue::then). Throws RenderError.
  std::shared_ptr<const RenderResult> frame;
  EncodeSettings encode_settings;
  void encode();
};

// The scene part of a request, undecoded: decoding happens on the render thread.
struct SceneBody {
  std::string content_type;  // as sent
  std::string bytes;         // empty: the embedded default scene (or params.scene, a stored one)
};

// What a pick found at a pixel: the visible opaque surface, or nothing.
struct PickResult {
  std::optional<uint32_t> node, material;
  std::string node_name, material_name;
  std::optional<std::array<float, 3>> position;
  std::optional<std::array<float, 3>> normal;  // unit, facing the camera
};

// What a stream needs to answer picks itself, off the render queue: the scene and its BVH for one
// variant, immutable and kept alive by whoever holds them (the store's scene may go meanwhile).
struct PickTarget {
  std::shared_ptr<const scene::Scene> scene;
  std::shared_ptr<const reference::RayScene> rays;
  int variant = -1;
};
// The pick at (x, y) of the frame `params` describe, on `target` (whose variant must be params'):
// any thread, no render, no queue.
PickResult pick(const PickTarget& target, const protocol::RenderParams& params, uint32_t x, uint32_t y);

// A render in slices, for a job the render queue runs again between them
// (RenderService::render_slice): when its rungs trace on the CPU (a reference), the first slice
// decodes the scene and reads the frame's G-buffer, trace() traces the rays on any thread (the
// queue's CPU worker, while the render thread takes other jobs), and the second renders the
// frame. A frame of several samples (samples=N) without one renders a sample a slice. Otherwise
// the first slice renders it.
class RenderSlices {
 public:
  // The next slice is trace(), not render_slice().
  bool tracing() const { return host_.pending(); }
  // What the render queue runs before the next slice: the trace, on its CPU worker; or nothing.
  static std::function<void()> beside(const std::shared_ptr<RenderSlices>& job) {
    if (!job->tracing()) return nullptr;
    return [job] { job->trace(); };
  }
  // The rays; what they throw, the next render_slice() rethrows.
  void trace() { host_.trace(); }

 private:
  friend class RenderService;
  bool started_ = false;
  std::shared_ptr<scene::Scene> scene_;  // decoded from the body, held until the frame is rendered (and by its traces)
  std::unique_ptr<GpuScene> uploaded_;
  RenderReply reply_;
  HostStageRun host_;
  std::optional<Renderer::Sampled> sampled_;  // a frame of several samples: one a slice
  double work_ms_ = 0;  // the slices' and the trace's, not the waits between them
};

// Turns request bodies into frames and keeps the scene store. Lives on the render thread only.
class RenderService {
 public:
  // The embedded default scene is in the store under this id, seen by every tenant; it cannot be deleted.
  static constexpr const char* kDefaultSceneId = protocol::kDefaultSceneId;
  // The stored scene a request without a body names: its `scene`, or the default one.
  static std::string scene_id(const protocol::RenderParams& p) { return p.scene.empty() ? kDefaultSceneId : p.scene; }
  // scene_dir: the folder of uploads shared with other replicas (SceneArchive); empty: none.
  RenderService(protocol::Limits limits, SceneStore::Options store, EnvironmentStore::Options environments = {},
                const std::string& scene_dir = "");
  ~RenderService() { store_.clear(); }
  // A render a slice at a time (RenderSlices): the reply once the frame is rendered; none while
  // `job` has more (after job.trace() when it traces next). Call again with the same arguments.
  // `who` must see the stored scene params.scene names (the default scene: everyone).
  std::optional<RenderReply> render_slice(Renderer& renderer, RenderSlices& job, const SceneBody& body,
                                          const protocol::RenderParams& params, const Principal& who);
  // One sample more of a resting stream view into `acc` (Renderer::refine): the encoded frame of
  // all its samples when this is the `count`th, else nothing.
  std::optional<RenderReply> refine(Renderer& renderer, const protocol::RenderParams& params, Refinement& acc, uint32_t count,
                                    const Principal& who);
  PickResult pick(Renderer& renderer, const protocol::RenderParams& params, uint32_t x, uint32_t y, const Principal& who);
  // The pick target of params' scene and variant: its BVH is built once per resident scene and
  // variant (GpuScene::shared_ray_scene), here on the render thread.
  PickTarget pick_target(Renderer& renderer, const protocol::RenderParams& params, const Principal& who);
  // The ladder of `effect` on a stored scene (params.scene, or the default) at params' view and
  // size, in slices (LadderRun), for a job that the render queue runs again between them:
  // begin_ladder checks it with the limits of a render; ladder_step runs its next render slice (the
  // stored scene looked up again: it may have been evicted and uploaded anew, or removed: a 404).
  std::shared_ptr<LadderRun> begin_ladder(Renderer& renderer, const protocol::RenderParams& params, const std::string& effect,
                                          uint32_t frames, LadderTruth truth, const Principal& who);
  void ladder_step(Renderer& renderer, LadderRun& run, const protocol::RenderParams& params, const Principal& who,
                   const LadderProgress& progress = {});

  // The scene store: POST answers the id and whether it was new to `owner`.
  // With a scene archive, the upload is written there first (a 507 when it cannot be).
  SceneStore::Added store_scene(const SceneBody& body, std::vector<std::string>& warnings, const Principal& owner);
  // Brings a scene `who` may see from the archive into the store when the store lacks it (another
  // replica stored it, or it was evicted); nothing without an archive. Every lookup by id calls it.
  // True when it read the scene from the folder now.
  bool recall(const std::string& id, const Principal& who);
  // GET /v1/scenes: the store's scenes `who` sees, and those of --scene-dir it sees that this
  // daemon has not loaded (stored through another replica): listed, not loaded.
  nlohmann::json list_scenes(const Principal& who) const;
  // DELETE: drops who's ownership here and in the archive.
  void remove_scene(const std::string& id, const Principal& who);
  SceneStore& store() { return store_; }
  EnvironmentStore& environments() { return environments_; }

 private:
  // The stored scene `params` names (the default scene when none), resident on the GPU.
  const GpuScene& gpu_scene_for(Renderer& renderer, const protocol::RenderParams& params, const Principal& who);
  std::optional<RenderReply> render_frame(Renderer& renderer, RenderSlices& job, const SceneBody& body,
                                          const protocol::RenderParams& params, const Principal& who);
  protocol::Limits limits_;
  uint64_t sampled_renders_ = 0;  // names each sliced render's sums apart
  SceneStore store_;
  EnvironmentStore environments_;
  std::unique_ptr<SceneArchive> archive_;
};

// The class of a render (job_class.h): batch when a rung is a reference or it asks for more than
// 16 samples (each effect's rung: the request's, else its quality's in `catalog`, GET
// /v1/effects), or when the client lowered it (priority=batch); else interactive.
JobClass render_class(const protocol::RenderParams& params, const nlohmann::json& catalog);

// A ladder asked for (GET /v1/ladder, the stream's ladder message), checked before anything is
// queued, with the limits of a render: an effect of `catalog` (GET /v1/effects), or the quality
// levels, that the truth can measure (truth=model: an effect with an output and a reference),
// frames in 1..kMaxLadderFrames, and the memory of its frames within the per-request limit
// (--max-request-mb). Answers the bytes to admit; throws a 400 or 413 Problem.
uint64_t check_ladder(const nlohmann::json& catalog, const protocol::RenderParams& params, const std::string& effect,
                      uint32_t frames, const protocol::Limits& limits, LadderTruth truth = LadderTruth::automatic);

// Decodes a body (GLB, glTF JSON, multipart bundle, zip) into a scene and its content hash.
// Big allocations are charged to `budget` before they are made (a 413 names the part).
scene::Scene decode_scene(const SceneBody& body, const protocol::Limits& limits, std::string* hash, MemoryBudget& budget);

}  // namespace showroom::server
