#include "server.h"

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>

#include "problem.h"
#include "render_queue.h"
#include "render_service.h"

namespace showroom::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;
using protocol::Problem;

struct Server::Impl {
  ServerOptions options;
  net::io_context ioc;
  std::unique_ptr<tcp::acceptor> acceptor;
  std::unique_ptr<RenderQueue> queue;
  std::unique_ptr<RenderService> service;  // used on the render thread only
  std::vector<std::thread> threads;
  std::optional<net::executor_work_guard<net::io_context::executor_type>> work;
  std::mutex mu;
  std::condition_variable stopped_cv;
  bool stopped = false;  // stop() has begun
  bool done = false;     // stop() has finished
  uint16_t bound_port = 0;
  std::atomic<uint64_t> renders{0};
  void accept();
};

namespace {

using Request = http::request<http::string_body>;
using Response = http::response<http::string_body>;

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
      if (path == "/v1/render") {
        if (req.method() != http::verb::get && req.method() != http::verb::post) throw method_not_allowed("GET, POST");
        auto q = protocol::parse_query_string(query);
        auto params = protocol::RenderParams::from_query(q, server_.options.limits);
        if (q.count("scene"))
          throw Problem(404, "no-such-scene", "Unknown scene", "stored scenes are not available yet; send the scene in the body");
        SceneBody body;
        if (req.method() == http::verb::post) {
          if (req.body().empty())
            throw protocol::bad_request("POST /v1/render needs a scene in the body (GLB, glTF JSON, multipart/form-data or zip); "
                                        "GET /v1/render renders the default scene");
          body.content_type = std::string(req[http::field::content_type]);
          body.bytes = std::move(req.body());
        }
        return enqueue_render(std::move(body), params, req.version(), keep);
      }
      throw Problem(404, "not-found", "Not found", "no resource at " + path + "; try GET /healthz or /v1/render");
    } catch (const Problem& p) {
      send(problem_response(p, req.version(), keep));
    }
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
    if (!queued) {
      Response res = problem_response(Problem(503, "busy", "Render queue full",
                                              "the render queue holds " + std::to_string(server_.queue->capacity()) +
                                                  " jobs already; retry shortly"),
                                      version, keep);
      res.set(http::field::retry_after, "1");
      send(std::move(res));
    }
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
  s.service = std::make_unique<RenderService>(s.options.limits);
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
