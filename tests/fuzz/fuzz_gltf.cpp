// glTF import from .gltf JSON or .glb bytes (whichever the bytes are).
#include "fuzz_common.h"
#include "scene/gltf_import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace showroom;
  try {
    scene::import_gltf(std::string_view(reinterpret_cast<const char*>(data), size), scene::Bundle{}, fuzz::limits());
  } catch (const protocol::Problem& p) {
    fuzz::check(p);
  } catch (const RenderError& e) {
    fuzz::check(protocol::to_problem(e));
  }
  return 0;
}
