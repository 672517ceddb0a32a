#pragma once
// What the HTTP and WebSocket sessions share: the server's state and response helpers.
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include <atomic>
#include <condition_variable>
#include <functional>
#include <list>
#include <mutex>
#include <optional>
#include <thread>

#include "auth.h"
#include "metrics.h"
#include "problem.h"
#include "render_queue.h"
#include "render_service.h"
#include "server.h"
#include "stream_messages.h"

namespace showroom::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;
// The stream's messages are the wire's (protocol/stream_messages.h); the sessions apply them.
using protocol::parse_stream_message;
using protocol::stream_scene_of;
using protocol::StreamMessageError;
using protocol::StreamScene;
using protocol::StreamUpdate;

// One unit of a counted resource (a connection, a stream), given back when destroyed. Moves with
// the connection from the HTTP session to the stream session that takes it over.
class Slot {
 public:
  Slot() = default;
  explicit Slot(std::atomic<size_t>* counter) : counter_(counter) {}
  Slot(Slot&& o) noexcept : counter_(std::exchange(o.counter_, nullptr)) {}
  Slot& operator=(Slot&& o) noexcept {
    release();
    counter_ = std::exchange(o.counter_, nullptr);
    return *this;
  }
  ~Slot() { release(); }
  void release() {
    if (counter_) counter_->fetch_sub(1);
    counter_ = nullptr;
  }
  explicit operator bool() const { return counter_ != nullptr; }
  // Takes one unit unless `limit` are taken: atomic, so concurrent callers cannot overshoot.
  static Slot take(std::atomic<size_t>& counter, size_t limit) {
    size_t n = counter.load();
    while (n < limit && !counter.compare_exchange_weak(n, n + 1)) {
    }
    return n < limit ? Slot(&counter) : Slot();
  }

 private:
  std::atomic<size_t>* counter_ = nullptr;
};

struct Server::Impl {
  ServerOptions options;
  Auth auth;
  // Everything a session touches in its destructor is declared before the io_context: sessions
  // still held by its handlers are destroyed with it. A stream session's destructor hands the
  // render queue a job; sessions give back their slots and drain hooks.
  std::atomic<size_t> streams{0};      // open WebSocket sessions (and upgrades under way)
  std::atomic<size_t> connections{0};  // open connections
  std::atomic<uint64_t> refused_connections{0};
  std::atomic<uint64_t> renders{0};
  std::atomic<uint64_t> cancelled_requests{0};  // queued or running work whose client hung up
  // The most messages any stream session has had waiting to be written (a frame is two): the
  // evidence that a slow reader does not make the server buffer.
  std::atomic<size_t> stream_pending_max{0};
  std::atomic<bool> draining{false};
  std::atomic<uint64_t> body_bytes{0};  // Content-Length of the bodies being received
  // The scene store's residency as the render thread last saw it (RenderQueue::after_job).
  std::atomic<uint64_t> scenes_resident{0}, scene_bytes_resident{0};
  Metrics metrics;
  bool loopback_only = false;           // bound to a loopback address: Host must be loopback too
  // Sessions to tell when draining: each registers a callback that posts to its own strand.
  std::mutex sessions_mu;
  std::list<std::function<void()>> on_drain;
  std::unique_ptr<RenderQueue> queue;
  std::unique_ptr<RenderService> service;  // used on the render thread only
  net::io_context ioc;
  std::unique_ptr<tcp::acceptor> acceptor;
  std::optional<net::steady_timer> accept_retry;  // backs off while descriptors run out
  std::chrono::milliseconds accept_backoff{0};
  std::vector<std::thread> threads;
  std::optional<net::executor_work_guard<net::io_context::executor_type>> work;
  std::mutex mu;
  std::condition_variable stopped_cv;
  bool stopped = false;  // stop() has begun
  bool done = false;     // stop() has finished
  uint16_t bound_port = 0;
  std::list<std::function<void()>>::iterator add_drain_hook(std::function<void()> f) {
    std::lock_guard lock(sessions_mu);
    return on_drain.insert(on_drain.end(), std::move(f));
  }
  void remove_drain_hook(std::list<std::function<void()>>::iterator it) {
    std::lock_guard lock(sessions_mu);
    on_drain.erase(it);
  }
  void accept();
};

using Request = http::request<http::string_body>;
using Response = http::response<http::string_body>;

Response problem_response(const protocol::Problem& p, unsigned version, bool keep_alive);
std::string header_safe(std::string s);

// Takes over an upgraded connection: /v1/stream (stream_session.cpp). The slots are the
// connection's and the stream's; `who` was authenticated at the upgrade.
// `frame_memory`: the session's frames' share of the daemon's memory budget, reserved at the upgrade;
// `picks`: the scene and BVH its picks are answered from, off the render queue.
void start_stream_session(beast::tcp_stream stream, Request req, Server::Impl& server, StreamScene scene,
                          protocol::RenderParams params, Principal who, Slot connection, Slot stream_slot,
                          RenderQueue::Reservation frame_memory, std::optional<PickTarget> picks);

// A stream's memory while it shows `params`: its frame (estimate_frame_bytes), held by the session
// for as long as it is open. Its refinement's sums are reserved when it starts refining.
uint64_t stream_frame_bytes(const protocol::RenderParams& params);

// Why a job was refused with Admit::tenant_full (a 429, or a stream's error message).
inline std::string too_many_queued(const RenderQueue& queue, JobClass cls) {
  return "this tenant has " + std::to_string(queue.tenant_limit()) + " " + to_string(cls) +
         " jobs waiting in the render queue already (--tenant-max-queued)";
}

// After a slice of a ladder, in its job on the render thread: false when the ladder is done; else
// the job is queued again for the next slice (its reference's CPU rays first, on the queue's
// CPU worker), and the job returns without answering.
inline bool ladder_goes_on(RenderQueue& queue, const std::shared_ptr<LadderRun>& run) {
  switch (run->next()) {
    case LadderRun::Next::done: return false;
    case LadderRun::Next::trace: queue.again([run] { run->trace(); }); return true;
    case LadderRun::Next::render: queue.again(); return true;
  }
  return false;
}

}  // namespace showroom::server
