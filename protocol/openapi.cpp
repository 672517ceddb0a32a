// The OpenAPI 3.1 document of showroomd's HTTP API (GET /v1/openapi.json). The render parameters
// come from the option table, so the document cannot drift from the parser.
#include "core/ladder.h"
#include "options.h"
#include "render_params.h"
#include "routes.h"

#include <stdexcept>

namespace showroom::protocol {

namespace {
using nlohmann::json;
using Kind = OptionSpec::Kind;

json schema_of(const OptionSpec& o, const Limits& limits) {
  switch (o.kind) {
    case Kind::integer: return {{"type", "integer"}, {"minimum", o.min}, {"maximum", o.upper(limits)}};
    case Kind::number: return {{"type", "number"}, {"minimum", o.min}, {"maximum", o.max}};
    case Kind::vec3:
      return {{"type", "string"}, {"pattern", "^[^,]+,[^,]+,[^,]+$"},
              {"description", "three decimal numbers x,y,z, each of magnitude at most 1e30"}};
    case Kind::choice:
    case Kind::flag: return {{"type", "string"}, {"enum", o.choices}};
    case Kind::list: return {{"type", "string"}, {"description", "a comma list of: " + o.range(limits)}, {"x-choices", o.choices}};
    case Kind::text: return {{"type", "string"}, {"minLength", 1}};
    case Kind::map: return {{"type", "string"}, {"pattern", "^[a-z0-9_-]+:[a-z0-9_-]+(,[a-z0-9_-]+:[a-z0-9_-]+)*$"}};
  }
  return {{"type", "string"}};
}

json parameter(const OptionSpec& o, const Limits& limits) {
  json p = {{"name", o.name}, {"in", "query"}, {"required", false}, {"description", o.help}, {"schema", schema_of(o, limits)}};
  if (!o.default_text.empty()) p["schema"]["x-default"] = o.default_text;
  return p;
}

json problem_response(const std::string& what) {
  return {{"description", what}, {"content", {{"application/problem+json", {{"schema", {{"$ref", "#/components/schemas/Problem"}}}}}}}};
}

json json_response(const std::string& what) { return {{"description", what}, {"content", {{"application/json", json::object()}}}}; }

// The problems the daemon answers, by type slug (urn:showroom:problem:<slug>).
json problem_types() {
  return {{"bad-request", 400},         {"unauthorized", 401},         {"forbidden", 403},
          {"origin-not-allowed", 403},  {"host-not-allowed", 403},     {"not-found", 404},
          {"no-such-scene", 404},       {"method-not-allowed", 405},   {"timeout", 408},
          {"scene-in-use", 409},        {"too-large", 413},            {"request-too-large", 413},
          {"unsupported-media-type", 415}, {"invalid-scene", 422},     {"upgrade-required", 426},
          {"headers-too-large", 431},   {"internal", 500},             {"render-failed", 500},
          {"busy", 503},                {"draining", 503},             {"store-full", 507},
          {"invalid-environment", 422}, {"environment-in-use", 409},   {"too-many-environments", 507},
          {"tenant-quota", 507},        {"time-limit", 503},           {"shutting-down", 503},
          {"client-gone", 503},         {"too-many-queued", 429},
          {"superseded", 503}};
}
}  // namespace

nlohmann::json openapi_document(const Limits& limits) {
  json render_params = json::array(), stream_params = json::array(), stream_messages = json::array();
  for (auto& o : render_options()) {
    if (!o.stream_only) render_params.push_back(parameter(o, limits));
    if (o.stream_url) stream_params.push_back(parameter(o, limits));
    if (o.stream_message) {
      // A message takes the query text as a JSON string, or a number as written, and `effects`
      // an object too ({"ao": "hbao-8"}); budget_ms takes "off".
      json m = parameter(o, limits);
      m.erase("in");
      m.erase("required");
      json as_text = {{"type", "string"}, {"description", "the query parameter's text"}};
      if (o.kind == OptionSpec::Kind::map)
        m["schema"] = {{"oneOf", {m["schema"], {{"type", "object"}, {"additionalProperties", {{"type", "string"}}}}}}};
      else if (m["schema"].value("type", "") != "string")
        m["schema"] = {{"oneOf", {m["schema"], as_text}}};
      stream_messages.push_back(m);
    }
  }
  stream_params.push_back({{"name", "access_token"}, {"in", "query"}, {"required", false},
                           {"description", "the bearer token, for browsers that cannot set Authorization on a WebSocket"},
                           {"schema", {{"type", "string"}}}});
  json errors = {{"4XX", problem_response("a problem (RFC 9457); see components.x-problem-types")},
                 {"5XX", problem_response("a problem: the daemon is busy, draining or failed")}};
  auto with_errors = [&](json responses) {
    responses.update(errors);
    return responses;
  };
  json scene_body = {{"required", true},
                     {"content",
                      {{"model/gltf-binary", json::object()},
                       {"model/gltf+json", json::object()},
                       {"multipart/form-data", {{"description", "a .gltf and the files it names; each part's filename is its path"}}},
                       {"application/zip", json::object()}}}};
  json image_types = {{"application/json", {{"description", "with explain=1: the frame graph"}}}};
  for (ImageFormat f : kImageFormats) image_types[content_type(f)] = json::object();  // every format= a render answers
  json image = {{"description", "the frame"}, {"content", image_types}};
  json render_get = {{"summary", "Render the default scene or a stored one"},
                     {"parameters", render_params},
                     {"responses", with_errors({{"200", image}})}};
  json render_post = {{"summary", "Render the scene in the body"},
                      {"parameters", render_params},
                      {"requestBody", scene_body},
                      {"responses", with_errors({{"200", image}})}};
  json scene_id = {{"name", "id"}, {"in", "path"}, {"required", true}, {"schema", {{"type", "string"}}}};
  // Each route's operations, by the route table's path and method (lower case); the table says
  // which exist, who may call them and which ids are built in.
  json operations = {
        {"/", {{"get", {{"summary", "The configurator page (also at /index.html)"},
                        {"responses", {{"200", {{"description", "the page"}, {"content", {{"text/html", json::object()}}}}}}}}}}},
        {"/metrics", {{"get", {{"summary", "Prometheus metrics (any token; a metrics token at least)"},
                               {"responses", with_errors({{"200", {{"description", "text exposition format 0.0.4"},
                                                                   {"content", {{"text/plain", json::object()}}}}}})}}}}},
        {"/healthz", {{"get", {{"summary", "Liveness, queue, memory and validation counters"},
                               {"responses", {{"200", json_response("status")}}}}}}},
        {"/v1/openapi.json", {{"get", {{"summary", "This document"},
                                       {"responses", {{"200", json_response("OpenAPI 3.1")}}}}}}},
        {"/v1/render", {{"get", render_get}, {"post", render_post}}},
        {"/v1/scenes", {{"get", {{"summary", "The stored scenes this token sees"}, {"responses", with_errors({{"200", json_response("list")}})}}},
                        {"post", {{"summary", "Store a scene (upload role)"}, {"requestBody", scene_body},
                                  {"responses", with_errors({{"200", json_response("already stored")},
                                                             {"201", json_response("stored")}})}}}}},
        {"/v1/scenes/{id}",
         {{"get", {{"summary", "A stored scene: nodes, materials, cameras, variants, bounds"}, {"parameters", {scene_id}},
                   {"responses", with_errors({{"200", json_response("scene")}})}}},
          {"delete", {{"summary", "Remove a stored scene: an uploader its own, an admin any"}, {"parameters", {scene_id}},
                      {"responses", with_errors({{"204", {{"description", "removed"}}}})}}}}},
        {"/v1/environments",
         {{"get", {{"summary", "The environments this token sees, the built-in studio and none among them"},
                   {"responses", with_errors({{"200", json_response("list")}})}}},
          {"post", {{"summary", "Store an equirectangular HDR environment (upload role), prefiltered once; at most 8192x4096; a "
                                "negative, NaN or infinite texel is a 422 that names it"},
                    {"requestBody", {{"required", true}, {"content", {{"image/vnd.radiance", json::object()}, {"image/x-exr", json::object()}}}}},
                    {"responses", with_errors({{"200", json_response("already stored")}, {"201", json_response("stored: id, size, prefilter_ms")}})}}}}},
        {"/v1/environments/{id}",
         {{"get", {{"summary", "An environment: size, decode and prefilter times, streams using it"}, {"parameters", {scene_id}},
                   {"responses", with_errors({{"200", json_response("environment")}})}}},
          {"delete", {{"summary", "Remove an environment: an uploader its own, an admin any; 409 while a stream renders with it"}, {"parameters", {scene_id}},
                      {"responses", with_errors({{"204", {{"description", "removed"}}}})}}}}},
        {"/v1/stream", {{"get", {{"summary", "The configurator WebSocket (Upgrade: websocket)"},
                                 {"parameters", stream_params},
                                 // The option-table keys a stream message may set ({"seq": N, KEY: value}),
                                 // beside camera, variant, material, output, size and pick.
                                 {"x-stream-messages", stream_messages},
                                 {"responses", with_errors({{"101", {{"description", "switching to the stream protocol"}}}})}}}}},
        {"/v1/device", {{"get", {{"summary", "The Vulkan device and driver (admin role)"},
                                 {"responses", with_errors({{"200", json_response("device")}})}}}}},
        {"/v1/queue", {{"get", {{"summary", "The render queue (admin role): per job class (interactive, refine, batch) and tenant, "
                                             "the jobs waiting and the oldest one's wait; the running job; the jobs on the CPU worker"},
                                {"responses", with_errors({{"200", json_response("queue")}})}}}}},
        {"/v1/ladder",
         {{"get", {{"summary", "Every rung of an effect (or the quality levels: effect=quality) on one frame: its cost and its error "
                               "(RMSE, PSNR, max, SSIM) against the truth; effect= (default ao), frames= (1.." +
                                   std::to_string(kMaxLadderFrames) +
                                   ", default 5), truth=auto|path|direct|model (auto: the path tracer for effects on light, "
                                   "else the effect's reference rung), format=json|svg, and the render parameters for scene, size "
                                   "and camera; a rung no cheaper and no more accurate than another says dominated_by"},
                   {"responses", with_errors({{"200", json_response("the ladder, or its SVG chart with format=svg")}})}}}}},
        {"/v1/effects", {{"get", {{"summary", "The effects: their rungs with parameters and the rung each quality level picks"},
                                  {"responses", with_errors({{"200", json_response("effects")}})}}}}}};
  json paths = json::object();
  for (const RouteSpec& r : routes()) {
    if (!operations.contains(r.path)) throw std::logic_error(std::string("OpenAPI: no operations for route ") + r.path);
    for (const RouteMethod& m : r.methods) {
      const std::string verb = m.operation_key();
      json op = operations[r.path].value(verb, json());
      if (op.is_null()) throw std::logic_error("OpenAPI: no " + verb + " operation for route " + r.path);
      op["x-role"] = to_string(m.access);
      if (m.access == Access::open) op["security"] = json::array();
      if (!m.on_builtin && !r.builtin_ids.empty()) {
        std::string ids;
        for (const char* b : r.builtin_ids) ids += std::string(ids.empty() ? "" : ", ") + b;
        op["x-not-for-builtin-ids"] = ids;
      }
      paths[r.path][verb] = op;
    }
    operations.erase(r.path);
  }
  if (!operations.empty()) throw std::logic_error("OpenAPI: operations for a path no route has: " + operations.begin().key());
  json doc = {
      {"openapi", "3.1.0"},
      {"info", {{"title", "showroomd"}, {"version", "0.1.0"},
                {"description", "A headless Vulkan rendering server: glTF in, frames and AOVs out."}}},
      {"security", json::array({json::object(), {{"bearer", json::array()}}})},
      {"paths", paths},
      {"components",
       {{"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}},
        {"schemas",
         {{"Problem",
           {{"type", "object"},
            {"properties", {{"type", {{"type", "string"}}}, {"title", {{"type", "string"}}}, {"status", {{"type", "integer"}}},
                            {"detail", {{"type", "string"}}}}},
            {"required", {"type", "title", "status", "detail"}}}}}},
        {"x-problem-types", problem_types()}}}};
  return doc;
}

}  // namespace showroom::protocol
