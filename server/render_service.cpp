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

scene::Scene decode(const SceneBody& body, const protocol::Limits& limits) {
  std::string type = media_type(body.content_type);
  std::vector<uint8_t> bytes(body.bytes.begin(), body.bytes.end());
  if (type == "multipart/form-data") return scene::import_bundle(parse_multipart(body.content_type, body.bytes), limits);
  bool zip = type == "application/zip" || type == "application/x-zip-compressed" ||
             (bytes.size() >= 4 && bytes[0] == 'P' && bytes[1] == 'K' && bytes[2] == 3 && bytes[3] == 4);
  if (zip) return scene::import_bundle(scene::read_zip(bytes, uint64_t(limits.max_body_bytes) * 4), limits);
  // curl's --data-binary sends application/x-www-form-urlencoded unless told otherwise; the
  // bytes decide (glTF magic or JSON) for it and for octet-stream.
  if (!type.empty() && type != "model/gltf-binary" && type != "model/gltf+json" && type != "application/json" &&
      type != "application/octet-stream" && type != "application/x-www-form-urlencoded")
    throw protocol::Problem(415, "unsupported-media-type", "Unsupported media type",
                            "Content-Type '" + type +
                                "' is not a scene; send model/gltf-binary, model/gltf+json, multipart/form-data or application/zip");
  return scene::import_gltf(bytes, scene::Bundle{}, limits);
}
}  // namespace

RenderReply RenderService::render(Renderer& renderer, const SceneBody& body, const protocol::RenderParams& params) {
  RenderReply reply;
  const GpuScene* gpu = nullptr;
  std::unique_ptr<scene::Scene> scene;
  std::unique_ptr<GpuScene> uploaded;
  auto t = Clock::now();
  if (body.bytes.empty()) {
    if (!default_gpu_) {
      default_scene_ = std::make_unique<scene::Scene>(scene::default_scene());
      default_gpu_ = renderer.upload(*default_scene_);
    }
    gpu = default_gpu_.get();
  } else {
    scene = std::make_unique<scene::Scene>(decode(body, limits_));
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
