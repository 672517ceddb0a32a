#include "core/clock.h"
#include "render_service.h"

#include <chrono>
#include <cstdio>
#include <set>

#include "image_encode.h"
#include "multipart.h"
#include "problem.h"
#include "scene/default_scene.h"
#include "scene/gltf_import.h"
#include "traced_pick.h"

namespace showroom::server {


namespace {
std::string media_type(const std::string& content_type) {
  std::string t = content_type.substr(0, content_type.find(';'));
  while (!t.empty() && t.back() == ' ') t.pop_back();
  for (char& c : t) c = char(std::tolower((unsigned char)c));
  return t;
}
}  // namespace

scene::Scene decode_scene(const SceneBody& body, const protocol::Limits& limits, std::string* hash, MemoryBudget& budget) {
  std::string type = media_type(body.content_type);
  auto bundle_hash = [&](const scene::Bundle& b) {
    if (hash) *hash = content_hash(b);
  };
  // A cross-site HTML form can send these without a CORS preflight; a scene never comes as one.
  if (type == "application/x-www-form-urlencoded" || type == "text/plain")
    throw protocol::Problem(415, "unsupported-media-type", "Unsupported media type",
                            "Content-Type " + protocol::quote(type) +
                                " is refused for scenes (a cross-site form can send it); send model/gltf-binary, "
                                "model/gltf+json, multipart/form-data or application/zip");
  if (type == "multipart/form-data") {
    budget.charge(body.bytes.size(), "the multipart parts");
    scene::Bundle b = protocol::parse_multipart(body.content_type, body.bytes);
    bundle_hash(b);
    return scene::import_bundle(b, limits, &budget);
  }
  const std::string& bytes = body.bytes;
  bool zip = type == "application/zip" || type == "application/x-zip-compressed" ||
             (bytes.size() >= 4 && bytes.compare(0, 4, "PK\x03\x04") == 0);
  if (zip) {
    // Unpacked, a bundle may not exceed what could have been sent unpacked (--max-body-bytes).
    budget.charge(bytes.size(), "the zip archive");  // libzip reads a copy
    scene::Bundle b = scene::read_zip(std::vector<uint8_t>(bytes.begin(), bytes.end()), uint64_t(limits.max_body_bytes), budget);
    bundle_hash(b);
    return scene::import_bundle(b, limits, &budget);
  }
  // No Content-Type, or octet-stream: the bytes decide (glTF magic or JSON).
  if (!type.empty() && type != "model/gltf-binary" && type != "model/gltf+json" && type != "application/json" &&
      type != "application/octet-stream")
    throw protocol::Problem(415, "unsupported-media-type", "Unsupported media type",
                            "Content-Type " + protocol::quote(type) +
                                " is not a scene; send model/gltf-binary, model/gltf+json, multipart/form-data or application/zip");
  if (hash) *hash = content_hash({{"scene", std::string_view(body.bytes)}});
  return scene::import_gltf(std::string_view(bytes), scene::Bundle{}, limits, &budget);
}

namespace {
// A scene's upload: staging and device copies of its geometry and textures (with mips).
uint64_t upload_bytes(const scene::Scene& s) {
  uint64_t b = 2 * (s.vertices.size() * sizeof(scene::Vertex) + s.indices.size() * 4);
  for (auto& img : s.images) b += img.rgba8.size() + img.rgba8.size() * 4 / 3;
  return b;
}
// What a rendered frame answers (HTTP and stream frames alike): its passes, the effects that ran,
// its memory and samples, and its image, to be encoded (RenderReply::encode).
void answer_frame(RenderReply& reply, RenderResult&& r, const protocol::RenderParams& params) {
  reply.passes = r.passes;
  for (auto& e : r.effects) {
    if (e.added) reply.effects[e.name] = e.rung;
    for (auto& [name, value] : e.facts) reply.facts.push_back({e.name + "." + name, value});
  }
  reply.transient_bytes = r.transient_bytes;
  reply.samples = r.samples;
  reply.render_scale = r.render_scale;
  reply.content_type = protocol::content_type(params.format);
  reply.encode_settings = params.encode_settings();
  reply.frame = std::make_shared<const RenderResult>(std::move(r));
}
}  // namespace

void RenderReply::encode() {
  if (!frame) return;
  auto t = Clock::now();
  body = encode_image(*frame, encode_settings);
  encode_ms = ms_since(t);
  frame.reset();
}

namespace {
std::string frame_what(const protocol::RenderParams& p) {
  return "the " + std::to_string(p.width) + "x" + std::to_string(p.height) + " frame (" + std::to_string(p.outputs.size()) +
         (p.outputs.size() == 1 ? " output, " : " outputs, ") + protocol::to_string(p.format) + ")";
}
}  // namespace

RenderService::RenderService(protocol::Limits limits, SceneStore::Options store, EnvironmentStore::Options environments,
                             const std::string& scene_dir)
    : limits_(limits), store_(store), environments_(environments) {
  store_.add_shared(scene::default_scene(), kDefaultSceneId);  // CPU only; uploaded on first use
  if (!scene_dir.empty()) archive_ = std::make_unique<SceneArchive>(scene_dir);
}

namespace {
// The renderer's errors leave the render service as HTTP problems: the one place they are mapped.
template <class F>
auto as_problems(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const RenderError& e) {
    throw protocol::to_problem(e);
  }
}
}  // namespace

SceneStore::Added RenderService::store_scene(const SceneBody& body, std::vector<std::string>& warnings,
                                             const Principal& owner) {
  return as_problems([&] {
    std::string hash;
    MemoryBudget budget(uint64_t(limits_.max_request_bytes));
    scene::Scene s = decode_scene(body, limits_, &hash, budget);
    warnings = s.warnings;
    if (archive_) {
      try {
        archive_->save(hash, body.content_type, body.bytes, owner.tenant);
      } catch (const std::exception& e) {
        throw protocol::Problem(507, "archive-failed", "Scene not archived",
                                std::string("the scene could not be written to --scene-dir: ") + e.what());
      }
    }
    return store_.add(std::move(s), hash, owner);
  });
}

namespace {
// Whether `who` may read the folder's record of a scene: one of its owners, or an admin.
bool owns(const SceneArchive::Record& rec, const Principal& who) {
  return !rec.owners.empty() && (who.sees_all() || rec.owners.count(who.tenant));
}
}  // namespace

bool RenderService::recall(const std::string& id, const Principal& who) {
  if (!archive_ || !SceneArchive::valid_id(id)) return false;
  std::optional<SceneArchive::Record> rec = archive_->record(id);  // the small file: owners before bytes
  if (store_.sees(id, who)) {
    // Deleted through another replica: its last owner took the record (the scene goes here too),
    // or the caller's ownership went (the caller's goes). Not while a stream shows it.
    const Principal everyone{"", Role::admin, true};
    if (!rec && store_.pins(id, everyone) == 0) store_.remove(id, everyone);
    else if (rec && !who.sees_all() && !rec->owners.count(who.tenant) && store_.pins(id, who) == 0) store_.remove(id, who);
    return false;
  }
  if (!rec || !owns(*rec, who)) return false;  // a 404 follows
  bool read = false;
  if (!store_.contains(id)) {
    std::optional<SceneArchive::Upload> up = archive_->load(id);
    if (!up) return false;
    read = true;
    as_problems([&] {
      std::string hash;
      MemoryBudget budget(uint64_t(limits_.max_request_bytes));
      scene::Scene s = decode_scene(SceneBody{up->content_type, up->bytes}, limits_, &hash, budget);
      if (hash != id) return;  // the bytes are not what their name says: not this scene
      // Added as the caller's: the store makes room among the caller's own scenes only.
      std::string tenant = rec->owners.count(who.tenant) ? who.tenant : *rec->owners.begin();
      store_.add(std::move(s), id, Principal{tenant, Role::upload, false});
    });
  }
  for (auto& tenant : rec->owners) store_.add_owner(id, tenant);
  return read;
}

nlohmann::json RenderService::list_scenes(const Principal& who) const {
  nlohmann::json out = store_.list(who);
  if (!archive_) return out;
  std::set<std::string> listed;
  for (auto& s : out["scenes"]) listed.insert(s["id"].get<std::string>());
  for (auto& [id, rec] : archive_->records()) {
    if (listed.count(id) || !owns(rec, who)) continue;
    nlohmann::json item = {{"id", id}, {"resident", false}, {"loaded", false}};
    if (who.sees_all()) {
      item["tenants"] = nlohmann::json::array();
      for (auto& t : rec.owners) item["tenants"].push_back(tenant_label(t));
    }
    out["scenes"].push_back(item);
  }
  return out;
}

void RenderService::remove_scene(const std::string& id, const Principal& who) {
  store_.remove(id, who);
  if (archive_) archive_->remove(id, who.tenant, who.sees_all());
}

const GpuScene& RenderService::gpu_scene_for(Renderer& renderer, const protocol::RenderParams& params, const Principal& who) {
  std::string id = scene_id(params);
  recall(id, who);
  return store_.resident(id, renderer, who);
}

PickTarget RenderService::pick_target(Renderer& renderer, const protocol::RenderParams& params, const Principal& who) {
  environments_.check_visible(params.environment.id, who);
  const GpuScene& gpu = gpu_scene_for(renderer, params, who);
  PickTarget t;
  t.scene = store_.shared_scene(scene_id(params), who);
  t.variant = as_problems([&] { return pick_variant(*t.scene, params.frame_settings()); });
  t.rays = gpu.shared_ray_scene(t.variant);
  return t;
}

PickResult RenderService::pick(Renderer& renderer, const protocol::RenderParams& params, uint32_t x, uint32_t y,
                               const Principal& who) {
  return server::pick(pick_target(renderer, params, who), params, x, y);
}

PickResult pick(const PickTarget& target, const protocol::RenderParams& params, uint32_t x, uint32_t y) {
  // By ray on the CPU against the scene's BVH: no render.
  TracedPick hit = as_problems([&] { return trace_pick(*target.scene, *target.rays, params.frame_settings(), x, y); });
  PickResult r;
  if (!hit.hit) return r;
  const scene::Scene& s = *target.scene;
  r.node = hit.node;
  r.material = hit.material;
  if (hit.node < s.node_names.size()) r.node_name = s.node_names[hit.node];
  if (hit.material < s.materials.size()) r.material_name = s.materials[hit.material].name;
  r.position = std::array<float, 3>{hit.position.x, hit.position.y, hit.position.z};
  r.normal = std::array<float, 3>{hit.normal.x, hit.normal.y, hit.normal.z};
  return r;
}

JobClass render_class(const protocol::RenderParams& params, const nlohmann::json& catalog) {
  if (params.priority_batch) return JobClass::batch;
  for (auto& e : catalog) {
    std::string rung;
    if (auto it = params.effects.find(e["name"].get<std::string>()); it != params.effects.end()) {
      if (!it->second.enabled) continue;
      rung = it->second.rung;
    }
    if (rung.empty()) rung = e["quality"].value(to_string(params.quality), "off");
    if (rung == "reference") return JobClass::batch;
    if (rung.rfind("samples-", 0) == 0 && std::atoi(rung.c_str() + 8) > 16) return JobClass::batch;
  }
  return JobClass::interactive;
}

uint64_t check_ladder(const nlohmann::json& catalog, const protocol::RenderParams& params, const std::string& effect,
                      uint32_t frames, const protocol::Limits& limits, LadderTruth truth) {
  if (frames < 1 || frames > kMaxLadderFrames)
    throw protocol::bad_request("frames must be from 1 to " + std::to_string(kMaxLadderFrames) + ", got " + std::to_string(frames));
  const nlohmann::json* entry = nullptr;
  for (auto& e : catalog)
    if (e["name"] == effect) entry = &e;
  bool quality = effect == kQualityLadder;
  std::string names = kQualityLadder;
  for (auto& e : catalog) names += ", " + e["name"].get<std::string>();
  if (!entry && !quality) throw protocol::bad_request("effect " + protocol::quote(effect) + " has no ladder; the ladders are " + names);
  bool path = truth == LadderTruth::path || truth == LadderTruth::direct ||
              (truth == LadderTruth::automatic && (quality || (*entry)["light_transport"] == true));
  size_t rungs = quality ? 4 : (*entry)["rungs"].size();
  std::optional<Output> output = Output::color;
  if (quality && !path) throw protocol::bad_request("the quality ladder is measured against truth=path or truth=direct");
  if (!path) {
    bool has_reference = false;
    for (auto& r : (*entry)["rungs"]) has_reference = has_reference || r["name"] == (*entry)["reference"];
    if ((*entry)["output"].is_null() || !has_reference)
      throw protocol::bad_request("effect " + protocol::quote(effect) +
                                  " has no output and reference rung of its own to measure with truth=model; measure it with truth=path");
    output.reset();
    output = find_output((*entry)["output"].get<std::string>());
    if (!output) throw protocol::Problem(500, "internal", "Internal error", "the effect's output is not an output");
  }
  uint64_t bytes = estimate_ladder_bytes(params.frame_settings(), *output, rungs);
  if (path) bytes += uint64_t(params.width) * uint64_t(params.height) * kPathTracedBytesPerPixel;  // the truth's
  if (bytes > uint64_t(limits.max_request_bytes))
    throw protocol::Problem(413, "request-too-large", "Request needs too much memory",
                            "the " + effect + " ladder at " + std::to_string(params.width) + "x" + std::to_string(params.height) +
                                " needs about " + MemoryBudget::mib(bytes) + " (its reference's frame and a rung's, and an error "
                                "map per rung), more than the " + MemoryBudget::mib(uint64_t(limits.max_request_bytes)) +
                                " a request may use (--max-request-mb); lower the size");
  return bytes;
}

std::shared_ptr<LadderRun> RenderService::begin_ladder(Renderer& renderer, const protocol::RenderParams& params,
                                                      const std::string& effect, uint32_t frames, LadderTruth truth,
                                                      const Principal& who) {
  // The limits of a render, as the caller checked them before queueing (the catalog is the renderer's).
  check_ladder(renderer.effects_catalog(), params, effect, frames, limits_, truth);
  environments_.check_visible(params.environment.id, who);
  return as_problems([&] { return std::make_shared<LadderRun>(renderer, params.frame_settings(), effect, frames, truth); });
}

void RenderService::ladder_step(Renderer& renderer, LadderRun& run, const protocol::RenderParams& params, const Principal& who,
                                const LadderProgress& progress) {
  environments_.check_visible(params.environment.id, who);
  const GpuScene& gpu = gpu_scene_for(renderer, params, who);
  auto log = [&](const LadderStep& s) {
    std::fprintf(stderr, "showroomd: ladder %s %ux%u: %zu/%zu %s measured (%.1f s)\n", run.effect().c_str(), unsigned(params.width),
                 unsigned(params.height), s.done, s.total, s.name.c_str(), s.elapsed_ms / 1000);
    if (progress) progress(s);
  };
  as_problems([&] { run.step(renderer, gpu, log); });
}

std::optional<RenderReply> RenderService::refine(Renderer& renderer, const protocol::RenderParams& params, Refinement& acc,
                                                 uint32_t count, const Principal& who) {
  return as_problems([&]() -> std::optional<RenderReply> {
    environments_.check_visible(params.environment.id, who);
    const GpuScene& gpu = gpu_scene_for(renderer, params, who);
    std::optional<RenderResult> r = renderer.refine(gpu, params.frame_settings(), acc, count);
    if (!r) return std::nullopt;
    RenderReply reply;
    reply.render_ms = r->wall_ms;  // every sample's, not only this job's
    answer_frame(reply, std::move(*r), params);
    return reply;
  });
}

std::optional<RenderReply> RenderService::render_slice(Renderer& renderer, RenderSlices& job, const SceneBody& body,
                                                       const protocol::RenderParams& params, const Principal& who) {
  try {
    return as_problems([&] { return render_frame(renderer, job, body, params, who); });
  } catch (...) {  // a failed or cancelled sliced render frees its sums here, on the render thread
    if (job.sampled_) renderer.end_refinement(job.sampled_->acc);
    job.sampled_.reset();
    throw;
  }
}

std::optional<RenderReply> RenderService::render_frame(Renderer& renderer, RenderSlices& job, const SceneBody& body,
                                                       const protocol::RenderParams& params, const Principal& who) {
  RenderReply& reply = job.reply_;
  environments_.check_visible(params.environment.id, who);
  const FrameSettings settings = params.frame_settings();
  // One sample of a frame of several: the frame when it is the last.
  auto sample = [&](const GpuScene& gpu) -> std::optional<RenderReply> {
    auto t = Clock::now();
    std::optional<RenderResult> r = renderer.render_sampled(gpu, *job.sampled_);
    job.work_ms_ += ms_since(t);
    if (!r) return std::nullopt;
    job.sampled_.reset();
    reply.render_ms = job.work_ms_;
    answer_frame(reply, std::move(*r), params);
    return std::move(reply);
  };
  if (job.started_ && job.sampled_) return sample(job.uploaded_ ? *job.uploaded_ : gpu_scene_for(renderer, params, who));
  if (job.started_) {  // the second slice: the CPU's rays are traced; the frame with them
    auto t = Clock::now();
    const GpuScene& gpu = job.uploaded_ ? *job.uploaded_ : gpu_scene_for(renderer, params, who);
    job.host_.stage();
    job.work_ms_ += std::exchange(job.host_.trace_ms, 0.0);
    RenderResult r = renderer.render(gpu, settings, Renderer::HostStages::staged);
    reply.render_ms = job.work_ms_ + ms_since(t);
    answer_frame(reply, std::move(r), params);
    return std::move(reply);
  }
  job.started_ = true;
  // The frame first: a request too big to render is refused before its scene is decoded.
  MemoryBudget budget(uint64_t(limits_.max_request_bytes));
  if (!params.explain) budget.charge(estimate_frame_bytes(settings), frame_what(params));
  const GpuScene* gpu = nullptr;
  auto t = Clock::now();
  if (body.bytes.empty()) {
    std::string id = scene_id(params);
    // 0 unless the scene was read from --scene-dir now (stored through another replica).
    reply.import_ms = recall(id, who) ? ms_since(t) : 0;
    t = Clock::now();
    if (!store_.resident_now(id)) budget.charge(upload_bytes(store_.scene(id, who)), "the stored scene's upload");
    gpu = &gpu_scene_for(renderer, params, who);
    reply.upload_ms = ms_since(t);  // 0 unless the stored scene had to be uploaded
  } else {
    job.scene_ = std::make_shared<scene::Scene>(decode_scene(body, limits_, nullptr, budget));
    reply.import_ms = ms_since(t);
    reply.warnings = job.scene_->warnings;
    budget.charge(upload_bytes(*job.scene_), "the scene's upload");
    t = Clock::now();
    job.uploaded_ = renderer.upload(std::shared_ptr<const scene::Scene>(job.scene_));
    gpu = job.uploaded_.get();
    reply.upload_ms = ms_since(t);
  }
  t = Clock::now();
  if (params.explain) {  // the graph, not a frame
    nlohmann::json j = renderer.explain(*gpu, settings);
    j["warnings"] = reply.warnings;
    std::string text = protocol::json_text(j, 2);
    reply.body.assign(text.begin(), text.end());
    reply.content_type = "application/json";
    reply.render_ms = ms_since(t);
    return std::move(reply);
  }
  // A reference's G-buffer, read back here; its rays are traced before the next slice.
  job.host_.traces = renderer.host_traces(*gpu, settings);
  if (job.host_.pending()) {
    job.work_ms_ = ms_since(t);
    return std::nullopt;
  }
  if ((job.sampled_ = renderer.begin_sampled(*gpu, settings, "@request-" + std::to_string(++sampled_renders_)))) {
    job.work_ms_ = ms_since(t);
    return sample(*gpu);
  }
  RenderResult r = renderer.render(*gpu, settings, Renderer::HostStages::staged);
  reply.render_ms = ms_since(t);
  answer_frame(reply, std::move(r), params);
  return std::move(reply);
}

}  // namespace showroom::server
