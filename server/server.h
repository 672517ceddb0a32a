#pragma once
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "render_params.h"
#include "vk/context.h"

namespace showroom::server {

struct ServerOptions {
  std::string host = "127.0.0.1";
  uint16_t port = 8080;  // 0: any free port (see Server::port)
  int io_threads = 2;
  size_t queue_capacity = 16;  // render jobs waiting; beyond this a request gets 503
  // Render jobs of one class one tenant may have waiting (0: no limit but the queue's); beyond it
  // a request gets 429 with Retry-After (job_class.h).
  size_t tenant_max_queued = 0;
  std::chrono::milliseconds header_timeout{10'000};
  std::chrono::milliseconds body_timeout{60'000};
  std::chrono::milliseconds idle_timeout{30'000};  // between keep-alive requests
  protocol::Limits limits;
  vk::ContextOptions renderer;
  // Scene store: GPU budget for resident scenes (LRU eviction) and the most scenes kept.
  uint64_t scene_gpu_budget_bytes = 2ull << 30;
  size_t max_scenes = 64;
  size_t max_environments = 16;
  // Per tenant, with authentication (admins have none): past a quota the tenant's own least
  // recently used scene or environment makes room (scene_store.h, environment_store.h).
  size_t tenant_max_scenes = 16;
  uint64_t tenant_max_scene_bytes = 1ull << 30;
  size_t tenant_max_environments = 4;
  // A folder of uploads shared by the replicas of a deployment (scene_archive.h); empty: none.
  std::string scene_dir;
  // Streaming: most WebSocket sessions at once, and how long one may stay silent (pings are
  // sent at half of it; a peer that answers nothing is closed).
  size_t max_streams = 32;
  std::chrono::milliseconds stream_idle_timeout{60'000};
  // Connections at once (HTTP and WebSocket); beyond it a connection is answered 503 and closed.
  // Lowered at start to what RLIMIT_NOFILE leaves.
  size_t max_connections = 512;
  // Sum of the memory estimates of the requests admitted to the render queue.
  uint64_t max_queue_bytes = 6144ull << 20;
  // Bearer tokens with roles (auth.h); empty: no authentication.
  std::string auth_token_file;
  // Origins a browser may call from (WebSocket upgrades, CORS, POST and DELETE); empty: the
  // daemon's own host only; "*": any.
  std::vector<std::string> allow_origins;
  // SIGTERM: how long in-flight and queued renders may take before the daemon exits anyway.
  std::chrono::milliseconds drain_timeout{30'000};
  // The most one request (or one stream job) may take, from its admission: past it the work stops
  // at its next slice and the answer is a 503 (time-limit).
  std::chrono::milliseconds max_request_time{300'000};
  // One JSON line on stderr per answered HTTP request (method, route, status, ms, scene, effects).
  bool log_requests = true;
};

class RenderQueue;
class RenderService;

// showroomd's HTTP front: an acceptor, one session per connection on its own strand, and the
// render queue behind them.
class Server {
 public:
  explicit Server(ServerOptions options);
  ~Server();
  // Brings up the renderer (throws if no device) and starts accepting.
  void start();
  void stop();
  uint16_t port() const;
  void wait();  // until stop()

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace showroom::server
