// The handlers that render: /v1/render and /v1/ladder, and the render thread's JSON jobs.
#include "http_session.h"

#include <future>
#include <sstream>

namespace showroom::server {

void Session::render(Request& req, const std::string& query, http::verb m) {
  auto q = protocol::parse_query_string(query);
  auto params = protocol::RenderParams::from_query(q, server_.options.limits);
  SceneBody body;
  if (m == http::verb::post) {
    if (req.body().empty() && params.scene.empty())
      throw protocol::bad_request("POST /v1/render needs a scene in the body (GLB, glTF JSON, multipart/form-data or zip) "
                                  "or scene=ID of a stored one; GET /v1/render renders the default scene");
    if (!req.body().empty() && !params.scene.empty())
      throw protocol::bad_request("give either a scene in the body or scene=ID, not both");
    body.content_type = std::string(req[http::field::content_type]);
    body.bytes = std::move(req.body());
  }
  return enqueue_render(std::move(body), params, who_, req.version());
}

void Session::ladder(const Request& req, const std::string& query) {
  // The ladder's own keys come out first; the rest is a render query (scene, size, camera).
  auto q = protocol::parse_query_string(query);
  std::string effect = "ao", as = "json";
  uint32_t frames = 5;
  LadderTruth truth = LadderTruth::automatic;
  if (auto it = q.find("effect"); it != q.end()) effect = it->second, q.erase(it);
  if (auto it = q.find("truth"); it != q.end()) {
    auto t = ladder_truth_from(it->second);
    if (!t) throw protocol::bad_request("truth must be auto, model, path or direct, got " + protocol::quote(it->second));
    truth = *t;
    q.erase(it);
  }
  if (auto it = q.find("format"); it != q.end()) {
    as = it->second;
    q.erase(it);
    if (as != "json" && as != "svg") throw protocol::bad_request("format must be json or svg for the ladder, got " + protocol::quote(as));
  }
  if (auto it = q.find("frames"); it != q.end()) {
    const std::string& v = it->second;
    if (v.empty() || v.size() > 3 || !std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; }) ||
        std::stoi(v) < 1 || std::stoi(v) > int(kMaxLadderFrames))
      throw protocol::bad_request("frames must be an integer in 1.." + std::to_string(kMaxLadderFrames) + ", got " + protocol::quote(v));
    frames = uint32_t(std::stoi(v));
    q.erase(it);
  }
  auto params = protocol::RenderParams::from_query(q, server_.options.limits);
  // Answered now, not after the ladder queued ahead of it: the effect, the frames, the memory.
  uint64_t bytes = check_ladder(server_.queue->effects, params, effect, frames, server_.options.limits, truth);
  return enqueue_ladder(params, effect, frames, truth, as == "svg", bytes, req.version());
}

// `cls`: interactive for what answers at once; batch for an upload (a scene's decode, an
// environment's prefilter).
void Session::run_on_render_thread(Op op, unsigned version, uint64_t bytes, JobClass cls) {
  auto cancel = watched_cancel();
  auto self = shared_from_this();
  auto exec = stream_.get_executor();
  Server::Impl* srv = &server_;
  auto admitted = server_.queue->admit(
      [self, exec, srv, op = std::move(op), version](Renderer& r) {
        Response res;
        try {
          auto [status, j] = op(*srv->service, r);
          res = Response{status, version};
          if (status != http::status::no_content) {
            res.set(http::field::content_type, "application/json");
            res.body() = protocol::json_text(j) + "\n";
          }
        } catch (const MethodNotAllowed& p) {
          res = problem_response(p, version, true);
          res.set(http::field::allow, p.allow);
        } catch (const Problem& p) {
          res = problem_response(p, version, true);
        } catch (const std::exception& e) {
          res = problem_response(Problem(500, "internal", "Internal error", e.what()), version, true);
        }
        net::post(exec, [self, res = std::move(res)]() mutable { self->send(std::move(res)); });
      },
      bytes, cancel, tag(cls));
  if (admitted != RenderQueue::Admit::ok) send(busy(admitted, version, cls));
}

void Session::enqueue_render(SceneBody body, protocol::RenderParams params, Principal who, unsigned version) {
  Server::Impl* srv = &server_;
  // Its body and its frame; what the scene decodes to is checked against --max-request-mb on the way.
  uint64_t bytes = body.bytes.size() + (params.explain ? 0 : estimate_frame_bytes(params.frame_settings()));
  JobClass cls = render_class(params, server_.queue->effects);
  // A reference's CPU rays are a slice of their own, on the queue's CPU worker (RenderSlices).
  enqueue_job("renderer", bytes, version, cls,
              [srv, body = std::move(body), params, who, version, cls, job = std::make_shared<RenderSlices>(),
               queued_ms = 0.0](Renderer& r) mutable -> std::function<Response()> {
    queued_ms += srv->queue->waited_ms();
    std::optional<RenderReply> slice = srv->service->render_slice(r, *job, body, params, who);
    if (!slice) {
      srv->queue->again(RenderSlices::beside(job));
      return nullptr;
    }
    RenderReply rendered = std::move(*slice);
    rendered.queue_ms = queued_ms;  // every slice's wait
    rendered.job_class = cls;
    if (!params.explain) srv->metrics.render(rendered, "http", body.bytes.empty() ? RenderService::scene_id(params) : "");
    srv->renders++;
    return [reply = std::move(rendered), version]() mutable { return render_response(reply, version); };
  });
}

// A rendered frame's answer: encoded here, off the render thread.
Response Session::render_response(RenderReply& reply, unsigned version) {
  reply.encode();
  Response res{http::status::ok, version};
  res.set(http::field::content_type, reply.content_type);
  std::ostringstream timing;
  for (size_t i = 0; i < reply.passes.size(); ++i)
    timing << (i ? ", " : "") << reply.passes[i].name << ";dur=" << reply.passes[i].gpu_ms << (reply.passes[i].cpu ? ";desc=\"cpu\"" : "");
  if (reply.samples > 1) timing << ", samples;desc=\"" << reply.samples << "\"";  // the durations sum over them
  for (auto& [name, value] : reply.facts) timing << ", " << name << ";desc=\"" << value << "\"";
  if (!reply.passes.empty()) {  // a frame (explain renders none): its passes, and its wait before the GPU
    timing << ", queue;dur=" << reply.queue_ms;
    res.set("Server-Timing", timing.str());
  }
  if (reply.transient_bytes) res.set("X-Showroom-Transient-Bytes", std::to_string(reply.transient_bytes));
  std::string effects;  // "ao=hbao-8"; "none" when no effect ran
  for (auto& [name, rung] : reply.effects) effects += (effects.empty() ? "" : ", ") + name + "=" + rung;
  res.set("X-Showroom-Effects", effects.empty() ? "none" : effects);
  res.set("X-Showroom-Class", to_string(reply.job_class));
  std::ostringstream stages;
  stages << "import;dur=" << reply.import_ms << ", upload;dur=" << reply.upload_ms << ", render;dur=" << reply.render_ms
         << ", encode;dur=" << reply.encode_ms;
  res.set("X-Showroom-Stages", stages.str());
  size_t shown = 0;
  for (const auto& w : reply.warnings) {
    if (++shown > 20) break;
    res.insert(http::field::warning, "299 showroomd \"" + header_safe(protocol::printable(w, 400)) + "\"");
  }
  res.body().assign(reply.body.begin(), reply.body.end());
  return res;
}

}  // namespace showroom::server
