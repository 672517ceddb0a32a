#pragma once
// showroomd's HTTP routes, defined once: the server takes its authorization, its Allow header, its
// dispatch and its metrics labels from this table, and the OpenAPI document its paths and roles.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace showroom::protocol {

enum class Route { page, healthz, metrics, openapi, effects, device, queue, render, ladder, scenes, scene, environments,
                   environment, stream };

// Who may call a method: anyone, or a token of at least this role (server/auth.h's roles, in order).
enum class Access { open, metrics, render, upload, admin };
const char* to_string(Access a);

// The id of the scene a daemon serves without an upload.
inline constexpr const char* kDefaultSceneId = "default";

struct RouteMethod {
  const char* verb;  // "GET" (HEAD is answered with it), "POST" or "DELETE"
  Access access;
  bool on_builtin = true;  // false: refused on the route's built-in ids (the default scene cannot be deleted)
  std::string operation_key() const;  // its key in an OpenAPI path item: "get"
};

struct RouteSpec {
  Route id;
  const char* path;                      // "/v1/scenes/{id}": {id} stands for one path segment
  std::vector<const char*> aliases;      // other paths to the same resource ("/index.html")
  std::vector<RouteMethod> methods;
  std::vector<const char*> builtin_ids;  // of an {id} route: the ids that are part of the daemon
  // The stream: its token is checked at the WebSocket upgrade and may come as access_token.
  bool token_at_upgrade = false;
};

const std::vector<RouteSpec>& routes();

// A request path matched against the table.
struct RouteMatch {
  const RouteSpec* spec = nullptr;
  std::string path;  // the path or alias that matched, or the pattern of an {id} route
  std::string id;    // the {id} segment
  bool builtin = false;
  // The method this path answers (GET for HEAD); nullptr: a 405.
  const RouteMethod* method(std::string_view verb) const;
  std::string allow() const;  // "GET, POST, HEAD, OPTIONS": what 405 and OPTIONS say
};
std::optional<RouteMatch> match_route(std::string_view path);

}  // namespace showroom::protocol
