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
#include "http_session.h"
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
