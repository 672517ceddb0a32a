#pragma once
// The renderer's errors: what a caller did wrong, by kind. The server maps them to HTTP
// problems (protocol/problem.h); the renderer knows nothing of HTTP. Details are made valid text
// here, so no detail can break the JSON it ends up in; values a client sent are quoted with quote().
#include <stdexcept>
#include <string>

#include "core/text.h"

namespace showroom {

enum class ErrorKind {
  invalid_input,  // a setting the caller gave cannot be used (a variant the scene lacks, say)
  invalid_scene,  // the scene cannot be drawn; the detail names the glTF object at fault
  too_large,      // over a limit of size or memory; `code` says which
  cancelled,      // stopped before it was done (core/cancel.h); `code` says why
};

struct RenderError : std::runtime_error {
  ErrorKind kind;
  std::string code;  // a short slug: "invalid-scene", "request-too-large", ...
  RenderError(ErrorKind k, std::string c, const std::string& detail) : std::runtime_error(safe_text(detail)), kind(k), code(std::move(c)) {}
};

inline RenderError invalid_input(const std::string& detail) { return {ErrorKind::invalid_input, "bad-request", detail}; }
inline RenderError invalid_scene(const std::string& detail) { return {ErrorKind::invalid_scene, "invalid-scene", detail}; }
inline RenderError too_large(const std::string& detail) { return {ErrorKind::too_large, "too-large", detail}; }

}  // namespace showroom
