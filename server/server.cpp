#include "server.h"

#include <boost/beast/websocket.hpp>

#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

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
  res.body() = p.to_json().dump() + "\n";
  res.prepare_payload();
  return res;
}

namespace {

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, Server::Impl& server)
      : stream_(std::move(socket)), timer_(stream_.get_executor()), server_(server) {}

  void start() { net::dispatch(stream_.get_executor(), [self = shared_from_this()] { self->read_header(true); }); }

 private:
  void arm(std::chrono::milliseconds d) {
    timed_out_ = false;
    timer_.expires_after(d);
    timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec) return;  // cancelled: the read finished in time
      self->timed_out_ = true;
      beast::error_code ignored;
      self->stream_.socket().cancel(ignored);
    });
  }

  void read_header(bool first) {
    parser_.emplace();
    parser_->header_limit(16 * 1024);
    parser_->body_limit(uint64_t(server_.options.limits.max_body_bytes));
    arm(first ? server_.options.header_timeout : server_.options.idle_timeout);
    idle_ = !first;
    http::async_read_header(stream_, buffer_, *parser_,
                            [self = shared_from_this()](beast::error_code ec, size_t) { self->on_header(ec); });
  }

  void on_header(beast::error_code ec) {
    timer_.cancel();
    if (ec == http::error::end_of_stream || ec == net::error::eof) return close();
    if (ec) {
      if (timed_out_ && idle_ && buffer_.size() == 0) return close();  // an idle keep-alive connection
      if (timed_out_) return send_error(timeout("headers"), false);
      // Beast checks Content-Length against the body limit along with the header.
      if (ec == http::error::body_limit) return send_error(body_too_large(), false);
      if (ec == http::error::header_limit) return send_error(Problem(431, "headers-too-large", "Request header fields too large", "request headers exceed 16 KiB"), false);
      return send_error(protocol::bad_request("malformed HTTP request: " + ec.message()), false);
    }
    auto& req = parser_->get();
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
      self->timer_.cancel();
      if (ec == http::error::body_limit) return self->send_error(self->body_too_large(), false);
      if (ec && self->timed_out_) return self->send_error(timeout("body"), false);
      if (ec) return self->close();
      self->on_request();
    });
  }

  void on_request() {
    Request req = parser_->release();
    std::string target(req.target());
    std::string path = target.substr(0, target.find('?'));
    std::string query = target.find('?') == std::string::npos ? "" : target.substr(target.find('?') + 1);
    bool keep = req.keep_alive();
    try {
      if (path == "/healthz") {
        if (req.method() != http::verb::get) throw method_not_allowed("GET");
        return send_json(health(), req.version(), keep);
      }
      if (path == "/" || path == "/index.html") {
        if (req.method() != http::verb::get) throw method_not_allowed("GET");
        Response res{http::status::ok, req.version()};
        res.set(http::field::server, "showroomd");
        res.set(http::field::content_type, "text/html; charset=utf-8");
        res.set(http::field::cache_control, "no-cache");
        res.keep_alive(keep);
        res.body() = web_client_html();
        res.prepare_payload();
        return send(std::move(res));
      }
      if (path == "/v1/render") {
        if (req.method() != http::verb::get && req.method() != http::verb::post) throw method_not_allowed("GET, POST");
        auto q = protocol::parse_query_string(query);
        auto params = protocol::RenderParams::from_query(q, server_.options.limits);
        SceneBody body;
        if (req.method() == http::verb::post) {
          if (req.body().empty() && params.scene.empty())
            throw protocol::bad_request("POST /v1/render needs a scene in the body (GLB, glTF JSON, multipart/form-data or zip) "
                                        "or scene=ID of a stored one; GET /v1/render renders the default scene");
          if (!req.body().empty() && !params.scene.empty())
            throw protocol::bad_request("give either a scene in the body or scene=ID, not both");
          body.content_type = std::string(req[http::field::content_type]);
          body.bytes = std::move(req.body());
        }
        return enqueue_render(std::move(body), params, req.version(), keep);
      }
      if (path == "/v1/scenes" || path.rfind("/v1/scenes/", 0) == 0) return scenes(req, path, keep);
      if (path == "/v1/stream") {
        if (!beast::websocket::is_upgrade(req))
          throw Problem(426, "upgrade-required", "Upgrade required", "/v1/stream is a WebSocket; connect with Upgrade: websocket");
        auto q = protocol::parse_query_string(query);
        if (!q.count("scene")) throw protocol::bad_request("/v1/stream needs scene=ID of a stored scene (POST /v1/scenes)");
        for (auto& [k, v] : q)
          if (k != "scene" && k != "width" && k != "height" && k != "format" && k != "variant" && k != "output")
            throw protocol::bad_request("unknown parameter '" + k + "' for /v1/stream; known: scene, width, height, format, variant, output");
        auto params = protocol::RenderParams::from_query(q, server_.options.limits);
        if (params.format == protocol::ImageFormat::exr && params.color_only())
          throw protocol::bad_request("/v1/stream sends format=jpeg or png frames");
        if (server_.streams.load() >= server_.options.max_streams)
          throw Problem(503, "busy", "Too many streams",
                        "the daemon serves " + std::to_string(server_.options.max_streams) + " streams already (--max-streams)");
        return open_stream(std::move(req), params);
      }
      throw Problem(404, "not-found", "Not found",
                    "no resource at " + path + "; try GET /, /healthz, /v1/render, /v1/scenes or the /v1/stream WebSocket");
    } catch (const Problem& p) {
      send(problem_response(p, req.version(), keep));
    }
  }

  // /v1/scenes: POST stores, GET lists; /v1/scenes/{id}: GET describes, DELETE removes.
  // The store lives on the render thread; each operation is a (cheap) job there.
  void scenes(Request& req, const std::string& path, bool keep) {
    std::string id = path.size() > 11 ? path.substr(11) : "";
    unsigned version = req.version();
    using Op = std::function<std::pair<http::status, nlohmann::json>(RenderService&, Renderer&)>;
    Op op;
    if (id.empty()) {
      if (req.method() == http::verb::post) {
        if (req.body().empty()) throw protocol::bad_request("POST /v1/scenes needs a scene in the body");
        SceneBody body{std::string(req[http::field::content_type]), std::move(req.body())};
        op = [body = std::move(body)](RenderService& s, Renderer&) {
          std::vector<std::string> warnings;
          auto added = s.store_scene(body, warnings);
          nlohmann::json j = s.store().info(added.id);
          j["created"] = added.created;
          return std::make_pair(added.created ? http::status::created : http::status::ok, j);
        };
      } else if (req.method() == http::verb::get) {
        op = [](RenderService& s, Renderer&) { return std::make_pair(http::status::ok, s.store().list()); };
      } else {
        throw method_not_allowed("GET, POST");
      }
    } else if (req.method() == http::verb::get) {
      op = [id](RenderService& s, Renderer&) { return std::make_pair(http::status::ok, s.store().info(id)); };
    } else if (req.method() == http::verb::delete_) {
      op = [id](RenderService& s, Renderer&) {
        auto info = s.store().info(id);  // 404 if absent
        int pins = info["gpu"]["pinned_by_sessions"];
        if (pins > 0)
          throw Problem(409, "scene-in-use", "Scene in use",
                        "scene " + id + " is streamed by " + std::to_string(pins) + " session(s); close them first");
        s.store().remove(id);
        return std::make_pair(http::status::no_content, nlohmann::json());
      };
    } else {
      throw method_not_allowed("GET, DELETE");
    }
    auto self = shared_from_this();
    auto exec = stream_.get_executor();
    Server::Impl* srv = &server_;
    bool queued = server_.queue->try_push([self, exec, srv, op = std::move(op), version, keep](Renderer& r) {
      Response res;
      try {
        auto [status, j] = op(*srv->service, r);
        res = Response{status, version};
        res.set(http::field::server, "showroomd");
        if (status != http::status::no_content) {
          res.set(http::field::content_type, "application/json");
          res.body() = j.dump() + "\n";
        }
        res.keep_alive(keep);
        res.prepare_payload();
      } catch (const Problem& p) {
        res = problem_response(p, version, keep);
      } catch (const std::exception& e) {
        res = problem_response(Problem(500, "internal", "Internal error", e.what()), version, keep);
      }
      net::post(exec, [self, res = std::move(res)]() mutable { self->send(std::move(res)); });
    });
    if (!queued) send(busy(version, keep));
  }

  // Checks and pins the scene on the render thread, then hands the connection to a stream session.
  void open_stream(Request req, protocol::RenderParams params) {
    auto self = shared_from_this();
    auto exec = stream_.get_executor();
    Server::Impl* srv = &server_;
    std::string id = params.scene;
    unsigned version = req.version();
    auto shared_req = std::make_shared<Request>(std::move(req));
    bool queued = server_.queue->try_push([self, exec, srv, id, params, shared_req, version](Renderer&) {
      std::optional<Problem> problem;
      StreamScene info;
      try {
        const scene::Scene& sc = srv->service->store().scene(id);
        if (!params.variant.empty() && sc.variant_index(params.variant) < 0)
          throw protocol::bad_request("the scene has no variant '" + params.variant + "'");
        srv->service->store().pin(id);
        info.id = id;
        info.variants = sc.variants;
        for (auto& m : sc.materials) info.materials.push_back(m.name);
        info.nodes = sc.node_names;
        glm::vec3 c = sc.bounds.center();
        info.center = {c.x, c.y, c.z};
        info.radius = sc.bounds.radius();
      } catch (const Problem& p) {
        problem = p;
      }
      net::post(exec, [self, problem, info, params, shared_req, version]() mutable {
        if (problem) return self->send(problem_response(*problem, version, false));
        self->timer_.cancel();
        start_stream_session(std::move(self->stream_), std::move(*shared_req), self->server_, std::move(info), params);
      });
    });
    if (!queued) send(busy(version, false));
  }

  Response busy(unsigned version, bool keep) const {
    Response res = problem_response(Problem(503, "busy", "Render queue full",
                                            "the render queue holds " + std::to_string(server_.queue->capacity()) +
                                                " jobs already; retry shortly"),
                                    version, keep);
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

  static Problem method_not_allowed(const std::string& allowed) {
    return Problem(405, "method-not-allowed", "Method not allowed", "this resource answers " + allowed);
  }

  nlohmann::json health() const {
    auto& q = *server_.queue;
    uint32_t v = q.api_version;
    nlohmann::json j = {{"status", "ok"},
                        {"device", {{"name", q.device_name}, {"type", q.device_type},
                                    {"vulkan", std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) +
                                                   "." + std::to_string(VK_API_VERSION_PATCH(v))}}},
                        {"queue", {{"depth", q.depth()}, {"capacity", q.capacity()}}},
                        {"renders", server_.renders.load()},
                        {"streams", {{"open", server_.streams.load()}, {"pending_writes_max", server_.stream_pending_max.load()}}},
                        {"validation", {{"enabled", server_.options.renderer.validation},
                                        {"messages", q.validation_messages()}}}};
    return j;
  }

  void enqueue_render(SceneBody body, protocol::RenderParams params, unsigned version, bool keep) {
    auto self = shared_from_this();
    auto exec = stream_.get_executor();
    Server::Impl* srv = &server_;
    bool queued = server_.queue->try_push([self, exec, srv, body = std::move(body), params, version, keep](Renderer& r) {
      Response res;
      try {
        RenderReply reply = srv->service->render(r, body, params);
        srv->renders++;
        res = Response{http::status::ok, version};
        res.set(http::field::content_type, reply.content_type);
        std::ostringstream timing;
        for (size_t i = 0; i < reply.passes.size(); ++i)
          timing << (i ? ", " : "") << reply.passes[i].name << ";dur=" << reply.passes[i].gpu_ms;
        if (!reply.passes.empty()) res.set("Server-Timing", timing.str());
        if (reply.transient_bytes) res.set("X-Showroom-Transient-Bytes", std::to_string(reply.transient_bytes));
        std::ostringstream stages;
        stages << "import;dur=" << reply.import_ms << ", upload;dur=" << reply.upload_ms << ", render;dur=" << reply.render_ms
               << ", encode;dur=" << reply.encode_ms;
        res.set("X-Showroom-Stages", stages.str());
        size_t shown = 0;
        for (const auto& w : reply.warnings) {
          if (++shown > 20) break;
          res.insert(http::field::warning, "299 showroomd \"" + header_safe(w) + "\"");
        }
        res.body().assign(reply.body.begin(), reply.body.end());
      } catch (const Problem& p) {
        res = problem_response(p, version, keep);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "showroomd: render failed: %s\n", e.what());
        res = problem_response(Problem(500, "render-failed", "Render failed", std::string("the renderer failed: ") + e.what()),
                               version, keep);
      }
      res.set(http::field::server, "showroomd");
      res.keep_alive(keep);
      res.prepare_payload();
      net::post(exec, [self, res = std::move(res)]() mutable { self->send(std::move(res)); });
    });
    if (!queued) send(busy(version, keep));
  }

  void send_json(const nlohmann::json& j, unsigned version, bool keep) {
    Response res{http::status::ok, version};
    res.set(http::field::server, "showroomd");
    res.set(http::field::content_type, "application/json");
    res.keep_alive(keep);
    res.body() = j.dump() + "\n";
    res.prepare_payload();
    send(std::move(res));
  }

  void send_error(const Problem& p, bool keep) { send(problem_response(p, 11, keep)); }

  void send(Response res) {
    auto sp = std::make_shared<Response>(std::move(res));
    bool keep = sp->keep_alive();
    stream_.expires_after(std::chrono::seconds(30));
    http::async_write(stream_, *sp, [self = shared_from_this(), sp, keep](beast::error_code ec, size_t) {
      self->stream_.expires_never();
      if (ec || !keep) return self->close();
      self->read_header(false);
    });
  }

  void close() {
    beast::error_code ec;
    timer_.cancel();
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    stream_.socket().close(ec);
  }

  beast::tcp_stream stream_;
  net::steady_timer timer_;
  Server::Impl& server_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  bool timed_out_ = false;
  bool idle_ = false;
};

}  // namespace

void Server::Impl::accept() {
  acceptor->async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec) {
      if (ec == net::error::operation_aborted) return;
    } else {
      socket.set_option(tcp::no_delay(true), ec);
      std::make_shared<Session>(std::move(socket), *this)->start();
    }
    accept();
  });
}

Server::Server(ServerOptions options) : impl_(std::make_unique<Impl>()) { impl_->options = std::move(options); }

Server::~Server() { stop(); }

void Server::start() {
  auto& s = *impl_;
  s.queue = std::make_unique<RenderQueue>(s.options.renderer, s.options.queue_capacity);
  s.queue->wait_ready();
  s.service = std::make_unique<RenderService>(
      s.options.limits, SceneStore::Options{s.options.scene_gpu_budget_bytes, s.options.max_scenes});
  s.queue->on_shutdown = [&s] { s.service.reset(); };
  tcp::endpoint ep(net::ip::make_address(s.options.host), s.options.port);
  s.acceptor = std::make_unique<tcp::acceptor>(net::make_strand(s.ioc));
  s.acceptor->open(ep.protocol());
  s.acceptor->set_option(net::socket_base::reuse_address(true));
  s.acceptor->bind(ep);
  s.acceptor->listen(net::socket_base::max_listen_connections);
  s.bound_port = s.acceptor->local_endpoint().port();
  s.work.emplace(net::make_work_guard(s.ioc));
  s.accept();
  for (int i = 0; i < std::max(1, s.options.io_threads); ++i) s.threads.emplace_back([&s] { s.ioc.run(); });
}

void Server::stop() {
  auto& s = *impl_;
  {
    std::lock_guard lock(s.mu);
    if (s.stopped) return;
    s.stopped = true;
  }
  if (s.acceptor) {
    net::post(s.acceptor->get_executor(), [&s] {
      beast::error_code ec;
      s.acceptor->close(ec);
    });
  }
  if (s.queue) s.queue->stop();  // finishes queued renders
  s.work.reset();
  s.ioc.stop();
  for (auto& t : s.threads)
    if (t.joinable()) t.join();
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
