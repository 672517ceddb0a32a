#pragma once
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "core/errors.h"
#include "text.h"

namespace showroom::protocol {

// An error the user can act on, sent as application/problem+json (RFC 9457). Thrown anywhere
// from query parsing to scene validation; the server turns it into the response. The detail is
// made valid UTF-8 without control characters here, so no detail can break the JSON it goes in
// or be cut short at a NUL; values a client sent are quoted with quote() by whoever composes it.
struct Problem : std::runtime_error {
  int status;         // HTTP status: 400 bad request, 413 too large, 422 invalid scene, ...
  std::string type;   // a short slug, sent as "urn:showroom:problem:<slug>"
  std::string title;  // summary of the problem class
  Problem(int status_, std::string type_, std::string title_, const std::string& detail)
      : std::runtime_error(safe_text(detail)), status(status_), type(std::move(type_)), title(std::move(title_)) {}
  std::string detail() const { return what(); }
  nlohmann::json to_json() const {
    return {{"type", "urn:showroom:problem:" + type}, {"title", title}, {"status", status}, {"detail", detail()}};
  }
};

inline Problem bad_request(const std::string& detail) { return {400, "bad-request", "Bad request", detail}; }

// The HTTP face of a renderer error.
inline Problem to_problem(const RenderError& e) {
  switch (e.kind) {
    case ErrorKind::invalid_input: return {400, e.code, "Bad request", e.what()};
    case ErrorKind::invalid_scene: return {422, e.code, "The scene cannot be rendered", e.what()};
    case ErrorKind::too_large:
      return {413, e.code, e.code == "request-too-large" ? "Request needs too much memory" : "Payload too large", e.what()};
    case ErrorKind::cancelled:  // a time limit or a shutdown (a client that left hears nothing)
      return {503, e.code, e.code == "time-limit" ? "Request time limit passed" : "Request stopped", e.what()};
  }
  return {500, "internal", "Internal error", e.what()};
}
inline Problem invalid_scene(const std::string& detail) { return {422, "invalid-scene", "The scene cannot be rendered", detail}; }
inline Problem too_large(const std::string& detail) { return {413, "too-large", "Payload too large", detail}; }

}  // namespace showroom::protocol
