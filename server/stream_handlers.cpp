// /v1/stream: the WebSocket upgrade, checked and pinned on the render thread, then handed to a
// stream session.
#include "http_session.h"

#include <future>
#include <sstream>

namespace showroom::server {

void Session::stream(Request& req, const std::string& query, std::string_view origin) {
  if (!beast::websocket::is_upgrade(req))
    throw Problem(426, "upgrade-required", "Upgrade required", "/v1/stream is a WebSocket; connect with Upgrade: websocket");
  // Browsers send the Origin of the page; a page of another site may not open a stream.
  if (!origin.empty() && origin_.empty())
    throw Problem(403, "origin-not-allowed", "Origin not allowed",
                  "WebSocket upgrades from origin " + protocol::quote(origin) + " are not allowed (--allow-origin)");
  auto q = protocol::parse_query_string(query);
  // A browser cannot set Authorization on a WebSocket: the token may come as access_token (RFC 6750 2.3).
  std::string token = q.count("access_token") ? q["access_token"] : "";
  q.erase("access_token");
  Principal who = require(req, Role::render, token);
  if (!q.count("scene")) throw protocol::bad_request("/v1/stream needs scene=ID of a stored scene (POST /v1/scenes)");
  for (auto& [k, v] : q)
    if (auto* o = protocol::find_option(k); !o || !o->stream_url) {
      std::string known;
      for (auto& x : protocol::render_options())
        if (x.stream_url) known += x.name + ", ";
      throw protocol::bad_request("unknown parameter " + protocol::quote(k) + " for /v1/stream; known: " + known + "access_token");
    }
  auto params = protocol::RenderParams::from_query(q, server_.options.limits, true);
  if (params.format == protocol::ImageFormat::exr && params.color_only())
    throw protocol::bad_request("/v1/stream sends format=png, jpeg or webp frames");
  if (server_.draining) throw Problem(503, "draining", "Shutting down", "the daemon is shutting down");
  // The slot is taken now, atomically: concurrent upgrades cannot pass the limit.
  Slot slot = Slot::take(server_.streams, server_.options.max_streams);
  if (!slot)
    throw Problem(503, "busy", "Too many streams",
                  "the daemon serves " + std::to_string(server_.options.max_streams) + " streams already (--max-streams)");
  // And its frames' memory: --max-streams alone allowed more than the machine has.
  const uint64_t need = stream_frame_bytes(params);
  auto memory = server_.queue->reserve(need);
  if (!memory)
    throw Problem(503, "busy", "Out of memory for a stream",
                  "a " + std::to_string(params.width) + "x" + std::to_string(params.height) + " stream needs " +
                      MemoryBudget::mib(need) + " and the daemon's memory budget (--max-queue-mb, " +
                      MemoryBudget::mib(server_.queue->memory_limit()) + ") holds " +
                      MemoryBudget::mib(server_.queue->admitted_bytes()) + " already; retry shortly or ask for a smaller size");
  return open_stream(std::move(req), params, std::move(who), std::move(slot), std::move(*memory));
}

// Checks and pins the scene on the render thread, then hands the connection to a stream session.
void Session::open_stream(Request req, protocol::RenderParams params, Principal who, Slot stream_slot, RenderQueue::Reservation memory) {
  auto self = shared_from_this();
  auto exec = stream_.get_executor();
  Server::Impl* srv = &server_;
  unsigned version = req.version();
  auto shared_req = std::make_shared<Request>(std::move(req));
  auto slot = std::make_shared<Slot>(std::move(stream_slot));
  auto reserved = std::make_shared<RenderQueue::Reservation>(std::move(memory));
  bool queued = server_.queue->try_push([self, exec, srv, params, who, shared_req, version, slot, reserved](Renderer& r) {
    std::optional<Problem> problem;
    StreamScene info;
    std::optional<PickTarget> picks;
    try {
      srv->service->recall(params.scene, who);
      const scene::Scene& sc = srv->service->store().scene(params.scene, who);
      if (!params.variant.empty() && sc.variant_index(params.variant) < 0)
        throw protocol::bad_request("the scene has no variant " + protocol::quote(params.variant));
      info = stream_scene_of(params.scene, sc);
      picks = srv->service->pick_target(r, params, who);  // its BVH: picks are answered off the queue
    } catch (const Problem& p) {
      problem = p;
    } catch (const std::exception& e) {
      problem = Problem(500, "internal", "Internal error", e.what());
    }
    if (!problem) srv->service->store().pin(params.scene, who);  // last: nothing after it can throw
    net::post(exec, [self, problem, info, params, who, shared_req, version, slot, reserved, picks]() mutable {
      // A drain that began while the job ran has already told the sessions it knows.
      if (!problem && self->server_.draining) {
        auto id = info.id;
        self->server_.queue->push([srv = &self->server_, id, who](Renderer&) {
          if (srv->service) srv->service->store().unpin(id, who);
        });
        problem = Problem(503, "draining", "Shutting down", "the daemon is shutting down");
      }
      if (problem) {
        self->keep_ = false;
        return self->send(problem_response(*problem, version, false));
      }
      self->disarm();
      start_stream_session(std::move(self->stream_), std::move(*shared_req), self->server_, std::move(info), params, who,
                           std::move(self->connection_), std::move(*slot), std::move(*reserved), std::move(picks));
    });
  }, nullptr, tag(JobClass::interactive));
  if (!queued) send(busy(RenderQueue::Admit::full, version));
}

}  // namespace showroom::server
