// Soak: N clients for T minutes against a stored scene in a real showroomd (a child process, no
// validation layer), half over HTTP (GET /v1/render) and half over /v1/stream (an orbit message
// after each frame). Every 10 s it samples the daemon's RSS, open descriptors and Vulkan device
// memory; at the end it prints throughput, p50/p99 latency per kind, errors, and the RSS slope
// after warm-up (least squares, with its standard error). --abandon-s N adds a client that every N
// seconds sends a 256-sample render and hangs up after a second (the daemon must cancel it: the
// others' latency and the RSS should not move).
//   bin/showroom-soak [--clients 4] [--minutes 10] [--size 512] [--scene FILE.glb] [--sample-s 10] [--abandon-s 0]
// --mix: issue 35's mixed load on the default scene instead (mix.h), for --minutes, against each
// --daemon PATH in turn (default: this build's), one after the other, and a table of both:
//   bin/showroom-soak --mix --minutes 3 --daemon /tmp/old/bin/showroomd --daemon bin/showroomd
// --interactive-ms N: the orbiting sessions ask for dynamic resolution.
#include <sys/types.h>
#include <dirent.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "daemon.h"
#include "mix.h"
#include "http_client.h"
#include "ws_client.h"

using namespace showroom;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

namespace {
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

int open_fds(pid_t pid) {
  DIR* d = opendir(("/proc/" + std::to_string(pid) + "/fd").c_str());
  if (!d) return -1;
  int n = 0;
  while (readdir(d)) ++n;
  closedir(d);
  return n - 2;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(p * double(v.size())))];
}

struct Sample {
  double t_s, rss_mb, vulkan_mb;
  int fds;
  uint64_t done;
};
}  // namespace

int main(int argc, char** argv) {
  int clients = 4, size = 512, sample_s = 10, abandon_s = 0;
  double minutes = 10;
  std::string scene_file;
  bool mix = false;
  double interactive_ms = 0;
  std::vector<std::string> daemons;
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--mix") mix = true;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--mix") {
      --i;
      continue;
    }
    if (a == "--daemon") daemons.push_back(argv[i + 1]);
    else if (a == "--interactive-ms") interactive_ms = std::atof(argv[i + 1]);
    if (a == "--clients") clients = std::max(1, std::atoi(argv[i + 1]));
    else if (a == "--minutes") minutes = std::atof(argv[i + 1]);
    else if (a == "--size") size = std::max(16, std::atoi(argv[i + 1]));
    else if (a == "--scene") scene_file = argv[i + 1];
    else if (a == "--sample-s") sample_s = std::max(1, std::atoi(argv[i + 1]));
    else if (a == "--abandon-s") abandon_s = std::max(0, std::atoi(argv[i + 1]));
  }
  if (mix) {
    if (daemons.empty()) daemons.push_back("");
    std::vector<soak::MixResult> results;
    for (auto& path : daemons) results.push_back(soak::run_mix(path, minutes, interactive_ms));
    soak::print_mix(results);
    bool clean = true;
    for (auto& r : results) clean = clean && r.lost == 0;
    return clean ? 0 : 1;
  }
  test::Daemon d({"--queue", "64", "--quiet"}, 0, false);
  auto port = d.port();
  std::string id = "default";
  if (!scene_file.empty()) {
    std::ifstream in(scene_file, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    auto r = client::http_request("127.0.0.1", port, "POST", "/v1/scenes", bytes, "model/gltf-binary");
    if (r.status != 200 && r.status != 201) {
      std::fprintf(stderr, "soak: the scene was refused: %d %s\n", r.status, r.body.c_str());
      return 1;
    }
    id = json::parse(r.body)["id"];
  }
  std::printf("soak: %d clients (%d HTTP, %d stream) for %.1f min, %dx%d, scene %s, daemon pid %d\n", clients,
              (clients + 1) / 2, clients / 2, minutes, size, size, id.c_str(), int(d.pid()));
  auto end = Clock::now() + std::chrono::milliseconds(int64_t(minutes * 60000));
  std::mutex mu;
  std::vector<double> http_ms, stream_ms;
  std::atomic<uint64_t> done{0}, errors{0};
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      std::string q = "scene=" + id + "&width=" + std::to_string(size) + "&height=" + std::to_string(size);
      if (c % 2 == 0) {  // HTTP
        while (Clock::now() < end) {
          auto t = Clock::now();
          try {
            auto r = client::http_request("127.0.0.1", port, "GET", "/v1/render?" + q + "&format=jpeg", "", "", 60);
            if (r.status != 200) ++errors;
            else {
              std::lock_guard lock(mu);
              http_ms.push_back(ms_since(t));
            }
          } catch (const std::exception&) {
            ++errors;
          }
          ++done;
        }
        return;
      }
      // Stream: a new session every 50 frames, so sessions come and go too.
      while (Clock::now() < end) {
        try {
          client::WsClient ws(port, "/v1/stream?" + q + "&format=jpeg", 60000);
          ws.read_frame();
          for (int seq = 1; seq <= 50 && Clock::now() < end; ++seq) {
            auto t = Clock::now();
            ws.send({{"seq", seq}, {"camera", {{"orbit", {{"yaw", seq * 7.0}, {"pitch", 15}, {"distance", 4}}}}}});
            auto [head, image] = ws.read_fresh_frame();  // past refinements of the view before it
            if (head["seq"] != seq) ++errors;
            {
              std::lock_guard lock(mu);
              stream_ms.push_back(ms_since(t));
            }
            ++done;
          }
          ws.close();
        } catch (const std::exception&) {
          ++errors;
        }
      }
    });
  }
  std::atomic<uint64_t> abandoned{0};
  if (abandon_s > 0)
    threads.emplace_back([&] {
      std::string target = "/v1/render?scene=" + id + "&width=" + std::to_string(size) + "&height=" + std::to_string(size) +
                           "&samples=256&format=jpeg";
      for (auto next = Clock::now() + std::chrono::seconds(abandon_s); next < end; next += std::chrono::seconds(abandon_s)) {
        std::this_thread::sleep_until(next);
        try {
          boost::asio::io_context ioc;
          boost::asio::ip::tcp::socket sock(ioc);
          sock.connect({boost::asio::ip::make_address("127.0.0.1"), port});
          boost::asio::write(sock, boost::asio::buffer("GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
          std::this_thread::sleep_for(std::chrono::seconds(1));
          ++abandoned;
        } catch (const std::exception&) {
          ++errors;
        }
      }
    });
  std::vector<Sample> samples;
  auto start = Clock::now();
  std::printf("%8s %10s %10s %6s %10s\n", "t (s)", "RSS (MB)", "Vk (MB)", "fds", "done");
  for (;;) {
    double t = ms_since(start) / 1000.0;
    double vk = -1;
    try {
      auto h = json::parse(client::http_request("127.0.0.1", port, "GET", "/healthz", "", "", 10).body);
      vk = h["vulkan_memory"]["bytes"].get<double>() / 1048576.0;
    } catch (const std::exception&) {
      ++errors;
    }
    Sample s{t, d.rss_kb() / 1024.0, vk, open_fds(d.pid()), done.load()};
    samples.push_back(s);
    std::printf("%8.0f %10.1f %10.1f %6d %10llu\n", s.t_s, s.rss_mb, s.vulkan_mb, s.fds, (unsigned long long)s.done);
    std::fflush(stdout);
    if (Clock::now() >= end) break;
    std::this_thread::sleep_until(std::min(end, start + std::chrono::seconds(sample_s * int64_t(samples.size()))));
  }
  for (auto& th : threads) th.join();
  double secs = ms_since(start) / 1000.0;
  // RSS slope after warm-up (the first fifth of the run, at least one sample), MB per minute.
  size_t from = std::max<size_t>(1, samples.size() / 5);
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = from; i < samples.size(); ++i) {
    double x = samples[i].t_s / 60.0, y = samples[i].rss_mb;
    n += 1, sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  double slope = 0, se = 0;
  if (n >= 3) {
    slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    double icept = (sy - slope * sx) / n, sse = 0;
    for (size_t i = from; i < samples.size(); ++i) {
      double r = samples[i].rss_mb - (icept + slope * samples[i].t_s / 60.0);
      sse += r * r;
    }
    se = std::sqrt(sse / (n - 2) / (sxx - sx * sx / n));
  }
  std::printf("throughput  %.2f requests+frames/s (%llu in %.0f s)\n", double(done.load()) / secs, (unsigned long long)done.load(), secs);
  std::printf("http        %zu renders, p50 %.1f ms, p99 %.1f ms\n", http_ms.size(), percentile(http_ms, 0.5), percentile(http_ms, 0.99));
  std::printf("stream      %zu frames, message to frame p50 %.1f ms, p99 %.1f ms\n", stream_ms.size(), percentile(stream_ms, 0.5),
              percentile(stream_ms, 0.99));
  std::printf("errors      %llu\n", (unsigned long long)errors.load());
  if (abandon_s > 0) {
    uint64_t cancelled = 0;
    try {
      cancelled = json::parse(client::http_request("127.0.0.1", port, "GET", "/healthz", "", "", 10).body)["cancelled"];
    } catch (const std::exception&) {
    }
    std::printf("abandoned   %llu 256-sample renders; the daemon cancelled %llu requests\n", (unsigned long long)abandoned.load(),
                (unsigned long long)cancelled);
  }
  std::printf("RSS         %.1f MB at the end; slope after warm-up %.2f +- %.2f MB/min (%d samples)\n", samples.back().rss_mb, slope, se,
              int(n));
  int status = d.stop();
  std::printf("daemon exit %d\n", WIFEXITED(status) ? WEXITSTATUS(status) : -1);
  return errors.load() == 0 ? 0 : 1;
}
