// Bundles: the first byte picks multipart/form-data (boundary "XyZ") or zip; the rest is the body.
#include "fuzz_common.h"
#include "multipart.h"
#include "scene/gltf_import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace showroom;
  if (size < 1) return 0;
  auto limits = fuzz::limits();
  MemoryBudget budget(uint64_t(limits.max_request_bytes));
  try {
    scene::Bundle b;
    if (data[0] & 1) {
      b = protocol::parse_multipart("multipart/form-data; boundary=XyZ", std::string(reinterpret_cast<const char*>(data + 1), size - 1));
    } else {
      b = scene::read_zip(std::vector<uint8_t>(data + 1, data + size), uint64_t(limits.max_body_bytes), budget);
    }
    scene::import_bundle(b, limits, &budget);
  } catch (const protocol::Problem& p) {
    fuzz::check(p);
  } catch (const RenderError& e) {
    fuzz::check(protocol::to_problem(e));
  }
  return 0;
}
