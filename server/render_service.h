#pragma once
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "gpu_scene.h"
#include "render_params.h"
#include "renderer.h"

namespace showroom::server {

// What a render answers: the encoded image and what it cost.
struct RenderReply {
  std::string content_type;
  std::vector<uint8_t> body;
  std::vector<PassTiming> passes;
  std::vector<std::string> warnings;
  double import_ms = 0, upload_ms = 0, render_ms = 0, encode_ms = 0;
  uint64_t transient_bytes = 0;  // the frame graph's aliased image heap
};

// The scene part of a request, undecoded: decoding happens on the render thread.
struct SceneBody {
  std::string content_type;  // as sent
  std::string bytes;         // empty: the embedded default scene
};

// Turns request bodies into frames. Lives on the render thread only.
class RenderService {
 public:
  explicit RenderService(protocol::Limits limits) : limits_(limits) {}
  RenderReply render(Renderer& renderer, const SceneBody& body, const protocol::RenderParams& params);

 private:
  protocol::Limits limits_;
  std::unique_ptr<scene::Scene> default_scene_;
  std::unique_ptr<GpuScene> default_gpu_;
};

}  // namespace showroom::server
