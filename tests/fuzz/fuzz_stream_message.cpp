// A /v1/stream client message against a session on a scene with variants and materials.
#include "fuzz_common.h"
#include "stream_messages.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace showroom;
  static const protocol::StreamScene scene = [] {
    protocol::StreamScene s;
    s.id = "default";
    s.variants = {"blue paint", "chrome"};
    s.materials = {"paint", "floor", "glass"};
    s.nodes = {"body", "floor"};
    s.center = {0, 0.5f, 0};
    s.radius = 2;
    return s;
  }();
  protocol::RenderParams current;
  current.width = current.height = 64;
  try {
    auto u = protocol::parse_stream_message(std::string_view(reinterpret_cast<const char*>(data), size), 0, current, scene,
                                          fuzz::limits(), protocol::ImageFormat::jpeg);
    if (u.seq <= 0 || u.params.width < 1 || u.params.width > fuzz::limits().max_width) std::abort();
    if (u.pick && (u.pick->first >= uint32_t(u.params.width) || u.pick->second >= uint32_t(u.params.height))) std::abort();
  } catch (const protocol::StreamMessageError& e) {
    if (e.status < 400 || e.status > 499) std::abort();
    (void)protocol::json_text(nlohmann::json{{"detail", protocol::safe_text(e.what())}});
  }
  return 0;
}
