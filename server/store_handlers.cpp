// The stores' handlers: /v1/scenes and /v1/environments.
#include "http_session.h"

#include <future>
#include <sstream>

namespace showroom::server {

// /v1/scenes: POST stores, GET lists; /v1/scenes/{id}: GET describes, DELETE removes.
void Session::scenes(Request& req, const std::string& path, http::verb m) {
  std::string id = path.size() > 11 ? path.substr(11) : "";
  if (id.empty() && m == http::verb::post) {
    Principal who = who_;
    if (req.body().empty()) throw protocol::bad_request("POST /v1/scenes needs a scene in the body");
    uint64_t bytes = 2 * req.body().size();
    SceneBody body{std::string(req[http::field::content_type]), std::move(req.body())};
    return run_on_render_thread(
        [body = std::move(body), who](RenderService& s, Renderer&) {
          std::vector<std::string> warnings;
          auto added = s.store_scene(body, warnings, who);
          nlohmann::json j = s.store().info(added.id, who);
          j["created"] = added.created;
          return std::make_pair(added.created ? http::status::created : http::status::ok, j);
        },
        req.version(), bytes, JobClass::batch);
  }
  if (m == http::verb::delete_) {
    Principal who = who_;
    return run_on_render_thread(
        [id, who](RenderService& s, Renderer&) {
          s.recall(id, who);
          s.store().info(id, who);  // 404 if it does not see it
          if (int pins = s.store().pins_lost_by_removal(id, who); pins > 0)
            throw Problem(409, "scene-in-use", "Scene in use",
                          "scene " + protocol::quote(id) + " is streamed by " + std::to_string(pins) +
                              " session(s); close them first");
          s.remove_scene(id, who);
          return std::make_pair(http::status::no_content, nlohmann::json());
        },
        req.version(), 0);
  }
  Principal who = who_;
  if (id.empty())
    return run_on_render_thread(
        [who](RenderService& s, Renderer&) { return std::make_pair(http::status::ok, s.list_scenes(who)); }, req.version(), 0);
  run_on_render_thread(
      [id, who](RenderService& s, Renderer&) {
        s.recall(id, who);
        return std::make_pair(http::status::ok, s.store().info(id, who));
      },
      req.version(), 0);
}

// /v1/environments: POST stores (201 with its id), GET lists; /v1/environments/{id}: GET
// describes, DELETE removes (409 while a stream renders with it).
void Session::environments(Request& req, const std::string& path, http::verb m) {
  std::string id = path.size() > 17 ? path.substr(17) : "";
  Principal who = who_;
  if (id.empty() && m == http::verb::post) {
    if (req.body().empty()) throw protocol::bad_request("POST /v1/environments needs a Radiance HDR or OpenEXR image in the body");
    // The file, its decoded floats (12 bytes a texel, at most 8192x4096), the first halving and
    // the GPU's staging copy (16 bytes a texel of what is kept): 32 bytes a texel bounds it.
    uint64_t bytes = req.body().size() + uint64_t(environment::kMaxWidth) * environment::kMaxHeight * 32;
    auto body = std::make_shared<std::string>(std::move(req.body()));
    std::string type(req[http::field::content_type]);
    return run_on_render_thread(
        [body, type, who](RenderService& s, Renderer& r) {
          auto added = s.environments().add(r, type, *body, who);
          nlohmann::json j = s.environments().info(added.id, who);
          j["created"] = added.created;
          return std::make_pair(added.created ? http::status::created : http::status::ok, j);
        },
        req.version(), bytes, JobClass::batch);
  }
  if (m == http::verb::delete_)
    return run_on_render_thread(
        [id, who](RenderService& s, Renderer& r) {
          s.environments().remove(r, id, who);
          return std::make_pair(http::status::no_content, nlohmann::json());
        },
        req.version(), 0);
  if (id.empty())
    return run_on_render_thread(
        [who](RenderService& s, Renderer& r) { return std::make_pair(http::status::ok, s.environments().list(who, r)); }, req.version(),
        0);
  run_on_render_thread(
      [id, who](RenderService& s, Renderer& r) {
        if (is_builtin_environment(id))
          for (auto& e : s.environments().list(who, r))
            if (e["id"] == id) return std::make_pair(http::status::ok, e);
        return std::make_pair(http::status::ok, s.environments().info(id, who));
      },
      req.version(), 0);
}

}  // namespace showroom::server
