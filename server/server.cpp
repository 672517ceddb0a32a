#include "server.h"

#include <boost/beast/websocket.hpp>

#include <sys/resource.h>
#include <sys/socket.h>

#include <cerrno>

#include <cstdio>
#include <future>
#include <nlohmann/json.hpp>
#include <sstream>

#include "ladder.h"
#include "options.h"
#include "routes.h"
#include "server_impl.h"
#include "web_client.h"

namespace showroom::server {

using protocol::Problem;

std::string header_safe(std::string s) {
  for (char& c : s)
    if (c == '\r' || c == '\n' || c == '"' || (unsigned char)c < 0x20) c = ' ';
  return s;
}

Response problem_response(const Problem& p, unsigned version, bool keep_alive) {
  Response res{http::status(p.status), version};
  res.set(http::field::server, "showroomd");
  res.set(http::field::content_type, "application/problem+json");
  res.keep_alive(keep_alive);
  res.body() = protocol::json_text(p.to_json()) + "\n";
  res.prepare_payload();
  return res;
}

namespace {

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

bool iequals_prefix(std::string_view s, std::string_view prefix) {
  if (s.size() < prefix.size()) return false;
  for (size_t i = 0; i < prefix.size(); ++i)
    if (std::tolower((unsigned char)s[i]) != std::tolower((unsigned char)prefix[i])) return false;
  return true;
}

// The host[:port] of an Origin ("http://127.0.0.1:8080"), or empty.
std::string origin_host(std::string_view origin) {
  for (std::string_view scheme : {"http://", "https://"})
    if (iequals_prefix(origin, scheme)) return std::string(origin.substr(scheme.size()));
  return {};
}

bool same_host(std::string_view a, std::string_view b) {
  return a.size() == b.size() && iequals_prefix(a, b);
}

std::atomic<uint64_t> client_counter{0};  // connections, for the render queue's turns

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, Server::Impl& server, Slot connection)
      : stream_(std::move(socket)), timer_(stream_.get_executor()), server_(server), connection_(std::move(connection)) {}
  ~Session() {
    release_body();
    if (hooked_) server_.remove_drain_hook(hook_);
  }

  void start() {
    // When the daemon drains: an idle keep-alive connection closes now, a busy one after its answer.
    std::weak_ptr<Session> weak = shared_from_this();
    auto exec = stream_.get_executor();
    hook_ = server_.add_drain_hook([weak, exec] {
      net::post(exec, [weak] {
        if (auto self = weak.lock(); self && self->waiting_) self->close();
      });
    });
    hooked_ = true;
    net::dispatch(stream_.get_executor(), [self = shared_from_this()] { self->read_header(true); });
  }

 private:
  void arm(std::chrono::milliseconds d) {
    timed_out_ = false;
    timer_.expires_after(d);
    timer_.async_wait([self = shared_from_this(), gen = ++timer_gen_](beast::error_code ec) {
      // Cancelled, or it fired just as the read finished: then disarm() has moved on and the
      // next operation must not be cancelled in its place.
      if (ec || gen != self->timer_gen_) return;
      self->timed_out_ = true;
      beast::error_code ignored;
      self->stream_.socket().cancel(ignored);
    });
  }
  void disarm() {
    ++timer_gen_;
    timer_.cancel();
  }

  void read_header(bool first) {
    if (server_.draining && !first) return close();
    parser_.emplace();
    parser_->header_limit(16 * 1024);
    parser_->body_limit(uint64_t(server_.options.limits.max_body_bytes));
    arm(first ? server_.options.header_timeout : server_.options.idle_timeout);
    idle_ = !first;
    waiting_ = true;
    http::async_read_header(stream_, buffer_, *parser_,
                            [self = shared_from_this()](beast::error_code ec, size_t) { self->on_header(ec); });
  }

  void on_header(beast::error_code ec) {
    disarm();
    waiting_ = false;
    if (ec == http::error::end_of_stream || ec == net::error::eof) return close();
    if (ec) {
      if (timed_out_ && idle_ && buffer_.size() == 0) return close();  // an idle keep-alive connection
      if (timed_out_) return send_error(timeout("headers"), false);
      if (ec == net::error::operation_aborted || ec == net::error::bad_descriptor) return close();  // draining
      // Beast checks Content-Length against the body limit along with the header.
      if (ec == http::error::body_limit) return send_error(body_too_large(), false);
      if (ec == http::error::header_limit) return send_error(Problem(431, "headers-too-large", "Request header fields too large", "request headers exceed 16 KiB"), false);
      return send_error(protocol::bad_request("malformed HTTP request: " + ec.message()), false);
    }
    auto& req = parser_->get();
    // Before the body is read: a request that would be refused for who sends it, or for the
    // memory its body takes, is refused now, not after 256 MB arrived.
    try {
      check_header(req);
    } catch (const Problem& p) {
      keep_ = false;
      head_ = false;
      return answer_problem(p, req.version());
    }
    if (beast::iequals(req[http::field::expect], "100-continue")) {
      auto cont = std::make_shared<http::response<http::empty_body>>(http::status::continue_, req.version());
      http::async_write(stream_, *cont, [self = shared_from_this(), cont](beast::error_code ec, size_t) {
        if (ec) return self->close();
        self->read_body();
      });
      return;
    }
    read_body();
  }

  void read_body() {
    if (parser_->is_done()) return on_request();
    arm(server_.options.body_timeout);
    http::async_read(stream_, buffer_, *parser_, [self = shared_from_this()](beast::error_code ec, size_t) {
      self->disarm();
      if (ec == http::error::body_limit) return self->send_error(self->body_too_large(), false);
      if (ec && self->timed_out_) return self->send_error(timeout("body"), false);
      // A bad chunk size or a body cut short: Beast's parse errors are the client's.
      if (ec && ec.category() == http::make_error_code(http::error::bad_chunk).category())
        return self->send_error(protocol::bad_request("malformed HTTP body: " + ec.message()), false);
      if (ec) return self->close();
      self->on_request();
    });
  }

  void on_request() {
    Request req = parser_->release();
    unsigned version = req.version();
    std::optional<protocol::RouteMatch> match;
    {  // what the metrics and the request's log line say of it
      std::string target(req.target());
      std::string path = target.substr(0, target.find('?'));
      // A fixed label from the route table: a client must not be able to mint labels.
      match = protocol::match_route(path);
      request_route_ = match ? match->path : "other";
      // A verb Beast does not know is "other": a client must not be able to mint labels.
      request_method_ = req.method() == http::verb::unknown ? "other" : std::string(http::to_string(req.method()));
      request_scene_.clear();
      if (auto q = target.find('?'); q != std::string::npos) {
        // A query that does not parse (a key given twice) is route()'s to answer, as a 400.
        try {
          auto params = protocol::parse_query_string(target.substr(q + 1));
          if (auto it = params.find("scene"); it != params.end()) request_scene_ = protocol::safe_text(it->second.substr(0, 64));
        } catch (const std::exception&) {
        }
      }
      if (path.rfind("/v1/scenes/", 0) == 0) request_scene_ = protocol::safe_text(path.substr(11, 64));
      request_start_ = std::chrono::steady_clock::now();
    }
    head_ = req.method() == http::verb::head;
    keep_ = req.keep_alive() && !server_.draining;
    try {
      route(req, match);
    } catch (const Problem& p) {
      answer_problem(p, version);
    } catch (const std::exception& e) {
      // Every request gets an answer, whatever went wrong.
      std::fprintf(stderr, "showroomd: request failed: %s\n", e.what());
      answer_problem(Problem(500, "internal", "Internal error", e.what()), version);
    }
    release_body();  // admitted with its job by now, or refused
  }

  void answer_problem(const Problem& p, unsigned version) {
    Response res = problem_response(p, version, keep_);
    if (auto* m = dynamic_cast<const MethodNotAllowed*>(&p)) res.set(http::field::allow, m->allow);
    if (auto* u = dynamic_cast<const Unauthorized*>(&p))
      res.set(http::field::www_authenticate,
              u->bad_token ? "Bearer realm=\"showroomd\", error=\"invalid_token\"" : "Bearer realm=\"showroomd\"");
    send(std::move(res));
  }

  void release_body() {
    server_.body_bytes -= body_reserved_;
    body_reserved_ = 0;
  }

  // What can be decided from the header alone: the Host (DNS rebinding), the Origin, the token
  // and its role, and whether the daemon has room for the body.
  void check_header(const Request& req) {
    origin_.clear();
    auto host = req[http::field::host];
    if (server_.loopback_only && !is_loopback_host(host))
      throw Problem(403, "host-not-allowed", "Host not allowed",
                    "this daemon listens on loopback and answers requests for localhost, 127.0.0.1 or [::1] only, not " +
                        protocol::quote(host) + " (a page of another site can rebind its own name to 127.0.0.1)");
    if (auto o = req[http::field::origin]; !o.empty() && origin_allowed(o, host)) origin_ = std::string(o);
    std::string target(req.target());
    std::string path = target.substr(0, target.find('?'));
    http::verb m = req.method() == http::verb::head ? http::verb::get : req.method();
    if (m == http::verb::options) return;
    // The principal the routes use; a stream's token may come in its query, checked at the upgrade.
    // A path or method the table lacks needs a render token: a stranger learns nothing, not even a 404.
    who_ = Principal{};
    auto match = protocol::match_route(path);
    const protocol::RouteMethod* method = match ? match->method(http::to_string(m)) : nullptr;
    bool at_upgrade = match && match->spec->token_at_upgrade;
    if (auto role = role_for(method ? method->access : protocol::Access::render); role && !at_upgrade) who_ = require(req, *role);
    if (auto length = req.payload_size(); length && *length > 0) {
      uint64_t limit = server_.queue->memory_limit();
      uint64_t now = server_.body_bytes.fetch_add(*length) + *length;
      body_reserved_ = *length;
      if (now > limit && now != *length) {
        release_body();
        throw Problem(503, "busy", "Too many bodies in flight",
                      "the request bodies being received pass the daemon's memory limit (--max-queue-mb); retry shortly");
      }
    }
  }

  // The role a route's method needs (protocol/routes.h), or nothing when it is open.
  static std::optional<Role> role_for(protocol::Access a) {
    switch (a) {
      case protocol::Access::open: return std::nullopt;
      case protocol::Access::metrics: return Role::metrics;
      case protocol::Access::render: return Role::render;
      case protocol::Access::upload: return Role::upload;
      case protocol::Access::admin: return Role::admin;
    }
    return Role::admin;
  }

  static bool is_loopback_host(std::string_view host) {
    std::string h(host);
    if (h.rfind("[::1]", 0) == 0) return true;
    h = h.substr(0, h.rfind(':') == std::string::npos ? h.size() : h.rfind(':'));
    for (char& c : h) c = char(std::tolower((unsigned char)c));
    return h == "localhost" || h.rfind("127.", 0) == 0;
  }

  bool origin_allowed(std::string_view origin, std::string_view host) const {
    const auto& allow = server_.options.allow_origins;
    if (std::find(allow.begin(), allow.end(), "*") != allow.end()) return true;
    if (std::find(allow.begin(), allow.end(), std::string(origin)) != allow.end()) return true;
    return !host.empty() && same_host(origin_host(origin), host);
  }

  // The principal of the request, or a 401 or 403 when it may not do what `needed` allows.
  Principal require(const Request& req, Role needed, std::string_view query_token = {}) {
    std::string authorization(req[http::field::authorization]);
    if (authorization.empty() && !query_token.empty()) authorization = "Bearer " + std::string(query_token);
    if (server_.auth.enabled() && authorization.empty()) throw Unauthorized(false);
    auto who = server_.auth.authenticate(authorization);
    if (!who) throw Unauthorized(true);
    if (!who->may(needed))
      throw Problem(403, "forbidden", "Forbidden",
                    std::string("this needs the ") + to_string(needed) + " role; the token has " + to_string(who->role));
    return *who;
  }

  // `match`: the request's path in the route table (on_request matched it for the metrics label).
  void route(Request& req, const std::optional<protocol::RouteMatch>& match) {
    std::string target(req.target());
    std::string path = target.substr(0, target.find('?'));
    std::string query = target.find('?') == std::string::npos ? "" : target.substr(target.find('?') + 1);
    if (!match)
      throw Problem(404, "not-found", "Not found",
                    "no resource at " + protocol::quote(path) +
                        "; try GET /, /healthz, /v1/render, /v1/scenes or the /v1/stream WebSocket");
    std::string allow = match->allow();
    http::verb m = req.method() == http::verb::head ? http::verb::get : req.method();
    if (m == http::verb::options) return options(req, allow);
    if (!match->method(http::to_string(m))) throw MethodNotAllowed(allow);
    // A browser on another site may not change anything here (a form posts without a preflight).
    auto origin = req[http::field::origin];
    if (m != http::verb::get && !origin.empty() && origin_.empty())
      throw Problem(403, "origin-not-allowed", "Origin not allowed",
                    "requests from origin " + protocol::quote(origin) + " are not allowed (--allow-origin)");

    using protocol::Route;
    switch (match->spec->id) {
      case Route::page: return page(req);
      case Route::healthz: return send_json(health(), req.version());
      case Route::metrics: return metrics(req);
      case Route::openapi: return send_json(protocol::openapi_document(server_.options.limits), req.version());
      case Route::effects: return send_json({{"effects", server_.queue->effects}}, req.version());
      case Route::device: return send_json(device(), req.version());
      case Route::queue: return send_json(server_.queue->snapshot(), req.version());
      case Route::render: return render(req, query, m);
      case Route::ladder: return ladder(req, query);
      case Route::scenes:
      case Route::scene: return scenes(req, path, m);
      case Route::environments:
      case Route::environment: return environments(req, path, m);
      case Route::stream: return stream(req, query, origin);
    }
    throw Problem(404, "not-found", "Not found", "no resource at " + protocol::quote(path));
  }

  void page(const Request& req) {
    Response res{http::status::ok, req.version()};
    res.set(http::field::content_type, "text/html; charset=utf-8");
    res.set(http::field::cache_control, "no-cache");
    res.body() = web_client_html();
    return send(std::move(res));
  }

  void metrics(const Request& req) {
    auto& q = *server_.queue;
    Metrics::Gauges g{q.depth(),
                      q.capacity(),
                      server_.streams.load(),
                      server_.connections.load(),
                      server_.scenes_resident.load(),
                      server_.scene_bytes_resident.load(),
                      vk::memory_stats().bytes,
                      q.validation_messages(),
                      q.nonfinite_values(),
                      server_.cancelled_requests.load(),
                      q.admitted_bytes()};
    Response res{http::status::ok, req.version()};
    res.set(http::field::content_type, "text/plain; version=0.0.4; charset=utf-8");
    res.body() = server_.metrics.text(g);
    return send(std::move(res));
  }

  void render(Request& req, const std::string& query, http::verb m) {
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

  void ladder(const Request& req, const std::string& query) {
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

  void stream(Request& req, const std::string& query, std::string_view origin) {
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

  void options(const Request& req, const std::string& allow) {
    Response res{http::status::no_content, req.version()};
    res.set(http::field::allow, allow);
    if (!origin_.empty()) {  // a CORS preflight from an allowed origin
      res.set(http::field::access_control_allow_methods, allow);
      res.set(http::field::access_control_allow_headers, "Authorization, Content-Type");
      res.set(http::field::access_control_max_age, "600");
    }
    send(std::move(res));
  }

  // Runs `op` on the render thread (where the store lives) and answers its JSON.
  using Op = std::function<std::pair<http::status, nlohmann::json>(RenderService&, Renderer&)>;
  // `cls`: interactive for what answers at once; batch for an upload (a scene's decode, an
  // environment's prefilter).
  void run_on_render_thread(Op op, unsigned version, uint64_t bytes, JobClass cls = JobClass::interactive) {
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

  // Whose job it is, for the queue's turns: this connection, of the request's tenant.
  JobTag tag(JobClass cls) const { return {cls, who_.tenant, client_id_}; }

  // /v1/scenes: POST stores, GET lists; /v1/scenes/{id}: GET describes, DELETE removes.
  void scenes(Request& req, const std::string& path, http::verb m) {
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
          [who](RenderService& s, Renderer&) { return std::make_pair(http::status::ok, s.store().list(who)); }, req.version(), 0);
    run_on_render_thread(
        [id, who](RenderService& s, Renderer&) {
          s.recall(id, who);
          return std::make_pair(http::status::ok, s.store().info(id, who));
        },
        req.version(), 0);
  }

  // /v1/environments: POST stores (201 with its id), GET lists; /v1/environments/{id}: GET
  // describes, DELETE removes (409 while a stream renders with it).
  void environments(Request& req, const std::string& path, http::verb m) {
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

  // Checks and pins the scene on the render thread, then hands the connection to a stream session.
  void open_stream(Request req, protocol::RenderParams params, Principal who, Slot stream_slot, RenderQueue::Reservation memory) {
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

  // The cancellation of the request about to be queued: its time limit (--max-request-s) from
  // now, and the client hanging up, which the socket is watched for until the answer goes out
  // (readable with nothing to read: the peer closed; bytes: a pipelined request, the client is there).
  std::shared_ptr<Cancel> watched_cancel() {
    cancel_ = std::make_shared<Cancel>(Cancel::Clock::now() + server_.options.max_request_time);
    stream_.socket().async_wait(tcp::socket::wait_read, [self = shared_from_this(), c = cancel_](beast::error_code ec) {
      if (ec || c != self->cancel_) return;
      char b;
      ssize_t n = ::recv(self->stream_.socket().native_handle(), &b, 1, MSG_PEEK | MSG_DONTWAIT);
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
        c->cancel(Cancel::Reason::client_gone);
        ++self->server_.cancelled_requests;
      }
    });
    return cancel_;
  }

  Response busy(RenderQueue::Admit why, unsigned version, JobClass cls = JobClass::interactive) const {
    if (why == RenderQueue::Admit::tenant_full) {
      JobTag t = tag(cls);
      Response res = problem_response(
          Problem(429, "too-many-queued", "Too many jobs queued", too_many_queued(*server_.queue, cls) + "; retry when one has run"),
          version, keep_);
      res.set(http::field::retry_after, std::to_string(server_.queue->retry_after_s(t)));
      return res;
    }
    std::string detail = why == RenderQueue::Admit::memory
                             ? "the requests in the render queue need " + MemoryBudget::mib(server_.queue->admitted_bytes()) +
                                   " of the " + MemoryBudget::mib(server_.queue->memory_limit()) +
                                   " the daemon allows them (--max-queue-mb); retry shortly"
                         : why == RenderQueue::Admit::stopping
                             ? std::string("the daemon is shutting down")
                             : "the render queue holds " + std::to_string(server_.queue->capacity()) + " jobs already; retry shortly";
    Response res = problem_response(Problem(503, "busy", "Render queue full", detail), version, keep_);
    res.set(http::field::retry_after, "1");
    return res;
  }

  Problem body_too_large() const {
    return protocol::too_large("the body exceeds the limit of " + std::to_string(server_.options.limits.max_body_bytes) +
                               " bytes (--max-body-bytes)");
  }
  static Problem timeout(const char* what) {
    return Problem(408, "timeout", "Request timeout", std::string("the request ") + what + " did not arrive in time");
  }

  // Open to all, so it says what a load balancer needs and nothing about the driver.
  nlohmann::json health() const {
    auto& q = *server_.queue;
    return {{"status", server_.draining ? "draining" : "ok"},
            {"device", {{"name", q.device_name}}},
            {"queue", {{"depth", q.depth()}, {"capacity", q.capacity()}, {"admitted_bytes", q.admitted_bytes()},
                       {"memory_limit_bytes", q.memory_limit()}}},
            {"renders", server_.renders.load()},
            {"cancelled", server_.cancelled_requests.load()},  // work stopped because its client hung up
            {"connections", {{"open", server_.connections.load()}, {"limit", server_.options.max_connections},
                             {"refused", server_.refused_connections.load()}}},
            {"streams", {{"open", server_.streams.load()}, {"pending_writes_max", server_.stream_pending_max.load()}}},
            {"vulkan_memory", {{"bytes", vk::memory_stats().bytes}, {"allocations", vk::memory_stats().allocations}}},
            {"validation", {{"enabled", server_.options.renderer.validation}, {"messages", q.validation_messages()},
                            {"nonfinite_values", q.nonfinite_values()}}}};
  }

  // Admin only: what identifies the driver (and so its known bugs) to a caller.
  nlohmann::json device() const {
    auto& q = *server_.queue;
    auto version = [](uint32_t v) {
      return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) + "." +
             std::to_string(VK_API_VERSION_PATCH(v));
    };
    return {{"name", q.device_name}, {"type", q.device_type}, {"vulkan", version(q.api_version)},
            {"driver_version", q.driver_version}, {"driver", q.driver_name}, {"driver_info", q.driver_info},
            {"vendor_id", q.vendor_id}, {"device_id", q.device_id}};
  }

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

  void enqueue_render(SceneBody body, protocol::RenderParams params, Principal who, unsigned version) {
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
      if (!params.explain) srv->metrics.render(rendered, "http");
      srv->renders++;
      return [reply = std::move(rendered), version]() mutable { return render_response(reply, version); };
    });
  }

  // A rendered frame's answer: encoded here, off the render thread.
  static Response render_response(RenderReply& reply, unsigned version) {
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

  void send_json(const nlohmann::json& j, unsigned version) {
    Response res{http::status::ok, version};
    res.set(http::field::content_type, "application/json");
    res.body() = protocol::json_text(j) + "\n";
    send(std::move(res));
  }

  void send_error(const Problem& p, bool keep) {
    keep_ = keep;
    head_ = false;
    origin_.clear();
    send(problem_response(p, 11, keep));
  }

  // Every answer leaves through here: common headers, keep-alive, HEAD (headers alone); and each
  // is counted (GET /metrics) and logged, one JSON line on stderr.
  void send(Response res) {
    res.set(http::field::server, "showroomd");
    {
      auto now = std::chrono::steady_clock::now();
      double ms = request_route_.empty() ? 0.0 : std::chrono::duration<double, std::milli>(now - request_start_).count();
      std::string route = request_route_.empty() ? "unparsed" : request_route_;  // refused before it was read whole
      std::string method = request_method_.empty() ? "-" : request_method_;
      server_.metrics.request(route, method, int(res.result_int()), ms);
      if (server_.options.log_requests) {
        nlohmann::json line = {{"method", method}, {"route", route}, {"status", res.result_int()}, {"ms", std::round(ms * 100) / 100}};
        if (!request_scene_.empty()) line["scene"] = request_scene_;
        if (auto e = res.find("X-Showroom-Effects"); e != res.end()) line["effects"] = protocol::safe_text(std::string(e->value()));
        if (auto c = res.find("X-Showroom-Class"); c != res.end()) line["class"] = std::string(c->value());
        std::fprintf(stderr, "%s\n", protocol::json_text(line).c_str());
      }
      request_route_.clear();
      request_method_.clear();
      request_scene_.clear();
    }
    if (!origin_.empty()) {
      res.set(http::field::access_control_allow_origin, origin_);
      res.set(http::field::vary, "Origin");
    }
    bool keep = keep_ && !server_.draining;
    res.keep_alive(keep);
    res.prepare_payload();
    if (head_) {
      auto length = res.body().size();
      res.body().clear();
      res.content_length(length);
    }
    // Answered: a hang-up from now on cancels nothing (the watch's wait ends when the write has).
    std::shared_ptr<Cancel> answered = std::move(cancel_);
    auto sp = std::make_shared<Response>(std::move(res));
    stream_.expires_after(std::chrono::seconds(30));
    http::async_write(stream_, *sp, [self = shared_from_this(), sp, keep, watched = bool(answered)](beast::error_code ec, size_t) {
      self->stream_.expires_never();
      if (watched) {  // the hang-up watch's wait is the only operation left: it ends here
        beast::error_code ignored;
        self->stream_.socket().cancel(ignored);
      }
      if (ec || !keep) return self->close();
      self->read_header(false);
    });
  }

  void close() {
    beast::error_code ec;
    disarm();
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    stream_.socket().close(ec);
  }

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

// Over --max-connections: a short 503 on the accepted socket, then close.
void refuse(tcp::socket socket) {
  auto s = std::make_shared<tcp::socket>(std::move(socket));
  static const std::string reply = [] {
    std::string body = protocol::json_text(
                           Problem(503, "busy", "Too many connections", "the daemon has --max-connections open; retry shortly")
                               .to_json()) +
                       "\n";
    return "HTTP/1.1 503 Service Unavailable\r\nServer: showroomd\r\nRetry-After: 1\r\nConnection: close\r\n"
           "Content-Type: application/problem+json\r\nContent-Length: " +
           std::to_string(body.size()) + "\r\n\r\n" + body;
  }();
  net::async_write(*s, net::buffer(reply), [s](beast::error_code, size_t) {
    beast::error_code ec;
    s->shutdown(tcp::socket::shutdown_send, ec);
    s->close(ec);
  });
}

}  // namespace

void Server::Impl::accept() {
  acceptor->async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec == net::error::operation_aborted || !acceptor->is_open()) return;
    if (ec) {
      // Out of descriptors (EMFILE, ENFILE) or memory: accepting again at once would spin.
      accept_backoff = std::min(std::max(accept_backoff * 2, std::chrono::milliseconds(20)), std::chrono::milliseconds(1000));
      std::fprintf(stderr, "showroomd: accept failed (%s); retrying in %lld ms\n", ec.message().c_str(),
                   (long long)accept_backoff.count());
      accept_retry->expires_after(accept_backoff);
      accept_retry->async_wait([this](beast::error_code e) {
        if (!e) accept();
      });
      return;
    }
    accept_backoff = std::chrono::milliseconds(0);
    socket.set_option(tcp::no_delay(true), ec);
    if (Slot slot = Slot::take(connections, options.max_connections)) {
      std::make_shared<Session>(std::move(socket), *this, std::move(slot))->start();
    } else {
      ++refused_connections;
      refuse(std::move(socket));
    }
    accept();
  });
}

Server::Server(ServerOptions options) : impl_(std::make_unique<Impl>()) { impl_->options = std::move(options); }

Server::~Server() { stop(); }

void Server::start() {
  auto& s = *impl_;
  if (!s.options.auth_token_file.empty()) s.auth = Auth::from_file(s.options.auth_token_file);
  // Descriptors: the GPU driver and files need some; connections get the rest.
  rlimit nofile{};
  if (getrlimit(RLIMIT_NOFILE, &nofile) == 0 && nofile.rlim_cur != RLIM_INFINITY) {
    size_t room = nofile.rlim_cur > 48 ? size_t(nofile.rlim_cur) - 32 : 16;
    if (room < s.options.max_connections) {
      std::fprintf(stderr, "showroomd: RLIMIT_NOFILE is %llu: at most %zu connections (--max-connections %zu)\n",
                   (unsigned long long)nofile.rlim_cur, room, s.options.max_connections);
      s.options.max_connections = room;
    }
  }
  s.queue = std::make_unique<RenderQueue>(s.options.renderer, s.options.queue_capacity);
  s.queue->set_tenant_limit(s.options.tenant_max_queued);
  s.queue->set_memory_limit(std::max<uint64_t>(s.options.max_queue_bytes, uint64_t(s.options.limits.max_request_bytes)));
  s.queue->wait_ready();
  s.service = std::make_unique<RenderService>(
      s.options.limits,
      SceneStore::Options{s.options.scene_gpu_budget_bytes, s.options.max_scenes, s.options.tenant_max_scenes,
                          s.options.tenant_max_scene_bytes},
      EnvironmentStore::Options{s.options.max_environments, s.options.tenant_max_environments}, s.options.scene_dir);
  s.queue->on_shutdown = [&s] { s.service.reset(); };
  s.queue->after_job = [&s](JobClass cls, double ms) {
    s.metrics.slice(to_string(cls), ms);
    if (!s.service) return;
    s.scenes_resident = s.service->store().resident_count();
    s.scene_bytes_resident = s.service->store().resident_bytes();
  };
  tcp::endpoint ep(net::ip::make_address(s.options.host), s.options.port);
  s.acceptor = std::make_unique<tcp::acceptor>(net::make_strand(s.ioc));
  s.accept_retry.emplace(s.acceptor->get_executor());
  s.acceptor->open(ep.protocol());
  s.acceptor->set_option(net::socket_base::reuse_address(true));
  s.acceptor->bind(ep);
  s.acceptor->listen(net::socket_base::max_listen_connections);
  s.bound_port = s.acceptor->local_endpoint().port();
  s.loopback_only = ep.address().is_loopback();
  s.work.emplace(net::make_work_guard(s.ioc));
  s.accept();
  for (int i = 0; i < std::max(1, s.options.io_threads); ++i)
    s.threads.emplace_back([&s] {
      // A handler that throws (it should not: sessions answer their own errors) costs that
      // handler, not the process.
      for (;;) {
        try {
          s.ioc.run();
          return;
        } catch (const std::exception& e) {
          std::fprintf(stderr, "showroomd: an I/O handler threw: %s\n", e.what());
        }
      }
    });
}

void Server::stop() {
  auto& s = *impl_;
  {
    std::lock_guard lock(s.mu);
    if (s.stopped) return;
    s.stopped = true;
  }
  auto deadline = std::chrono::steady_clock::now() + s.options.drain_timeout;
  s.draining = true;
  // No new connections; idle ones close, busy ones after their answer, streams with 1001.
  if (s.acceptor) {
    std::promise<void> closed;
    net::post(s.acceptor->get_executor(), [&s, &closed] {
      beast::error_code ec;
      s.acceptor->close(ec);
      s.accept_retry->cancel();
      closed.set_value();
    });
    if (!s.threads.empty()) closed.get_future().wait();
  }
  {
    std::lock_guard lock(s.sessions_mu);
    for (auto& f : s.on_drain) f();
  }
  // Finishes queued renders until the deadline; then the running one stops at its next slice.
  if (s.queue) s.queue->stop(deadline);
  // The answers of the last renders are written by the I/O threads: let them run out of work, and
  // give the answer of a job stopped at the deadline a moment to go out.
  s.work.reset();
  auto joined = std::async(std::launch::async, [&s] {
    for (auto& t : s.threads)
      if (t.joinable()) t.join();
  });
  if (joined.wait_until(std::max(deadline, std::chrono::steady_clock::now() + std::chrono::milliseconds(500))) !=
      std::future_status::ready) {
    std::fprintf(stderr, "showroomd: --drain-timeout-s passed; closing the remaining connections\n");
    s.ioc.stop();
  }
  joined.wait();
  {
    std::lock_guard lock(s.mu);
    s.done = true;
  }
  s.stopped_cv.notify_all();
}

uint16_t Server::port() const { return impl_->bound_port; }

void Server::wait() {
  std::unique_lock lock(impl_->mu);
  impl_->stopped_cv.wait(lock, [&] { return impl_->done; });
}

}  // namespace showroom::server
