// showroomd: the Showroom rendering daemon.
#include <pthread.h>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "api_reference.h"
#include "cache_dir.h"
#include "server.h"

using namespace showroom;

static void usage() {
  std::puts(
      "usage: showroomd [--host 127.0.0.1] [--port 8080] [--device NAME] [--validation]\n"
      "                 [--queue 16] [--tenant-max-queued 0] [--io-threads 2] [--max-body-bytes N] [--max-width N] [--max-height N]\n"
      "                 [--max-triangles N] [--max-texture-size N]\n"
      "                 [--header-timeout-ms 10000] [--body-timeout-ms 60000] [--idle-timeout-ms 30000]\n"
      "                 [--scene-gpu-budget-mb 2048] [--max-scenes 64] [--max-environments 16] [--scene-dir DIR]\n"
      "                 [--tenant-max-scenes 16] [--tenant-max-scene-mb 1024] [--tenant-max-environments 4]\n"
      "                 [--max-streams 32] [--stream-idle-timeout-ms 60000]\n"
      "                 [--max-connections 512] [--max-request-mb 3072] [--max-queue-mb 6144]\n"
      "                 [--auth-token-file FILE] [--allow-origin ORIGIN]... [--drain-timeout-s 30]\n"
      "                 [--max-request-s 300] [--cache-dir DIR|none] [--quiet] [--api-reference]\n"
      "  --port 0 picks a free port; the chosen one is printed. --quiet: no JSON log line per request.\n"
      "  --api-reference: print the HTTP API reference (docs/api.md) and exit.\n"
      "  --auth-token-file: lines 'TOKEN [metrics|render|upload|admin]'; clients send Authorization: Bearer TOKEN.\n"
      "  --tenant-max-*: what one token's tenant may keep (admins: no quota); past it its own oldest goes.\n"
      "  --tenant-max-queued K: render jobs of one class (interactive, refine, batch) a tenant may have\n"
      "    waiting; past it 429 with Retry-After. 0: only the queue's own limit (--queue).\n"
      "    Without it every client may do everything, and the daemon listens on 127.0.0.1 unless --host is given.\n"
      "  --scene-dir: uploads are kept there too, and a scene id this daemon lacks is looked up there\n"
      "    (a folder the replicas of a deployment share).\n"
      "  --cache-dir: compiled pipelines and shaders kept for the next start (default $XDG_CACHE_HOME/showroom,\n"
      "    else $HOME/.cache/showroom); Mesa's shaders go there unless MESA_SHADER_CACHE_DIR is set. none: no cache.\n"
      "  --allow-origin: a browser origin (https://shop.example) allowed to call the daemon; '*' for any;\n"
      "    without it only pages of the daemon's own host.\n"
      "  SHOWROOM_DEVICE chooses the device like --device; SHOWROOM_VALIDATION=1 like --validation.");
}

int main(int argc, char** argv) {
  server::ServerOptions o;
  bool host_given = false;
  std::string cache_dir;
  if (const char* d = std::getenv("SHOWROOM_DEVICE")) o.renderer.device_name = d;
  if (const char* v = std::getenv("SHOWROOM_VALIDATION")) o.renderer.validation = std::strcmp(v, "0") != 0;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "showroomd: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto num = [&]() -> long long {
      std::string v = next();
      char* end = nullptr;
      long long n = std::strtoll(v.c_str(), &end, 10);
      if (*end || n < 0) {
        std::fprintf(stderr, "showroomd: %s needs a non-negative integer, got '%s'\n", a.c_str(), v.c_str());
        std::exit(2);
      }
      return n;
    };
    if (a == "--host") o.host = next(), host_given = true;
    else if (a == "--port") o.port = uint16_t(num());
    else if (a == "--device") o.renderer.device_name = next();
    else if (a == "--validation") o.renderer.validation = true;
    else if (a == "--quiet") o.log_requests = false;
    else if (a == "--queue") o.queue_capacity = size_t(std::max(1ll, num()));
    else if (a == "--tenant-max-queued") o.tenant_max_queued = size_t(std::max(0ll, num()));
    else if (a == "--io-threads") o.io_threads = int(std::max(1ll, num()));
    else if (a == "--max-body-bytes") o.limits.max_body_bytes = num();
    else if (a == "--max-width") o.limits.max_width = int(num());
    else if (a == "--max-height") o.limits.max_height = int(num());
    else if (a == "--max-triangles") o.limits.max_triangles = num();
    else if (a == "--max-texture-size") o.limits.max_texture_size = int(num());
    else if (a == "--header-timeout-ms") o.header_timeout = std::chrono::milliseconds(num());
    else if (a == "--body-timeout-ms") o.body_timeout = std::chrono::milliseconds(num());
    else if (a == "--idle-timeout-ms") o.idle_timeout = std::chrono::milliseconds(num());
    else if (a == "--scene-gpu-budget-mb") o.scene_gpu_budget_bytes = uint64_t(num()) << 20;
    else if (a == "--max-scenes") o.max_scenes = size_t(std::max(1ll, num()));
    else if (a == "--max-environments") o.max_environments = size_t(std::max(1ll, num()));
    else if (a == "--tenant-max-scenes") o.tenant_max_scenes = size_t(std::max(1ll, num()));
    else if (a == "--tenant-max-scene-mb") o.tenant_max_scene_bytes = uint64_t(std::max(1ll, num())) << 20;
    else if (a == "--tenant-max-environments") o.tenant_max_environments = size_t(std::max(1ll, num()));
    else if (a == "--scene-dir") o.scene_dir = next();
    else if (a == "--max-streams") o.max_streams = size_t(num());
    else if (a == "--stream-idle-timeout-ms") o.stream_idle_timeout = std::chrono::milliseconds(std::max(100ll, num()));
    else if (a == "--max-connections") o.max_connections = size_t(std::max(1ll, num()));
    else if (a == "--max-request-mb") o.limits.max_request_bytes = std::max(1ll, num()) << 20;
    else if (a == "--max-queue-mb") o.max_queue_bytes = uint64_t(std::max(1ll, num())) << 20;
    else if (a == "--auth-token-file") o.auth_token_file = next();
    else if (a == "--allow-origin") o.allow_origins.push_back(next());
    else if (a == "--drain-timeout-s") o.drain_timeout = std::chrono::seconds(num());
    else if (a == "--cache-dir") cache_dir = next();
    else if (a == "--max-request-s") o.max_request_time = std::chrono::seconds(std::max(1ll, num()));
    else if (a == "--help" || a == "-h") return usage(), 0;
    else if (a == "--api-reference") return std::fputs(protocol::api_reference_markdown().c_str(), stdout), 0;
    else {
      std::fprintf(stderr, "showroomd: unknown option %s\n", a.c_str());
      usage();
      return 2;
    }
  }
  // Before the device is made: Mesa reads MESA_SHADER_CACHE_DIR when the driver loads.
  server::CacheDir cache = server::make_cache_dir(cache_dir);
  if (!cache.problem.empty()) std::fprintf(stderr, "showroomd: %s\n", cache.problem.c_str());
  if (!cache.dir.empty()) {
    if (!std::getenv("SHOWROOM_PIPELINE_CACHE")) o.renderer.pipeline_cache = cache.pipeline_cache;
    setenv("MESA_SHADER_CACHE_DIR", cache.shader_cache.c_str(), 0);
  }
  // SIGINT and SIGTERM are blocked in every thread (the server's inherit this mask) and taken
  // synchronously here, so shutdown runs in ordinary code, not in a signal handler.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  try {
    server::Server srv(o);
    srv.start();
    if (o.auth_token_file.empty())
      std::fprintf(stderr,
                   host_given ? "showroomd: no --auth-token-file: every client that reaches %s may render, upload and delete\n"
                              : "showroomd: no --auth-token-file: bound to loopback (%s) only; give --host to serve others\n",
                   o.host.c_str());
    std::printf("showroomd listening on http://%s:%u\n", o.host.c_str(), unsigned(srv.port()));
    std::fflush(stdout);
    int sig = 0;
    sigwait(&stop_signals, &sig);
    std::printf("showroomd: signal %d, finishing queued renders and stopping\n", sig);
    srv.stop();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "showroomd: %s\n", e.what());
    return 1;
  }
  return 0;
}
