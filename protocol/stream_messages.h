#pragma once
// The client messages of /v1/stream, parsed against a session's state without touching a socket
// (the stream session applies them; the fuzz target feeds them bytes).
#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "core/ladder.h"
#include "render_params.h"
#include "scene/scene.h"

namespace showroom::protocol {

// What a streaming session needs to know of its scene, read once on the render thread.
struct StreamScene {
  std::string id;
  std::vector<std::string> variants, materials, nodes;
  std::array<float, 3> center{};
  float radius = 1.0f;
};

// What a stream (or a batch job) validates its messages against: the scene's names and bounds.
StreamScene stream_scene_of(const std::string& id, const scene::Scene& scene);

// One accepted message: the state it leads to, and what it asks for.
struct StreamUpdate {
  int64_t seq = 0;
  RenderParams params;
  bool changes_frame = false;
  bool moves_camera = false;  // a camera key: its frame may be smaller (interactive_ms)
  std::optional<std::pair<uint32_t, uint32_t>> pick;  // x, y in pixels
  // {"ladder": {"effect": "ao", "frames": 3}}: the ladder of an effect at the session's view.
  struct Ladder {
    std::string effect;
    uint32_t frames = 3;
    LadderTruth truth = LadderTruth::automatic;  // {"truth": "path"}: what the rungs are measured against
  };
  std::optional<Ladder> ladder;
};

// A refused message. seq: the message's seq when it had a valid one (the reply names it, and the
// seq is used up); nullopt when the message had none.
struct StreamMessageError : std::runtime_error {
  std::optional<int64_t> seq;
  int status;
  StreamMessageError(std::optional<int64_t> s, int st, const std::string& detail) : std::runtime_error(detail), seq(s), status(st) {}
};

// Parses a text message: a JSON object with an integer seq above `last_seq` and one or more of
// camera, variant, material, output, size, pick. `color_format` is the format colour frames keep.
// Throws StreamMessageError; the state is changed only through the returned update.
StreamUpdate parse_stream_message(std::string_view text, int64_t last_seq, const RenderParams& current,
                                  const StreamScene& scene, const Limits& limits, ImageFormat color_format);

}  // namespace showroom::protocol
