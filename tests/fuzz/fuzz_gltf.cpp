// glTF import from .gltf JSON or .glb bytes (whichever the bytes are), mutated with knowledge of
// glTF's structure (gltf_mutator.h) as well as byte by byte.
#include "fuzz_common.h"
#include "gltf_mutator.h"
#include "scene/gltf_import.h"

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  return showroom::fuzz::custom_mutate(data, size, max_size, seed);
}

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
