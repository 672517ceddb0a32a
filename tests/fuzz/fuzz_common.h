#pragma once
// What every fuzz target checks of a refusal: a Problem whose JSON can be written.
#include <cstdlib>

#include "problem.h"
#include "render_params.h"
#include "text.h"

namespace showroom::fuzz {

inline void check(const protocol::Problem& p) {
  if (p.status < 400 || p.status > 599) std::abort();
  (void)protocol::json_text(p.to_json());
  if (!protocol::valid_utf8(p.detail())) std::abort();
}

// Limits small enough that a finding shows as an allocation beyond libFuzzer's -malloc_limit_mb.
inline protocol::Limits limits() {
  protocol::Limits l;
  l.max_texture_size = 1024;
  l.max_triangles = 200000;
  l.max_body_bytes = 16 << 20;
  l.max_request_bytes = 256 << 20;
  return l;
}

}  // namespace showroom::fuzz
