#include "routes.h"

namespace showroom::protocol {

const char* to_string(Access a) {
  switch (a) {
    case Access::open: return "open";
    case Access::metrics: return "metrics";
    case Access::render: return "render";
    case Access::upload: return "upload";
    case Access::admin: return "admin";
  }
  return "render";
}

const std::vector<RouteSpec>& routes() {
  using A = Access;
  // An uploader deletes its own scenes and environments (the stores see to whose); an admin any.
  static const std::vector<RouteSpec> table = {
      {Route::page, "/", {"/index.html"}, {{"GET", A::open}}},
      {Route::healthz, "/healthz", {}, {{"GET", A::open}}},
      {Route::openapi, "/v1/openapi.json", {}, {{"GET", A::open}}},
      {Route::effects, "/v1/effects", {}, {{"GET", A::open}}},
      // What the daemon serves and how busy it is: a scraper's token (metrics) the least.
      {Route::metrics, "/metrics", {}, {{"GET", A::metrics}}},
      {Route::device, "/v1/device", {}, {{"GET", A::admin}}},
      {Route::queue, "/v1/queue", {}, {{"GET", A::admin}}},
      {Route::render, "/v1/render", {}, {{"GET", A::render}, {"POST", A::render}}},
      {Route::ladder, "/v1/ladder", {}, {{"GET", A::render}}},
      {Route::scenes, "/v1/scenes", {}, {{"GET", A::render}, {"POST", A::upload}}},
      {Route::scene, "/v1/scenes/{id}", {}, {{"GET", A::render}, {"DELETE", A::upload, false}}, {kDefaultSceneId}},
      {Route::environments, "/v1/environments", {}, {{"GET", A::render}, {"POST", A::upload}}},
      {Route::environment, "/v1/environments/{id}", {}, {{"GET", A::render}, {"DELETE", A::upload, false}}, {"studio", "none"}},
      {Route::stream, "/v1/stream", {}, {{"GET", A::render}}, {}, true},
  };
  return table;
}

std::optional<RouteMatch> match_route(std::string_view path) {
  for (const RouteSpec& r : routes()) {
    std::string_view pattern = r.path;
    if (auto brace = pattern.find("{id}"); brace != std::string_view::npos) {
      std::string_view prefix = pattern.substr(0, brace);
      if (path.size() <= prefix.size() || path.substr(0, prefix.size()) != prefix) continue;
      std::string_view id = path.substr(prefix.size());
      if (id.find('/') != std::string_view::npos) continue;
      RouteMatch m{&r, r.path, std::string(id), false};
      for (const char* b : r.builtin_ids) m.builtin = m.builtin || id == b;
      return m;
    }
    if (path == pattern) return RouteMatch{&r, r.path, {}, false};
    for (const char* a : r.aliases)
      if (path == a) return RouteMatch{&r, a, {}, false};
  }
  return std::nullopt;
}

std::string RouteMethod::operation_key() const {
  std::string key = verb;
  for (char& c : key) c = char(c - 'A' + 'a');  // the verbs are upper-case ASCII
  return key;
}

const RouteMethod* RouteMatch::method(std::string_view verb) const {
  if (verb == "HEAD") verb = "GET";
  for (const RouteMethod& m : spec->methods)
    if (verb == m.verb && (m.on_builtin || !builtin)) return &m;
  return nullptr;
}

std::string RouteMatch::allow() const {
  std::string s;
  for (const RouteMethod& m : spec->methods)
    if (m.on_builtin || !builtin) s += std::string(m.verb) + ", ";
  // The stream is an upgrade: a HEAD has nothing to answer with.
  if (method("GET") && !spec->token_at_upgrade) s += "HEAD, ";
  return s + "OPTIONS";
}

}  // namespace showroom::protocol
