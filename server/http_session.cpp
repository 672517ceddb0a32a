// The HTTP session's plumbing: reading with limits and timers, the header checks (Host, Origin,
// token), dispatch by the route table, the small answers (the page, metrics, OPTIONS) and sending.
#include "http_session.h"

#include <sys/socket.h>

#include <cerrno>
#include <sstream>

#include "web_client.h"

namespace showroom::server {

void Session::start() {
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

void Session::arm(std::chrono::milliseconds d) {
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

void Session::disarm() {
  ++timer_gen_;
  timer_.cancel();
}

void Session::read_header(bool first) {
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

void Session::on_header(beast::error_code ec) {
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

void Session::read_body() {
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

void Session::on_request() {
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

void Session::answer_problem(const Problem& p, unsigned version) {
  Response res = problem_response(p, version, keep_);
  if (auto* m = dynamic_cast<const MethodNotAllowed*>(&p)) res.set(http::field::allow, m->allow);
  if (auto* u = dynamic_cast<const Unauthorized*>(&p))
    res.set(http::field::www_authenticate,
            u->bad_token ? "Bearer realm=\"showroomd\", error=\"invalid_token\"" : "Bearer realm=\"showroomd\"");
  send(std::move(res));
}

void Session::release_body() {
  server_.body_bytes -= body_reserved_;
  body_reserved_ = 0;
}

// What can be decided from the header alone: the Host (DNS rebinding), the Origin, the token
// and its role, and whether the daemon has room for the body.
void Session::check_header(const Request& req) {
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
std::optional<Role> Session::role_for(protocol::Access a) {
  switch (a) {
    case protocol::Access::open: return std::nullopt;
    case protocol::Access::metrics: return Role::metrics;
    case protocol::Access::render: return Role::render;
    case protocol::Access::upload: return Role::upload;
    case protocol::Access::admin: return Role::admin;
  }
  return Role::admin;
}

bool Session::is_loopback_host(std::string_view host) {
  std::string h(host);
  if (h.rfind("[::1]", 0) == 0) return true;
  h = h.substr(0, h.rfind(':') == std::string::npos ? h.size() : h.rfind(':'));
  for (char& c : h) c = char(std::tolower((unsigned char)c));
  return h == "localhost" || h.rfind("127.", 0) == 0;
}

bool Session::origin_allowed(std::string_view origin, std::string_view host) const {
  const auto& allow = server_.options.allow_origins;
  if (std::find(allow.begin(), allow.end(), "*") != allow.end()) return true;
  if (std::find(allow.begin(), allow.end(), std::string(origin)) != allow.end()) return true;
  return !host.empty() && same_host(origin_host(origin), host);
}

// The principal of the request, or a 401 or 403 when it may not do what `needed` allows.
Principal Session::require(const Request& req, Role needed, std::string_view query_token) {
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
void Session::route(Request& req, const std::optional<protocol::RouteMatch>& match) {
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

void Session::page(const Request& req) {
  Response res{http::status::ok, req.version()};
  res.set(http::field::content_type, "text/html; charset=utf-8");
  res.set(http::field::cache_control, "no-cache");
  res.body() = web_client_html();
  return send(std::move(res));
}

void Session::metrics(const Request& req) {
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

void Session::options(const Request& req, const std::string& allow) {
  Response res{http::status::no_content, req.version()};
  res.set(http::field::allow, allow);
  if (!origin_.empty()) {  // a CORS preflight from an allowed origin
    res.set(http::field::access_control_allow_methods, allow);
    res.set(http::field::access_control_allow_headers, "Authorization, Content-Type");
    res.set(http::field::access_control_max_age, "600");
  }
  send(std::move(res));
}

// The cancellation of the request about to be queued: its time limit (--max-request-s) from
// now, and the client hanging up, which the socket is watched for until the answer goes out
// (readable with nothing to read: the peer closed; bytes: a pipelined request, the client is there).
std::shared_ptr<Cancel> Session::watched_cancel() {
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

Response Session::busy(RenderQueue::Admit why, unsigned version, JobClass cls) const {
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

Problem Session::body_too_large() const {
  return protocol::too_large("the body exceeds the limit of " + std::to_string(server_.options.limits.max_body_bytes) +
                             " bytes (--max-body-bytes)");
}

Problem Session::timeout(const char* what) {
  return Problem(408, "timeout", "Request timeout", std::string("the request ") + what + " did not arrive in time");
}

// Open to all, so it says what a load balancer needs and nothing about the driver.
nlohmann::json Session::health() const {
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
nlohmann::json Session::device() const {
  auto& q = *server_.queue;
  auto version = [](uint32_t v) {
    return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) + "." +
           std::to_string(VK_API_VERSION_PATCH(v));
  };
  return {{"name", q.device_name}, {"type", q.device_type}, {"vulkan", version(q.api_version)},
          {"driver_version", q.driver_version}, {"driver", q.driver_name}, {"driver_info", q.driver_info},
          {"vendor_id", q.vendor_id}, {"device_id", q.device_id}};
}

void Session::send_json(const nlohmann::json& j, unsigned version) {
  Response res{http::status::ok, version};
  res.set(http::field::content_type, "application/json");
  res.body() = protocol::json_text(j) + "\n";
  send(std::move(res));
}

void Session::send_error(const Problem& p, bool keep) {
  keep_ = keep;
  head_ = false;
  origin_.clear();
  send(problem_response(p, 11, keep));
}

// Every answer leaves through here: common headers, keep-alive, HEAD (headers alone); and each
// is counted (GET /metrics) and logged, one JSON line on stderr.
void Session::send(Response res) {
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

void Session::close() {
  beast::error_code ec;
  disarm();
  stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  stream_.socket().close(ec);
}

}  // namespace showroom::server
