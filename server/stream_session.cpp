// /v1/stream: one WebSocket session per configurator page. Client messages change the session's
// state (camera, variant, material factors, output, size) or ask for a pick; the session renders
// the latest state whenever it is not already rendering or sending a frame. So:
//  - latest wins: messages that arrive while a frame is in flight are folded into the state and
//    the next frame shows all of them; intermediate states are never rendered;
//  - one frame in flight per client: the next render starts only after the previous frame's
//    bytes were handed to the socket, so a slow reader never makes the server buffer frames;
//  - fairness: each session keeps at most one job in the render queue, which is FIFO, so
//    sessions take turns on the GPU;
//  - picks: answered on the session's strand from the scene's BVH (shared with the render thread,
//    immutable), never behind a job; a variant's first pick fetches its BVH through the queue.
//  - refinement: once a frame is out and no message changed the state since, the session adds
//    jittered samples of the same view, one render job each (Renderer::refine), and sends the
//    frame again at 4, 16, 64... samples, up to the state's `refine` (then stops). Each job is one
//    sample, so another session's change waits at most one sample; a message makes a job still
//    queued do nothing and a frame of the old state be dropped, and the next frame has one sample;
//  - idle: a peer that sends no message for --stream-idle-timeout-ms is closed, pings or not
//    (Beast's own timeout only covers a peer that stops answering pings);
//  - drain: on SIGTERM the session sends close 1001 (going away) after the frame it is writing.
// Everything of a session runs on its connection's strand; no locks.
#include <boost/beast/websocket.hpp>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <nlohmann/json.hpp>

#include "image_encode.h"
#include "ladder.h"
#include "server_impl.h"
#include "traced_pick.h"
#include "stream_messages.h"

namespace showroom::server {

namespace websocket = beast::websocket;
using nlohmann::json;
using protocol::Problem;

namespace {

// {"type":"error",...}: the answer to a refused message or a failed job. seq is null when the
// message had none.
json error_message(std::optional<int64_t> seq, int status, const std::string& detail) {
  return {{"type", "error"}, {"seq", seq ? json(*seq) : json(nullptr)}, {"status", status}, {"detail", protocol::safe_text(detail)}};
}

// A frame's header: what the binary message after it holds and what it cost.
json frame_header(int64_t seq, const protocol::RenderParams& params, const RenderReply& reply) {
  json facts = json::object();
  for (auto& [name, value] : reply.facts) facts[name] = value;
  json passes = json::array();
  for (auto& p : reply.passes) {
    passes.push_back({{"name", p.name}, {"ms", p.gpu_ms}});
    if (p.cpu) passes.back()["cpu"] = true;  // wall time of a CPU stage
  }
  return {{"type", "frame"},          {"seq", seq},
          {"width", params.width},    {"height", params.height},
          {"format", protocol::to_string(params.format)},
          {"content_type", reply.content_type},
          {"samples", reply.samples}, {"passes", passes},
          {"effects", reply.effects}, {"facts", facts}, {"render_ms", reply.render_ms},
          {"encode_ms", reply.encode_ms}, {"upload_ms", reply.upload_ms}, {"queue_ms", reply.queue_ms},
          {"class", to_string(reply.job_class)},
          {"scale", std::round(reply.render_scale * 1000) / 1000},  // dynamic resolution (interactive_ms)
          {"bytes", reply.body.size()}};
}

// A rendered frame encoded (on an encoder thread): its header and image, or an error message
// and no image.
std::pair<json, std::shared_ptr<std::string>> encoded_frame(RenderReply& reply, int64_t seq, const protocol::RenderParams& params) {
  try {
    reply.encode();
    return {frame_header(seq, params, reply), std::make_shared<std::string>(reply.body.begin(), reply.body.end())};
  } catch (const RenderError& e) {
    Problem p = protocol::to_problem(e);
    return {error_message(seq, p.status, p.detail()), nullptr};
  } catch (const std::exception& e) {
    return {error_message(seq, 500, e.what()), nullptr};
  }
}

// {"type":"pick",...} for what `find` finds at (x, y), or the error it throws.
template <class Find>
json pick_answer(int64_t seq, uint32_t x, uint32_t y, Find&& find) {
  try {
    PickResult hit = find();
    json j = {{"type", "pick"}, {"seq", seq}, {"x", x}, {"y", y}};
    j["node"] = hit.node ? json(*hit.node) : json(nullptr);
    j["name"] = hit.node ? json(hit.node_name) : json(nullptr);
    j["material"] = hit.material ? json(*hit.material) : json(nullptr);
    j["material_name"] = hit.material ? json(hit.material_name) : json(nullptr);
    j["position"] = hit.position ? json(*hit.position) : json(nullptr);
    j["normal"] = hit.normal ? json(*hit.normal) : json(nullptr);
    return j;
  } catch (const Problem& p) {
    return error_message(seq, p.status, p.detail());
  } catch (const std::exception& e) {
    return error_message(seq, 500, e.what());
  }
}

// The samples a path-traced frame's image holds (its pathtrace.samples fact); 0: none traced.
uint32_t traced_samples(const std::vector<std::pair<std::string, std::string>>& facts) {
  for (auto& [name, value] : facts)
    if (name == "pathtrace.samples") return uint32_t(std::strtoul(value.c_str(), nullptr, 10));
  return 0;
}

// The next frame count of a refinement that has `done` samples: 4, 16, 64, 256.
uint32_t next_refined_frame(uint32_t done) {
  uint32_t n = 4;
  while (n <= done) n *= 4;
  return n;
}

std::atomic<uint64_t> session_counter{0};

class StreamSession : public std::enable_shared_from_this<StreamSession> {
 public:
  StreamSession(beast::tcp_stream stream, Server::Impl& server, StreamScene scene, protocol::RenderParams params,
                Principal who, Slot connection, Slot stream_slot, RenderQueue::Reservation frame_memory,
                std::optional<PickTarget> picks)
      : frame_memory_(std::move(frame_memory)),
        ws_(std::move(stream)),
        idle_timer_(ws_.get_executor()),
        rest_timer_(ws_.get_executor()),
        server_(server),
        scene_(std::move(scene)),
        params_(std::move(params)),
        who_(std::move(who)),
        connection_(std::move(connection)),
        stream_slot_(std::move(stream_slot)),
        refinement_(std::make_shared<Refinement>()),
        generation_(std::make_shared<std::atomic<uint64_t>>(0)) {
    session_no_ = ++session_counter;
    pick_target_ = std::move(picks);
    refinement_->history = "@session-" + std::to_string(session_no_);
    // RenderParams::from_query already made a non-colour output EXR; colour frames keep the
    // format the URL asked for. The camera frames the bounds, as GET /v1/render does, until a
    // camera message.
    stream_format_ = params_.format;
  }
  ~StreamSession() {
    if (hooked_) server_.remove_drain_hook(hook_);
    // Unpin on the render thread, where the store lives.
    Server::Impl* srv = &server_;
    std::string id = scene_.id;
    uintptr_t session = reinterpret_cast<uintptr_t>(this);
    server_.queue->push([srv, id, who = who_, session, acc = refinement_](Renderer& r) {
      r.end_refinement(*acc);
      if (srv->service) srv->service->store().unpin(id, who), srv->service->environments().release(session);
    });
  }

  void run(Request req) {
    beast::get_lowest_layer(ws_).expires_never();  // the websocket's own timeouts take over
    websocket::stream_base::timeout t{};
    t.handshake_timeout = std::chrono::seconds(10);
    t.idle_timeout = server_.options.stream_idle_timeout;
    t.keep_alive_pings = true;
    ws_.set_option(t);
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "showroomd"); }));
    ws_.read_message_max(64 * 1024);
    std::weak_ptr<StreamSession> weak = shared_from_this();
    auto exec = ws_.get_executor();
    hook_ = server_.add_drain_hook([weak, exec] {
      net::post(exec, [weak] {
        if (auto self = weak.lock()) self->close(websocket::close_code::going_away, "the server is shutting down");
      });
    });
    hooked_ = true;
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->accepted_ = true;
      // A drain that began before the hook was registered: this session was not told.
      if (self->server_.draining) self->close(websocket::close_code::going_away, "the server is shutting down");
      if (self->closing_) return self->send_close();
      self->last_message_ = std::chrono::steady_clock::now();
      self->watch_idle();
      self->read();
      self->maybe_render();  // the first frame needs no message
    });
  }

 private:
  struct Outgoing {
    std::shared_ptr<const std::string> data;
    bool binary;
    bool ends_frame;  // the last message of a frame or pick: the next job may start
    bool continues = false;  // a frame's header: its image follows, and a close waits for it
  };

  void read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, size_t) { self->on_read(ec); });
  }

  // Closes the session when no client message came for the idle timeout; checked at a quarter of it.
  void watch_idle() {
    auto timeout = server_.options.stream_idle_timeout;
    idle_timer_.expires_after(timeout / 4);
    idle_timer_.async_wait([self = shared_from_this(), timeout](beast::error_code ec) {
      if (ec || self->closed_) return;
      // A ladder takes as long as it takes: the client waits on it, silent.
      if (!self->ladder_running_ && std::chrono::steady_clock::now() - self->last_message_ >= timeout)
        return self->close(websocket::close_code::policy_error, "no message for " + std::to_string(timeout.count()) + " ms");
      self->watch_idle();
    });
  }

  // A close frame once the frame being written is out; then the session ends.
  void close(websocket::close_code code, std::string reason) {
    if (closed_ || closing_) return;
    closing_ = true;
    close_reason_ = websocket::close_reason(code, reason.substr(0, 120));
    if (accepted_ && !writing_) send_close();  // else the handshake or the write in progress sends it
  }
  // The session is over: nothing more is written, and a ladder for it stops.
  void end() {
    closed_ = true;
    cancel_->cancel(Cancel::Reason::client_gone);
  }
  // Whose job it is, for the queue's turns: this session, of its tenant.
  JobTag tag(JobClass cls) const { return {cls, who_.tenant, session_no_ | (uint64_t(1) << 63)}; }  // apart from connections
  // Sample k of a refinement: its samples age from the first one's (job_class.h).
  JobTag refine_tag(uint32_t k) {
    if (k == 0) refine_since_ = std::chrono::steady_clock::now();
    JobTag t = tag(JobClass::refine);
    t.since = refine_since_;
    return t;
  }
  std::chrono::steady_clock::time_point refine_since_{};
  // A job's cancellation: the session's (it ends: the client left) and the job's time limit.
  std::shared_ptr<Cancel> job_cancel() const {
    return std::make_shared<Cancel>(Cancel::Clock::now() + server_.options.max_request_time, cancel_);
  }

  void send_close() {
    end();
    idle_timer_.cancel();
    rest_timer_.cancel();
    // The peer's answering close frame is waited for briefly: a drain should not hang on a peer
    // that stopped reading.
    websocket::stream_base::timeout t{};
    t.handshake_timeout = std::chrono::seconds(1);
    t.idle_timeout = server_.options.stream_idle_timeout;
    t.keep_alive_pings = true;
    ws_.set_option(t);
    ws_.async_close(close_reason_, [self = shared_from_this()](beast::error_code) {});
  }

  void on_read(beast::error_code ec) {
    if (ec) {  // closed, timed out or broken: the session ends when its last handler returns
      if (!closed_ && !closing_ && in_flight_) ++server_.cancelled_requests;  // the client left with a job queued or running
      end();
      idle_timer_.cancel();
      rest_timer_.cancel();
      return;
    }
    last_message_ = std::chrono::steady_clock::now();
    bool text = ws_.got_text();
    std::string msg = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    if (!text) error(std::nullopt, 400, "binary messages are not understood; send JSON text");
    else handle(msg);
    read();
  }

  void error(std::optional<int64_t> seq, int status, const std::string& detail) {
    send_text(protocol::json_text(error_message(seq, status, detail)), false);
  }

  // Applies one client message to the session state; errors leave the state as it was.
  void handle(const std::string& text) {
    try {
      StreamUpdate u = parse_stream_message(text, received_seq_, params_, scene_, server_.options.limits, stream_format_);
      received_seq_ = u.seq;
      // A bigger frame (size, outputs, format) is charged to the memory budget first, or refused.
      if (uint64_t bytes = stream_frame_bytes(u.params); !server_.queue->resize(frame_memory_, bytes))
        return error(u.seq, 503,
                     "the daemon's memory budget (--max-queue-mb) has no room for a " + std::to_string(u.params.width) + "x" +
                         std::to_string(u.params.height) + " frame of " + MemoryBudget::mib(bytes) + " now; the stream stays as it was");
      seq_ = u.seq;
      params_ = std::move(u.params);
      if (u.changes_frame) {
        dirty_ = true;
        moved_ = moved_ || u.moves_camera;
        refine_limit_ = 1;  // until the next frame says how far its view can be refined
        kept_bytes_ = 0;
        ++*generation_;      // a refinement job still queued does nothing
        // ... and runs next, at once: this message's frame waits on it (one job a session).
        if (refine_cancel_) refine_cancel_->cancel(Cancel::Reason::superseded);
      }
      // Answered now when the session holds the BVH of its variant; else the newest pick replaces
      // one not yet run.
      if (u.pick && !pick_now(u.seq, u.pick->first, u.pick->second)) pick_ = Pick{u.seq, u.pick->first, u.pick->second};
      if (u.ladder) ladder_ = LadderAsk{u.seq, u.ladder->effect, u.ladder->frames, u.ladder->truth};  // likewise
      maybe_render();
    } catch (const StreamMessageError& e) {
      if (e.seq) received_seq_ = *e.seq;  // a refused message still uses up its seq
      error(e.seq, e.status, e.what());
    } catch (const std::exception& e) {
      error(std::nullopt, 500, e.what());
    }
  }

  // A pick answered here, on the session's strand, by one ray against the BVH the session holds:
  // it waits for no job, however long the render thread is busy (a refinement sample, a ladder,
  // another session's frame). false when the session holds no BVH for its current variant.
  bool pick_now(int64_t seq, uint32_t x, uint32_t y) {
    if (!pick_target_ || closed_ || closing_) return false;
    protocol::RenderParams params = params_;
    params.scene = scene_.id;
    int variant;
    try {
      variant = pick_variant(*pick_target_->scene, params.frame_settings());
    } catch (const std::exception&) {
      return false;  // the queued path answers the error
    }
    if (variant != pick_target_->variant) return false;
    auto t = std::chrono::steady_clock::now();
    json j = pick_answer(seq, x, y, [&] { return pick(*pick_target_, params, x, y); });
    double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
    j["ms"] = ms;
    server_.metrics.pick(ms);
    send_text(protocol::json_text(j), false);
    return true;
  }

  // Starts the next job when nothing is in flight: a pick first (it is cheap and someone waits
  // on it), else a frame when the state changed since the last one.
  void maybe_render() {
    if (closed_ || closing_ || in_flight_) return;
    auto self = shared_from_this();
    auto exec = ws_.get_executor();
    Server::Impl* srv = &server_;
    protocol::RenderParams params = params_;
    params.scene = scene_.id;
    if (pick_) {
      Pick pk = *pick_;
      pick_.reset();
      in_flight_ = true;
      // A variant whose BVH this session does not hold yet: built (once per resident scene and
      // variant) on the render thread, then kept here for the picks after this one.
      bool queued = server_.queue->push([self, exec, srv, params, pk, who = who_](Renderer& r) {  // interactive
        std::optional<PickTarget> target;
        json j = pick_answer(pk.seq, pk.x, pk.y, [&] {
          target = srv->service->pick_target(r, params, who);
          return pick(*target, params, pk.x, pk.y);
        });
        net::post(exec, [self, text = protocol::json_text(j), target] {
          if (target) self->pick_target_ = target;
          self->send_text(text, true);
        });
      }, job_cancel(), tag(JobClass::interactive));
      if (!queued) in_flight_ = false;
      return;
    }
    if (ladder_) return run_ladder(params);
    // Dynamic resolution: a frame that answers a camera move may be smaller; the view that rests
    // after one comes at full size, refined or (without refinement) rendered again, at refine class.
    JobClass cls = JobClass::interactive;
    if (dirty_) {
      if (moved_ && params.interactive_ms) params.render_scale = dynamic_scale(params);
      moved_ = false;
    } else if (scaled_shown_ && !rested()) {
      return wait_for_rest();  // the camera may move on: no full-size work in its way yet
    } else if (scaled_shown_ && std::min(refine_limit_, params.refine) < 4) {
      cls = JobClass::refine;
      scaled_shown_ = false;
    } else {
      return maybe_refine(params);
    }
    dirty_ = false;
    in_flight_ = true;
    refined_ = 0;
    int64_t seq = seq_;
    // A path-traced frame keeps its sums under the session's name, for the refinement to resume.
    params.accumulate = refinement_->history;
    params.resume = false;
    bool queued = server_.queue->push([self, exec, srv, params, seq, cls, who = who_, job = std::make_shared<RenderSlices>(),
                                       queued_ms = 0.0](Renderer& r) mutable {
      uint32_t limit = 1;
      uint64_t kept = 0;
      uint32_t traced = 0;
      auto deliver = [self, exec](json head, std::shared_ptr<std::string> image, uint32_t limit, uint64_t kept, uint32_t traced) {
        net::post(exec, [self, text = protocol::json_text(head), head, image, limit, kept, traced] {
          // What the path tracer keeps for the session is charged from its first frame on, resting
          // or not (each frame's replaces the last); without room it is freed and not refined.
          uint64_t held = kept;
          if (kept) {
            self->sums_held_ = true;  // freed with the session, or when the refinement stops
            if (!self->server_.queue->resize(self->sums_memory_, kept)) self->release_sums(), held = 0;
          }
          if (!image) return self->send_text(text, true);
          if (!self->dirty_) {
            self->refine_limit_ = kept && !held ? 1 : limit;
            self->kept_bytes_ = held;
            if (held) {  // the first of the traced view's frames is in
              self->refined_ = 1;
              self->first_traced_ = std::max(1u, traced);
            }
          }
          self->measured(head);
          self->enqueue({std::make_shared<const std::string>(text), false, false, true});
          self->enqueue({image, true, true});
        });
      };
      std::optional<RenderReply> reply;
      try {
        // The environment this session renders with now: a DELETE of it answers 409 meanwhile.
        srv->service->environments().check_visible(params.environment.id, who);
        srv->service->environments().use(reinterpret_cast<uintptr_t>(self.get()), params.environment.id);
        // A reference's CPU rays are a slice of their own, on the queue's CPU worker (RenderSlices).
        queued_ms += srv->queue->waited_ms();
        reply = srv->service->render_slice(r, *job, SceneBody{}, params, who);
        if (!reply) return srv->queue->again(RenderSlices::beside(job));
        reply->queue_ms = queued_ms;
        reply->job_class = cls;
        srv->metrics.render(*reply, "stream", RenderService::scene_id(params));
        srv->renders++;
        // A traced view is refined by frames that add to its sums, up to `refine` times its samples.
        kept = r.accumulated_bytes(params.frame_settings());
        traced = traced_samples(reply->facts);
        limit = kept ? params.refine : r.refine_limit(params.frame_settings(), 256);
      } catch (const Problem& p) {
        return deliver(error_message(seq, p.status, p.detail()), nullptr, limit, kept, 0);
      } catch (const std::exception& e) {
        return deliver(error_message(seq, 500, e.what()), nullptr, limit, kept, 0);
      }
      // Encoded off the render thread, which takes the next job meanwhile.
      srv->queue->then([deliver, reply = std::move(*reply), params, seq, limit, kept, traced]() mutable {
        auto [head, image] = encoded_frame(reply, seq, params);
        deliver(std::move(head), std::move(image), limit, kept, traced);
      });
    }, job_cancel(), tag(cls));
    if (!queued) in_flight_ = false;
  }

  // interactive_ms: the largest scale of the full size, in steps of 1/16 from 1/4 to 1, whose cost
  // at this session's measured ms per pixel fits. The first frame measures at full size. Per
  // pixel, a frame's fixed costs weigh more at smaller scales, so the scale settles where the
  // measured frame takes interactive_ms.
  float dynamic_scale(const protocol::RenderParams& params) const {
    if (ms_per_pixel_ <= 0) return 1.0f;
    double full = ms_per_pixel_ * double(params.width) * double(params.height);
    double s = std::sqrt(*params.interactive_ms / std::max(full, 1e-9));
    return float(std::clamp(std::floor(s * 16) / 16, 0.25, 1.0));
  }
  // After a smaller frame the view has rested when no message came for 4 x interactive_ms (0.1
  // to 0.5 s): only then does full-size work (a refinement sample, the frame again) start, which
  // would hold the next move's frame for a full-size render.
  std::chrono::steady_clock::time_point rests_at() const {
    double ms = std::clamp(4 * params_.interactive_ms.value_or(25.0), 100.0, 500.0);
    return last_message_ + std::chrono::microseconds(int64_t(ms * 1000));
  }
  bool rested() const { return std::chrono::steady_clock::now() >= rests_at(); }
  void wait_for_rest() {
    rest_timer_.expires_at(rests_at());
    rest_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (!ec && !self->closed_) self->maybe_render();
    });
  }
  // A one-sample frame's header, sent: its cost per pixel rendered, and whether it was smaller.
  void measured(const json& head) {
    double scale = head.value("scale", 1.0), ms = head.value("render_ms", 0.0);
    scaled_shown_ = scale < 1.0;
    double pixels = std::max(1.0, std::round(double(params_.width) * scale) * std::round(double(params_.height) * scale));
    if (ms > 0) ms_per_pixel_ = ms_per_pixel_ > 0 ? 0.5 * ms_per_pixel_ + 0.5 * ms / pixels : ms / pixels;
  }

  // The refinement's sums held against the memory budget (`what` they are); without room, none:
  // an error message, and the view stays as `stays` says until it changes.
  bool hold_sums(uint64_t bytes, const char* what, const char* stays) {
    if (!server_.queue->resize(sums_memory_, bytes)) {
      refine_limit_ = 1;  // until the view changes
      release_sums();
      error(seq_, 503, std::string("refinement refused: ") + what + " need " + MemoryBudget::mib(bytes) +
                           " and the daemon's memory budget (--max-queue-mb) has no room now; " + stays);
      return false;
    }
    in_flight_ = true;
    sums_held_ = true;
    return true;
  }

  // A refinement job's answer on the strand, of the current view: its frame sent, or with none
  // to send the next job; a failure stops the refinement (the frame already sent stands).
  void refined(const std::string& text, const std::shared_ptr<std::string>& image, bool failed) {
    if (failed) {
      refine_limit_ = 1;
      return send_text(text, true);
    }
    if (!image) {
      in_flight_ = false;
      return maybe_render();
    }
    scaled_shown_ = false;  // the refined view is full-size
    enqueue({std::make_shared<const std::string>(text), false, false, true});
    enqueue({image, true, true});
  }

  // One sample more of the resting view, when its refinement is not done: a job of its own, so
  // that other sessions' jobs come between samples. Only the frame counts (4, 16, ...) send a frame.
  void maybe_refine(const protocol::RenderParams& params) {
    uint32_t cap = std::min(refine_limit_, params.refine);
    if (cap < 4 || refined_ >= cap) return release_sums();
    if (kept_bytes_) return refine_traced(params, cap);
    uint32_t k = refined_, count = std::min(next_refined_frame(k), cap);
    // The sums are charged to the memory budget while held; without room there is no refinement.
    if (!hold_sums(estimate_refinement_bytes(params.frame_settings()), "its sums", "the frame stays at one sample")) return;
    auto self = shared_from_this();
    auto exec = ws_.get_executor();
    Server::Impl* srv = &server_;
    uint64_t gen = generation_->load();
    int64_t seq = seq_;
    bool queued = server_.queue->push([self, exec, srv, params, seq, k, count, cap, gen, acc = refinement_,
                                       generation = generation_, who = who_](Renderer& r) {
      // The sums were freed (a refinement that was done, then given a higher cap): start over.
      bool restart = k > 0 && acc->samples != k;
      auto deliver = [self, exec, gen, restart](json head, std::shared_ptr<std::string> image, bool failed) {
        net::post(exec, [self, text = protocol::json_text(head), image, gen, failed, restart] {
          if (self->generation_->load() != gen || restart) {  // the state changed meanwhile: the old view's frame is not sent
            if (restart) self->refined_ = 0;
            self->in_flight_ = false;
            return self->maybe_render();
          }
          ++self->refined_;
          self->refined(text, image, failed);
        });
      };
      if (generation->load() != gen || restart) return deliver(json(), nullptr, false);  // a message came after this was queued
      std::optional<RenderReply> reply;
      try {
        if (k == 0) acc->samples = 0;  // the view changed since the last refinement: start over
        reply = srv->service->refine(r, params, *acc, count, who);
        if (reply) {
          reply->queue_ms = srv->queue->waited_ms();  // this sample's wait
          reply->job_class = JobClass::refine;
          srv->renders++;
          srv->metrics.render(*reply, "stream", RenderService::scene_id(params));
          if (count >= cap) r.end_refinement(*acc);  // done: its sums are not needed (release_sums is then a no-op)
        }
      } catch (const Problem& p) {
        return deliver(error_message(seq, p.status, p.detail()), nullptr, true);
      } catch (const std::exception& e) {
        return deliver(error_message(seq, 500, e.what()), nullptr, true);
      }
      if (!reply) return deliver(json(), nullptr, false);
      // Encoded off the render thread, which takes the next job meanwhile.
      srv->queue->then([deliver, reply = std::move(*reply), params, seq]() mutable {
        auto [head, image] = encoded_frame(reply, seq, params);
        bool failed = image == nullptr;
        deliver(std::move(head), std::move(image), failed);
      });
    }, refine_cancel_ = job_cancel(), refine_tag(k));
    if (!queued) in_flight_ = false;
  }

  // A path-traced view at rest: each job traces as many samples again as its first frame into
  // the sums the path tracer keeps for this session (FrameSettings::resume), on the queue's CPU
  // worker like the first; the frame goes out when the samples have doubled (2, 4, 8... times the
  // first frame's), up to `cap` times. A message makes a job stale and cancels its trace.
  void refine_traced(const protocol::RenderParams& view, uint32_t cap) {
    if (!hold_sums(kept_bytes_, "the path tracer's sums", "the frame stays as it is")) return;
    protocol::RenderParams params = view;
    params.accumulate = refinement_->history;
    params.resume = true;
    const uint32_t frames = refined_ + 1;  // the view's traced frames once this one is in
    const bool send = (frames & (frames - 1)) == 0 || frames >= cap;
    auto self = shared_from_this();
    auto exec = ws_.get_executor();
    Server::Impl* srv = &server_;
    uint64_t gen = generation_->load();
    int64_t seq = seq_;
    bool queued = server_.queue->push([self, exec, srv, params, seq, send, gen, generation = generation_, who = who_,
                                       job = std::make_shared<RenderSlices>()](Renderer& r) mutable {
      auto deliver = [self, exec, gen](json head, std::shared_ptr<std::string> image, bool failed, uint32_t traced = 0) {
        net::post(exec, [self, text = protocol::json_text(head), image, gen, failed, traced] {
          if (self->generation_->load() != gen) {  // the state changed meanwhile: the old view's frame is not sent
            self->in_flight_ = false;
            return self->maybe_render();
          }
          // Counted from the samples the image holds: sums dropped meanwhile (a release of the
          // view before) started over, and the doubling starts over with them.
          if (traced && self->first_traced_) self->refined_ = std::max(1u, traced / self->first_traced_);
          else ++self->refined_;
          self->refined(text, image, failed);
        });
      };
      if (generation->load() != gen) return deliver(json(), nullptr, false);  // a message came after this was queued
      std::optional<RenderReply> reply;
      try {
        reply = srv->service->render_slice(r, *job, SceneBody{}, params, who);
        if (!reply) return srv->queue->again(RenderSlices::beside(job));  // the trace, on the CPU worker
        reply->queue_ms = srv->queue->waited_ms();
        reply->job_class = JobClass::refine;
        srv->metrics.render(*reply, "stream", RenderService::scene_id(params));
        srv->renders++;
      } catch (const Problem& p) {
        return deliver(error_message(seq, p.status, p.detail()), nullptr, true);
      } catch (const std::exception& e) {
        return deliver(error_message(seq, 500, e.what()), nullptr, true);
      }
      const uint32_t traced = traced_samples(reply->facts);
      if (!send) return deliver(json(), nullptr, false, traced);
      srv->queue->then([deliver, reply = std::move(*reply), params, seq, traced]() mutable {
        auto [head, image] = encoded_frame(reply, seq, params);
        bool failed = image == nullptr;
        deliver(std::move(head), std::move(image), failed, traced);
      });
    }, refine_cancel_ = job_cancel(), refine_tag(refined_ - 1));
    if (!queued) in_flight_ = false;
  }

  // The ladder of an effect at the session's view, as GET /v1/ladder measures it: a
  // {"type":"ladder_progress"} message after the reference and after each rung (a ladder takes
  // seconds), then {"type":"ladder"} with the JSON of /v1/ladder, its SVG chart and a heat map
  // per rung (PNG data URLs, encoded off the render thread). This session's frames wait meanwhile;
  // other sessions' jobs run between the ladder's slices.
  void run_ladder(const protocol::RenderParams& params) {
    LadderAsk lk = *ladder_;
    ladder_.reset();
    auto self = shared_from_this();
    auto exec = ws_.get_executor();
    Server::Impl* srv = &server_;
    std::shared_ptr<const Cancel> gone = cancel_;
    // Checked and admitted as GET /v1/ladder is: the frames it renders and the errors it keeps.
    uint64_t bytes;
    try {
      bytes = check_ladder(server_.queue->effects, params, lk.effect, lk.frames, server_.options.limits, lk.truth);
    } catch (const Problem& p) {
      error(lk.seq, p.status, p.detail());
      return maybe_render();  // a frame the same message asked for still comes
    }
    auto admitted = server_.queue->admit(
        [self, exec, srv, params, lk, gone, who = who_, run = std::shared_ptr<LadderRun>()](Renderer& r) mutable {
          if (gone->cancelled()) return;  // the client left while it waited
          auto send = [self, exec](const json& j, bool last) {
            net::post(exec, [self, text = protocol::json_text(j), last] {
              if (last) self->ladder_running_ = false;
              self->send_text(text, last);
            });
          };
          struct Left {};  // the client left mid-ladder: the rest is not measured
          try {
            auto progress = [&](const LadderStep& s) {
              if (gone->cancelled()) throw Left{};
              send({{"type", "ladder_progress"}, {"seq", lk.seq}, {"effect", lk.effect}, {"step", s.name},
                    {"done", s.done}, {"total", s.total}, {"elapsed_ms", s.elapsed_ms}},
                   false);
            };
            // One render a slice (LadderRun): the job is queued again after each.
            if (!run) run = srv->service->begin_ladder(r, params, lk.effect, lk.frames, lk.truth, who);
            srv->service->ladder_step(r, *run, params, who, progress);
            if (ladder_goes_on(*srv->queue, run)) return;
            srv->queue->then([send, l = run->take(), lk] {
              try {
                json j = protocol::ladder_json(l);
                j["type"] = "ladder";
                j["seq"] = lk.seq;
                j["svg"] = protocol::ladder_svg(l);
                float top = protocol::ladder_heat_top(l);
                j["heat_top"] = top;
                json maps = json::object();
                for (auto& rung : l.rungs)
                  if (rung.abs_error.size() == size_t(l.width) * l.height) maps[rung.rung] = heat_map_url(rung, l.width, l.height, top);
                j["heat_maps"] = maps;
                send(j, true);
              } catch (const std::exception& e) {
                send(error_message(lk.seq, 500, std::string("the ladder's answer could not be encoded: ") + e.what()), true);
              }
            });
          } catch (const Left&) {
            return;
          } catch (const Problem& p) {
            send(error_message(lk.seq, p.status, p.detail()), true);
          } catch (const std::exception& e) {
            send(error_message(lk.seq, 500, e.what()), true);
          }
        },
        bytes, job_cancel(), tag(JobClass::batch));
    if (admitted == RenderQueue::Admit::tenant_full) {
      error(lk.seq, 429,
            too_many_queued(*server_.queue, JobClass::batch) + "; ask again in about " +
                std::to_string(server_.queue->retry_after_s(tag(JobClass::batch))) + " s");
      return maybe_render();
    }
    if (admitted != RenderQueue::Admit::ok) {
      error(lk.seq, 503,
            admitted == RenderQueue::Admit::stopping ? "the daemon is shutting down"
                                                     : "the render queue is full or over its memory (--max-queue-mb): ask again shortly");
      return maybe_render();
    }
    in_flight_ = true;
    ladder_running_ = true;
  }

  // A rung's heat map as a PNG data URL, at most 256 pixels on its longer side: each texel the
  // largest error of the pixels it covers, so that a one-pixel error still shows (the page shows
  // them small; a full-size map of a 4K frame would be megabytes a rung).
  static std::string heat_map_url(const LadderRung& rung, uint32_t w, uint32_t h, float top) {
    const uint32_t k = std::max(1u, (std::max(w, h) + 255) / 256), tw = (w + k - 1) / k, th = (h + k - 1) / k;
    LadderRung small;
    small.abs_error.assign(size_t(tw) * th, 0.0f);
    for (uint32_t y = 0; y < h; ++y)
      for (uint32_t x = 0; x < w; ++x) {
        float& t = small.abs_error[size_t(y / k) * tw + x / k];
        float e = rung.abs_error[size_t(y) * w + x];
        t = std::isfinite(e) ? std::max(t, e) : top;
      }
    return "data:image/png;base64," + base64(encode_png(protocol::ladder_heat_map(small, top).data(), tw, th));
  }

  static std::string base64(const std::vector<uint8_t>& in) {
    static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((in.size() + 2) / 3 * 4);
    for (size_t i = 0; i < in.size(); i += 3) {
      uint32_t v = uint32_t(in[i]) << 16 | (i + 1 < in.size() ? uint32_t(in[i + 1]) << 8 : 0) | (i + 2 < in.size() ? in[i + 2] : 0);
      out += k[v >> 18 & 63];
      out += k[v >> 12 & 63];
      out += i + 1 < in.size() ? k[v >> 6 & 63] : '=';
      out += i + 2 < in.size() ? k[v & 63] : '=';
    }
    return out;
  }

  // A refinement that stopped short of its cap (refine lowered, a view that cannot be refined, a
  // failed sample) frees its sums now, not when the session closes: 40 bytes a pixel.
  void release_sums() {
    sums_memory_.release();  // the budget's share goes with the sums
    if (!sums_held_) return;
    sums_held_ = false;
    server_.queue->push([acc = refinement_](Renderer& r) { r.end_refinement(*acc); });
  }

  void send_text(const std::string& text, bool ends_frame) {
    enqueue({std::make_shared<const std::string>(text), false, ends_frame});
  }

  void enqueue(Outgoing o) {
    if (closed_ || closing_) return;
    // Frames are bounded by in_flight_; only error replies can pile up, from a client that
    // sends bad messages faster than it reads. Beyond this it is closed.
    if (writes_.size() >= 256) {
      end();
      beast::get_lowest_layer(ws_).close();
      return;
    }
    if (!o.binary) log_answer(*o.data);
    writes_.push_back(std::move(o));
    size_t n = writes_.size(), seen = server_.stream_pending_max.load();
    while (n > seen && !server_.stream_pending_max.compare_exchange_weak(seen, n)) {
    }
    if (!writing_) write_next();
  }

  // One JSON line on stderr per answer (frame header, pick or error), as HTTP requests have: the
  // session, what it answers (seq), its status, the ms since the last message came in, and for
  // frames the samples and effects.
  void log_answer(const std::string& text) {
    if (!server_.options.log_requests) return;
    json m = json::parse(text, nullptr, false);
    if (!m.is_object()) return;
    double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - last_message_).count();
    json line = {{"stream", session_no_}, {"scene", scene_.id}, {"type", m.value("type", "")},
                 {"status", m.contains("status") ? m["status"] : json(200)}, {"ms", std::round(ms * 100) / 100}};
    if (m.contains("seq")) line["seq"] = m["seq"];
    if (m.contains("samples")) line["samples"] = m["samples"];
    if (m.contains("effects")) line["effects"] = m["effects"];
    if (m.contains("class")) line["class"] = m["class"];
    std::fprintf(stderr, "%s\n", protocol::json_text(line).c_str());
  }

  void write_next() {
    if (writes_.empty() || closed_ || (closing_ && !owe_image_)) {
      writing_ = false;
      if (closing_ && !closed_) send_close();
      return;
    }
    writing_ = true;
    Outgoing& o = writes_.front();
    ws_.binary(o.binary);
    ws_.async_write(net::buffer(*o.data), [self = shared_from_this()](beast::error_code ec, size_t) {
      Outgoing done = std::move(self->writes_.front());
      self->writes_.pop_front();
      self->owe_image_ = done.continues;
      if (ec) {
        self->end();
        self->writing_ = false;
        return;
      }
      if (done.ends_frame) {
        self->in_flight_ = false;
        self->maybe_render();
      }
      self->write_next();
    });
  }

  struct Pick {
    int64_t seq;
    uint32_t x, y;
  };
  struct LadderAsk {
    int64_t seq;
    std::string effect;
    uint32_t frames;
    LadderTruth truth;
  };

  // The session's share of the memory budget: its frame, and its refinement's sums while held.
  RenderQueue::Reservation frame_memory_, sums_memory_;
  websocket::stream<beast::tcp_stream> ws_;
  net::steady_timer idle_timer_;
  net::steady_timer rest_timer_;  // interactive_ms: until the view rests after a smaller frame
  Server::Impl& server_;
  StreamScene scene_;
  protocol::RenderParams params_;
  Principal who_;
  Slot connection_, stream_slot_;
  std::list<std::function<void()>>::iterator hook_;
  bool hooked_ = false;
  std::chrono::steady_clock::time_point last_message_;
  uint64_t session_no_ = 0;  // this daemon's count of sessions: the log lines' "stream"
  bool closing_ = false;  // a close frame goes after the write in progress
  bool accepted_ = false;  // the handshake is done: a close frame may be written
  bool owe_image_ = false;  // a frame's header went out, its image not yet
  websocket::close_reason close_reason_;
  protocol::ImageFormat stream_format_;
  beast::flat_buffer buffer_;
  int64_t seq_ = 0;           // the latest message applied: what frames report
  int64_t received_seq_ = 0;  // the latest message received
  bool dirty_ = true;  // the state changed since the last frame began
  bool moved_ = false;  // ... and the camera moved (interactive_ms)
  std::shared_ptr<Cancel> refine_cancel_;  // the last refinement sample's: a message makes it stale
  bool scaled_shown_ = false;  // the last frame sent was smaller than the full size
  double ms_per_pixel_ = 0;    // render ms per pixel rendered of this session's one-sample frames
  bool in_flight_ = false;
  bool closed_ = false;
  bool writing_ = false;
  std::optional<Pick> pick_;
  // The scene and the BVH of the variant this session picks in (from the render thread, at the
  // upgrade or with a queued pick), for picks answered on the strand.
  std::optional<PickTarget> pick_target_;
  std::optional<LadderAsk> ladder_;
  bool ladder_running_ = false;
  // Cancelled when the session ends: its jobs queued or running stop at their next slice.
  std::shared_ptr<Cancel> cancel_ = std::make_shared<Cancel>();
  std::deque<Outgoing> writes_;
  // Refinement: the samples of the resting view, kept and used on the render thread only; the
  // generation counts state changes, so that a job of an older state does nothing.
  std::shared_ptr<Refinement> refinement_;
  std::shared_ptr<std::atomic<uint64_t>> generation_;
  uint32_t refined_ = 0;       // samples of the current view accumulated (as the jobs reported)
  uint32_t refine_limit_ = 1;  // how far the current view can be refined (Renderer::refine_limit)
  uint64_t kept_bytes_ = 0;    // the current view is path-traced: the sums its refinement keeps (Renderer::accumulated_bytes)
  uint32_t first_traced_ = 0;  // ... and the samples its first frame traced
  bool sums_held_ = false;     // refinement jobs were queued since the sums were last freed
};

}  // namespace

void start_stream_session(beast::tcp_stream stream, Request req, Server::Impl& server, StreamScene scene,
                          protocol::RenderParams params, Principal who, Slot connection, Slot stream_slot,
                          RenderQueue::Reservation frame_memory, std::optional<PickTarget> picks) {
  std::make_shared<StreamSession>(std::move(stream), server, std::move(scene), std::move(params), std::move(who),
                                  std::move(connection), std::move(stream_slot), std::move(frame_memory), std::move(picks))
      ->run(std::move(req));
}

uint64_t stream_frame_bytes(const protocol::RenderParams& params) { return estimate_frame_bytes(params.frame_settings()); }

}  // namespace showroom::server
