#pragma once
// The HTTP session (one per connection, Boost.Beast's advanced server: a strand, explicit limits):
// reading, limits, authorization and dispatch through the route table (http_session.cpp), and
// the handlers by area: render_handlers.cpp (render, ladder), store_handlers.cpp (scenes,
// environments), stream_handlers.cpp (the WebSocket upgrade). Internal to server/.
#include <boost/beast/websocket.hpp>

#include <atomic>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "ladder.h"
#include "options.h"
#include "routes.h"
#include "server_impl.h"

namespace showroom::server {

using protocol::Problem;


// A 405 that says what the resource answers (RFC 9110 15.5.6: Allow is required).
struct MethodNotAllowed : Problem {
  std::string allow;
  explicit MethodNotAllowed(std::string allowed)
      : Problem(405, "method-not-allowed", "Method not allowed", "this resource answers " + allowed), allow(std::move(allowed)) {}
};

struct Unauthorized : Problem {
  bool bad_token;
  explicit Unauthorized(bool bad)
      : Problem(401, "unauthorized", "Unauthorized",
                bad ? "the bearer token is not valid" : "this resource needs an Authorization: Bearer token"),
        bad_token(bad) {}
};

inline bool iequals_prefix(std::string_view s, std::string_view prefix) {
  if (s.size() < prefix.size()) return false;
  for (size_t i = 0; i < prefix.size(); ++i)
    if (std::tolower((unsigned char)s[i]) != std::tolower((unsigned char)prefix[i])) return false;
  return true;
}

// The host[:port] of an Origin ("http://127.0.0.1:8080"), or empty.
inline std::string origin_host(std::string_view origin) {
  for (std::string_view scheme : {"http://", "https://"})
    if (iequals_prefix(origin, scheme)) return std::string(origin.substr(scheme.size()));
  return {};
}

inline bool same_host(std::string_view a, std::string_view b) {
  return a.size() == b.size() && iequals_prefix(a, b);
}

inline std::atomic<uint64_t> client_counter{0};  // connections, for the render queue's turns

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, Server::Impl& server, Slot connection)
      : stream_(std::move(socket)), timer_(stream_.get_executor()), server_(server), connection_(std::move(connection)) {}
  ~Session() {
    release_body();
    if (hooked_) server_.remove_drain_hook(hook_);
  }

  void start();

 private:
  void arm(std::chrono::milliseconds d);
  void disarm();
  void read_header(bool first);
  void on_header(beast::error_code ec);
  void read_body();
  void on_request();
  void answer_problem(const Problem& p, unsigned version);
  void release_body();

  // What can be decided from the header alone: the Host (DNS rebinding), the Origin, the token
  // and its role, and whether the daemon has room for the body.
  void check_header(const Request& req);

  // The role a route's method needs (protocol/routes.h), or nothing when it is open.
  static std::optional<Role> role_for(protocol::Access a);
  static bool is_loopback_host(std::string_view host);
  bool origin_allowed(std::string_view origin, std::string_view host) const;

  // The principal of the request, or a 401 or 403 when it may not do what `needed` allows.
  Principal require(const Request& req, Role needed, std::string_view query_token = {});

  // `match`: the request's path in the route table (on_request matched it for the metrics label).
  void route(Request& req, const std::optional<protocol::RouteMatch>& match);
  void page(const Request& req);
  void metrics(const Request& req);
  void render(Request& req, const std::string& query, http::verb m);
  void ladder(const Request& req, const std::string& query);
  void stream(Request& req, const std::string& query, std::string_view origin);
  void options(const Request& req, const std::string& allow);

  // Runs `op` on the render thread (where the store lives) and answers its JSON.
  using Op = std::function<std::pair<http::status, nlohmann::json>(RenderService&, Renderer&)>;
  // `cls`: interactive for what answers at once; batch for an upload (a scene's decode, an
  // environment's prefilter).
  void run_on_render_thread(Op op, unsigned version, uint64_t bytes, JobClass cls = JobClass::interactive);

  // Whose job it is, for the queue's turns: this connection, of the request's tenant.
  JobTag tag(JobClass cls) const { return {cls, who_.tenant, client_id_}; }

  // /v1/scenes: POST stores, GET lists; /v1/scenes/{id}: GET describes, DELETE removes.
  void scenes(Request& req, const std::string& path, http::verb m);

  // /v1/environments: POST stores (201 with its id), GET lists; /v1/environments/{id}: GET
  // describes, DELETE removes (409 while a stream renders with it).
  void environments(Request& req, const std::string& path, http::verb m);

  // Checks and pins the scene on the render thread, then hands the connection to a stream session.
  void open_stream(Request req, protocol::RenderParams params, Principal who, Slot stream_slot, RenderQueue::Reservation memory);

  // The cancellation of the request about to be queued: its time limit (--max-request-s) from
  // now, and the client hanging up, which the socket is watched for until the answer goes out
  // (readable with nothing to read: the peer closed; bytes: a pipelined request, the client is there).
  std::shared_ptr<Cancel> watched_cancel();
  Response busy(RenderQueue::Admit why, unsigned version, JobClass cls = JobClass::interactive) const;
  Problem body_too_large() const;
  static Problem timeout(const char* what);

  // Open to all, so it says what a load balancer needs and nothing about the driver.
  nlohmann::json health() const;

  // Admin only: what identifies the driver (and so its known bugs) to a caller.
  nlohmann::json device() const;

  // What `build` answers, or the problem it throws as the answer.
  template <class Build>
  static Response guarded(const char* what, unsigned version, Build&& build) {
    try {
      return build();
    } catch (const Problem& p) {
      return problem_response(p, version, true);
    } catch (const RenderError& e) {
      return problem_response(protocol::to_problem(e), version, true);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "showroomd: %s failed: %s\n", what, e.what());
      return problem_response(Problem(500, "render-failed", "Render failed", std::string("the ") + what + " failed: " + e.what()),
                              version, true);
    }
  }

  // A job for the render thread: `make` does the GPU's part there and returns the rest of the
  // answer, which runs on an encoder thread (RenderQueue::then: encoding, headers). Whatever
  // either throws becomes a problem; the answer goes back through this session's executor.
  template <class Make>
  void enqueue_job(const char* what, uint64_t bytes, unsigned version, JobClass cls, Make make) {
    auto cancel = watched_cancel();
    auto self = shared_from_this();
    auto exec = stream_.get_executor();
    auto admitted = server_.queue->admit(
        [self, exec, what, version, make = std::move(make)](Renderer& r) mutable {
          auto deliver = [self, exec](Response res) {
            net::post(exec, [self, res = std::move(res)]() mutable { self->send(std::move(res)); });
          };
          std::function<Response()> finish;
          Response failure = guarded(what, version, [&] {
            finish = make(r);
            return Response{};
          });
          if (!finish && self->server_.queue->continues()) return;  // a slice: the job runs again
          if (!finish) return deliver(std::move(failure));
          self->server_.queue->then(
              [deliver, what, version, finish = std::move(finish)] { deliver(guarded(what, version, finish)); });
        },
        bytes, cancel, tag(cls));
    if (admitted != RenderQueue::Admit::ok) send(busy(admitted, version, cls));
  }

  void enqueue_render(SceneBody body, protocol::RenderParams params, Principal who, unsigned version);

  // A rendered frame's answer: encoded here, off the render thread.
  static Response render_response(RenderReply& reply, unsigned version);

  // Every rung of an effect and its reference on one frame: seconds of work, one render a slice
  // (LadderRun): the job is queued again after each, so that other jobs run between them.
  void enqueue_ladder(protocol::RenderParams params, std::string effect, uint32_t frames, LadderTruth truth, bool svg,
                      uint64_t bytes, unsigned version) {
    Server::Impl* srv = &server_;
    enqueue_job("ladder", bytes, version, JobClass::batch,
                [srv, params, effect, frames, truth, svg, who = who_, version,
                 run = std::shared_ptr<LadderRun>()](Renderer& r) mutable -> std::function<Response()> {
      if (!run) run = srv->service->begin_ladder(r, params, effect, frames, truth, who);
      srv->service->ladder_step(r, *run, params, who);
      if (ladder_goes_on(*srv->queue, run)) return nullptr;
      return [l = run->take(), svg, version] {
        Response res{http::status::ok, version};
        res.set(http::field::content_type, svg ? "image/svg+xml" : "application/json");
        res.body() = svg ? protocol::ladder_svg(l) : protocol::json_text(protocol::ladder_json(l)) + "\n";
        return res;
      };
    });
  }

  void send_json(const nlohmann::json& j, unsigned version);
  void send_error(const Problem& p, bool keep);

  // Every answer leaves through here: common headers, keep-alive, HEAD (headers alone); and each
  // is counted (GET /metrics) and logged, one JSON line on stderr.
  void send(Response res);
  void close();
  beast::tcp_stream stream_;
  net::steady_timer timer_;
  Server::Impl& server_;
  Slot connection_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::list<std::function<void()>>::iterator hook_;
  bool hooked_ = false;
  bool timed_out_ = false;
  uint64_t timer_gen_ = 0;
  uint64_t body_reserved_ = 0;  // Content-Length counted against the daemon's memory until admitted
  bool idle_ = false;
  bool waiting_ = false;  // for a request's header: nothing to finish when draining
  bool head_ = false;     // the request was HEAD: the answer goes without its body
  // The request being answered, for the metrics and its log line (empty: refused before it was read).
  std::string request_route_, request_method_, request_scene_;
  std::chrono::steady_clock::time_point request_start_;
  bool keep_ = false;
  std::string origin_;    // an allowed Origin of this request: CORS headers go back
  Principal who_;         // who sent this request (check_header), for every route but /v1/stream
  std::shared_ptr<Cancel> cancel_;  // the queued request's, while the socket is watched for a hang-up
  const uint64_t client_id_ = ++client_counter;  // the render queue's turns are per connection
};

}  // namespace showroom::server
