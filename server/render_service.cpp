#include "render_service.h"

#include <chrono>

#include "image_encode.h"
#include "multipart.h"
#include "problem.h"
#include "scene/default_scene.h"
#include "scene/gltf_import.h"

namespace showroom::server {

using Clock = std::chrono::steady_clock;
static double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

namespace {
std::string media_type(const std::string& content_type) {
  std::string t = content_type.substr(0, content_type.find(';'));
  while (!t.empty() && t.back() == ' ') t.pop_back();
  for (char& c : t) c = char(std::tolower((unsigned char)c));
  return t;
}
}  // namespace

scene::Scene decode_scene(const SceneBody& body, const protocol::Limits& limits, std::string* hash) {
  std::string type = media_type(body.content_type);
  std::vector<uint8_t> bytes(body.bytes.begin(), body.bytes.end());
  auto bundle_hash = [&](const scene::Bundle& b) {
    if (!hash) return;
    std::vector<std::pair<std::string, std::string>> parts;  // the map is sorted by path
    for (auto& [name, data] : b.files) parts.push_back({name, std::string(data.begin(), data.end())});
    *hash = content_hash(parts);
  };
  if (type == "multipart/form-data") {
    scene::Bundle b = parse_multipart(body.content_type, body.bytes);
    bundle_hash(b);
    return scene::import_bundle(b, limits);
  }
  bool zip = type == "application/zip" || type == "application/x-zip-compressed" ||
             (bytes.size() >= 4 && bytes[0] == 'P' && bytes[1] == 'K' && bytes[2] == 3 && bytes[3] == 4);
  if (zip) {
    scene::Bundle b = scene::read_zip(bytes, uint64_t(limits.max_body_bytes) * 4);
    bundle_hash(b);
    return scene::import_bundle(b, limits);
  }
  // curl's --data-binary sends application/x-www-form-urlencoded unless told otherwise; the
  // bytes decide (glTF magic or JSON) for it and for octet-stream.
  if (!type.empty() && type != "model/gltf-binary" && type != "model/gltf+json" && type != "application/json" &&
      type != "application/octet-stream" && type != "application/x-www-form-urlencoded")
    throw protocol::Problem(415, "unsupported-media-type", "Unsupported media type",
                            "Content-Type '" + type +
                                "' is not a scene; send model/gltf-binary, model/gltf+json, multipart/form-data or application/zip");
  if (hash) *hash = content_hash({{"scene", body.bytes}});
  return scene::import_gltf(bytes, scene::Bundle{}, limits);
}

RenderService::RenderService(protocol::Limits limits, SceneStore::Options store) : limits_(limits), store_(store) {
  store_.add(scene::default_scene(), kDefaultSceneId);  // CPU only; uploaded on first use
}

SceneStore::Added RenderService::store_scene(const SceneBody& body, std::vector<std::string>& warnings) {
  std::string hash;
  scene::Scene s = decode_scene(body, limits_, &hash);
  warnings = s.warnings;
  return store_.add(std::move(s), hash);
}

const GpuScene& RenderService::gpu_scene_for(Renderer& renderer, const protocol::RenderParams& params) {
  std::string id = params.scene.empty() ? kDefaultSceneId : params.scene;
  if (id == kDefaultSceneId && !store_.contains(id)) store_.add(scene::default_scene(), id);
  return store_.resident(id, renderer);
}

PickResult RenderService::pick(Renderer& renderer, const protocol::RenderParams& params, uint32_t x, uint32_t y) {
  const GpuScene& gpu = gpu_scene_for(renderer, params);
  PickHit hit = renderer.pick(gpu, params, x, y);
  PickResult r;
  if (!hit.hit) return r;
  const scene::Scene& s = gpu.scene();
  r.node = hit.node;
  r.material = hit.material;
  if (hit.node < s.node_names.size()) r.node_name = s.node_names[hit.node];
  if (hit.material < s.materials.size()) r.material_name = s.materials[hit.material].name;
  r.position = std::array<float, 3>{hit.position.x, hit.position.y, hit.position.z};
  return r;
}

RenderReply RenderService::render(Renderer& renderer, const SceneBody& body, const protocol::RenderParams& params) {
  RenderReply reply;
  const GpuScene* gpu = nullptr;
  std::unique_ptr<scene::Scene> scene;
  std::unique_ptr<GpuScene> uploaded;
  auto t = Clock::now();
  if (body.bytes.empty()) {
    gpu = &gpu_scene_for(renderer, params);
    reply.upload_ms = ms_since(t);  // 0 unless the stored scene had to be uploaded
  } else {
    scene = std::make_unique<scene::Scene>(decode_scene(body, limits_, nullptr));
    reply.import_ms = ms_since(t);
    reply.warnings = scene->warnings;
    t = Clock::now();
    uploaded = renderer.upload(*scene);
    gpu = uploaded.get();
    reply.upload_ms = ms_since(t);
  }
  t = Clock::now();
  if (params.explain) {  // the graph, not a frame
    nlohmann::json j = renderer.explain(*gpu, params);
    j["warnings"] = reply.warnings;
    std::string text = j.dump(2);
    reply.body.assign(text.begin(), text.end());
    reply.content_type = "application/json";
    reply.render_ms = ms_since(t);
    return reply;
  }
  RenderResult r = renderer.render(*gpu, params);
  reply.render_ms = ms_since(t);
  reply.passes = r.passes;
  reply.transient_bytes = r.transient_bytes;
  t = Clock::now();
  reply.body = encode_image(r, params.jpeg_quality);
  reply.encode_ms = ms_since(t);
  reply.content_type = protocol::content_type(params.format);
  return reply;
}

}  // namespace showroom::server
