#pragma once
// What the HTTP and WebSocket sessions share: the server's state and response helpers.
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>

#include "problem.h"
#include "render_queue.h"
#include "render_service.h"
#include "server.h"

namespace showroom::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;

struct Server::Impl {
  ServerOptions options;
  // Declared before the io_context so they outlive it: sessions still held by its handlers are
  // destroyed with it, and a stream session's destructor hands the render queue a job.
  std::unique_ptr<RenderQueue> queue;
  std::unique_ptr<RenderService> service;  // used on the render thread only
  net::io_context ioc;
  std::unique_ptr<tcp::acceptor> acceptor;
  std::vector<std::thread> threads;
  std::optional<net::executor_work_guard<net::io_context::executor_type>> work;
  std::mutex mu;
  std::condition_variable stopped_cv;
  bool stopped = false;  // stop() has begun
  bool done = false;     // stop() has finished
  uint16_t bound_port = 0;
  std::atomic<uint64_t> renders{0};
  std::atomic<size_t> streams{0};  // open WebSocket sessions
  // The most messages any stream session has had waiting to be written (a frame is two): the
  // evidence that a slow reader does not make the server buffer.
  std::atomic<size_t> stream_pending_max{0};
  void accept();
};

using Request = http::request<http::string_body>;
using Response = http::response<http::string_body>;

Response problem_response(const protocol::Problem& p, unsigned version, bool keep_alive);
std::string header_safe(std::string s);

// What a streaming session needs to know of its scene, read once on the render thread.
struct StreamScene {
  std::string id;
  std::vector<std::string> variants, materials, nodes;
  std::array<float, 3> center{};
  float radius = 1.0f;
};

// Takes over an upgraded connection: /v1/stream (stream_session.cpp).
void start_stream_session(beast::tcp_stream stream, Request req, Server::Impl& server, StreamScene scene,
                          protocol::RenderParams params);

}  // namespace showroom::server
