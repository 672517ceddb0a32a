// The query string of /v1/render: percent-decoding, then every parameter's parser.
#include "fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace showroom;
  try {
    auto q = protocol::parse_query_string(std::string(reinterpret_cast<const char*>(data), size));
    auto p = protocol::RenderParams::from_query(q, fuzz::limits());
    // What parses must round-trip.
    auto again = protocol::RenderParams::from_query(p.to_query(), fuzz::limits());
    if (again.width != p.width || again.height != p.height || again.outputs != p.outputs) std::abort();
  } catch (const protocol::Problem& p) {
    fuzz::check(p);
  }
  return 0;
}
