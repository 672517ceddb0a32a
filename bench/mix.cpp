#include "mix.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <thread>

#include "daemon.h"
#include "http_client.h"
#include "ws_client.h"

namespace showroom::soak {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

namespace {
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }
}  // namespace

double Latencies::p(double q) const {
  if (ms.empty()) return 0;
  std::vector<double> v = ms;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(q * double(v.size())))];
}
double Latencies::max() const { return ms.empty() ? 0 : *std::max_element(ms.begin(), ms.end()); }

MixResult run_mix(const std::string& binary, double minutes, double interactive_ms) {
  MixResult out;
  out.daemon = binary.empty() ? "this build" : binary;
  test::Daemon d({"--queue", "64", "--quiet"}, 0, false, "", binary);
  const uint16_t port = d.port();
  const std::string render = "/v1/render?quality=balanced&width=512&height=512&format=jpeg";
  std::printf("mix: %s (pid %d), %.1f min%s\n", out.daemon.c_str(), int(d.pid()), minutes,
              interactive_ms > 0 ? (", orbits at interactive_ms=" + std::to_string(interactive_ms)).c_str() : "");
  std::fflush(stdout);
  client::http_request("127.0.0.1", port, "GET", render, "", "", 120);  // warm
  for (int i = 0; i < 20; ++i) {
    auto t = Clock::now();
    auto r = client::http_request("127.0.0.1", port, "GET", render, "", "", 120);
    if (r.status == 200) out.http_alone.ms.push_back(ms_since(t));
  }
  std::mutex mu;
  std::atomic<unsigned long long> lost{0};
  auto record = [&](Latencies& l, double ms) {
    std::lock_guard lock(mu);
    l.ms.push_back(ms);
  };
  out.rss_start_mb = d.rss_kb() / 1024.0;
  const auto start = Clock::now(), end = start + std::chrono::milliseconds(int64_t(minutes * 60000));
  std::vector<std::thread> threads;
  for (int s = 0; s < 2; ++s)  // orbiting, the first with picks
    threads.emplace_back([&, s] {
      while (Clock::now() < end) {
        try {
          std::string dynamic = interactive_ms > 0 ? "&interactive_ms=" + std::to_string(interactive_ms) : "";
          client::WsClient ws(port, "/v1/stream?scene=default&format=jpeg" + dynamic, 60000);
          ws.read_frame();
          int64_t seq = 0;
          auto next = Clock::now(), next_pick = next + std::chrono::milliseconds(250);
          while (Clock::now() < end) {
            std::this_thread::sleep_until(next);
            auto sent = Clock::now();
            next = sent + std::chrono::milliseconds(100);
            int64_t cam = ++seq, pick = 0;
            auto pick_sent = sent;
            ws.send({{"seq", cam}, {"camera", {{"orbit", {{"yaw", double(cam % 360)}, {"pitch", 12 + s * 5}, {"distance", 4}}}}}});
            if (s == 0 && sent >= next_pick) {
              pick = ++seq;
              next_pick += std::chrono::milliseconds(250);
              pick_sent = Clock::now();
              ws.send({{"seq", pick}, {"pick", {{"x", 256}, {"y", 200 + int(pick % 100)}}}});
            }
            bool framed = false, picked = pick == 0;
            while (!framed || !picked) {
              auto m = ws.read();
              if (!m.text) continue;
              json j = m.json();
              if (j["type"] == "error") throw std::runtime_error(j.dump());
              if (j["type"] == "pick" && j["seq"] == pick) {
                if (std::getenv("MIX_DEBUG")) std::fprintf(stderr, "pick %.2f ms, server %s\n", ms_since(pick_sent), j.value("ms", json()).dump().c_str());
                record(out.pick, ms_since(pick_sent));
                picked = true;
              } else if (j["type"] == "frame") {
                // A frame carries the seq of the session's last message: the pick's, sent after the camera's.
                if (j["seq"].get<int64_t>() >= cam && j.value("samples", 1) <= 1) {
                  record(out.orbit, ms_since(sent));
                  record(out.orbit_render, j.value("render_ms", 0.0));
                  if (j.contains("queue_ms")) record(out.orbit_queue, j["queue_ms"].get<double>());  // not in old builds
                  framed = true;
                }
              }
            }
          }
          ws.close();
        } catch (const std::exception& e) {
          if (Clock::now() < end) std::fprintf(stderr, "mix: orbit: %s\n", e.what());
          ++lost;
        }
      }
    });
  for (int s = 0; s < 2; ++s)  // resting, refining to 64 samples, then turned by a degree
    threads.emplace_back([&, s] {
      while (Clock::now() < end) {
        try {
          client::WsClient ws(port, "/v1/stream?scene=default&format=jpeg&refine=64", 60000);
          ws.read_frame();
          auto rest = Clock::now();
          for (int64_t seq = 1; Clock::now() < end;) {
            auto [head, image] = ws.read_frame();
            int samples = head.value("samples", 1);
            if (samples <= 1) continue;
            {
              std::lock_guard lock(mu);
              out.refine_samples = std::max(out.refine_samples, samples);
            }
            if (samples < 64) continue;
            record(out.refine, ms_since(rest));
            rest = Clock::now();
            ws.send({{"seq", seq}, {"camera", {{"orbit", {{"yaw", double(seq % 360) + 90 * s}, {"pitch", 20}, {"distance", 4}}}}}});
            ++seq;
          }
          ws.close();
        } catch (const std::exception& e) {
          if (Clock::now() < end) std::fprintf(stderr, "mix: refine: %s\n", e.what());
          ++lost;
        }
      }
    });
  threads.emplace_back([&] {  // the ladder, looped
    while (Clock::now() < end) {
      auto t = Clock::now();
      try {
        auto r = client::http_request("127.0.0.1", port, "GET", "/v1/ladder?effect=ao&width=256&height=256", "", "", 600);
        if (r.status == 200) record(out.ladder, ms_since(t));
        else ++lost, std::fprintf(stderr, "mix: ladder: %d %s\n", r.status, r.body.c_str());
      } catch (const std::exception& e) {
        std::fprintf(stderr, "mix: ladder: %s\n", e.what());
        ++lost;
      }
    }
  });
  threads.emplace_back([&] {  // HTTP renders, looped
    while (Clock::now() < end) {
      auto t = Clock::now();
      try {
        auto r = client::http_request("127.0.0.1", port, "GET", render, "", "", 120);
        if (r.status == 200) record(out.http, ms_since(t));
        else ++lost, std::fprintf(stderr, "mix: render: %d %s\n", r.status, r.body.c_str());
      } catch (const std::exception& e) {
        std::fprintf(stderr, "mix: render: %s\n", e.what());
        ++lost;
      }
    }
  });
  for (auto& t : threads) t.join();
  out.seconds = ms_since(start) / 1000.0;
  out.rss_end_mb = d.rss_kb() / 1024.0;
  out.lost = lost.load();
  int status = d.stop();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) ++out.lost;
  return out;
}

void print_mix(const std::vector<MixResult>& results) {
  std::printf("\n%-34s", "mixed load, per class");
  for (size_t i = 0; i < results.size(); ++i) std::printf(" | %-31s", ("[" + std::to_string(i + 1) + "]").c_str());
  std::printf("\n%-34s", "");
  for (size_t i = 0; i < results.size(); ++i) std::printf(" | %9s %9s %9s %-1s", "p50", "p99", "max", "n");
  std::printf("\n");
  auto row = [&](const char* name, Latencies MixResult::*l) {
    std::printf("%-34s", name);
    for (auto& r : results)
      std::printf(" | %9.1f %9.1f %9.1f %zu", (r.*l).p(0.5), (r.*l).p(0.99), (r.*l).max(), (r.*l).ms.size());
    std::printf("\n");
  };
  row("pick, message to answer (ms)", &MixResult::pick);
  row("orbit, message to frame (ms)", &MixResult::orbit);
  row("orbit, the frame's own render (ms)", &MixResult::orbit_render);
  row("orbit, the frame's queue wait (ms)", &MixResult::orbit_queue);
  row("refine, view to 64 samples (ms)", &MixResult::refine);
  row("http 512 balanced, loaded (ms)", &MixResult::http);
  row("http 512 balanced, alone (ms)", &MixResult::http_alone);
  row("ladder ao 256 (ms)", &MixResult::ladder);
  for (size_t i = 0; i < results.size(); ++i) {
    auto& r = results[i];
    double s = std::max(1.0, r.seconds);
    std::printf("[%zu] %s: %.0f s; per s: %.2f orbit frames, %.2f picks, %.3f refined views, %.2f renders, %.3f ladders; "
                "%d samples at most; lost %llu; RSS %.1f -> %.1f MB\n",
                i + 1, r.daemon.c_str(), r.seconds, r.orbit.ms.size() / s, r.pick.ms.size() / s, r.refine.ms.size() / s,
                r.http.ms.size() / s, r.ladder.ms.size() / s, r.refine_samples, r.lost, r.rss_start_mb, r.rss_end_mb);
  }
}

}  // namespace showroom::soak
