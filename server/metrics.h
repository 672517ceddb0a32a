#pragma once
// GET /metrics: the daemon's counters, gauges and histograms in the Prometheus text format
// (prometheus-cpp's registry and serializer; the daemon's own HTTP server serves them).
#include <cstdint>
#include <memory>
#include <string>

namespace showroom::server {

struct RenderReply;

class Metrics {
 public:
  Metrics();
  ~Metrics();
  // One answered request: its route (a fixed label: the route table's path, or "other"), method and status.
  void request(const std::string& route, const std::string& method, int status, double ms);
  // A rendered frame (HTTP or stream): its passes' GPU time, and its render time once per effect rung
  // that ran; and one more frame of `scene` (a stored scene's id or "default"; "": a scene sent with
  // the request, not counted by scene).
  void render(const RenderReply& reply, const char* via, const std::string& scene);
  // How many scenes showroom_scene_frames_total counts at most: the ones rendered last.
  static constexpr size_t kScenesCounted = 64;
  // A pick answered on a stream's strand: the trace's time.
  void pick(double ms);
  // A job, or a slice of one, that the render thread ran: how long it held the thread, by class.
  void slice(const char* job_class, double ms);
  // The values read at scrape time.
  struct Gauges {
    uint64_t queue_depth = 0, queue_capacity = 0, streams_open = 0, connections_open = 0;
    uint64_t scenes_resident = 0, scene_bytes_resident = 0, vulkan_bytes = 0;
    uint64_t validation_messages = 0, nonfinite_values = 0;
    uint64_t requests_cancelled = 0;  // work stopped because its client hung up
    uint64_t admitted_bytes = 0;      // the memory budget's use: queued and running jobs, stream reservations
  };
  std::string text(const Gauges& g);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};


}  // namespace showroom::server
