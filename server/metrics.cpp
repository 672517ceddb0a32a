#include "metrics.h"

#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>
#include <prometheus/text_serializer.h>

#include <algorithm>
#include <list>
#include <mutex>

#include "render_service.h"

namespace showroom::server {

namespace {
// Seconds: 1 ms to 60 s, about three buckets a decade (lavapipe frames are 10 ms to seconds).
prometheus::Histogram::BucketBoundaries seconds_buckets() {
  return {0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 30, 60};
}
}  // namespace

struct Metrics::Impl {
  std::shared_ptr<prometheus::Registry> registry = std::make_shared<prometheus::Registry>();
  prometheus::Family<prometheus::Counter>& requests = prometheus::BuildCounter()
                                                          .Name("showroom_http_requests_total")
                                                          .Help("HTTP requests answered, by route, method and status")
                                                          .Register(*registry);
  prometheus::Family<prometheus::Histogram>& request_seconds = prometheus::BuildHistogram()
                                                                   .Name("showroom_http_request_seconds")
                                                                   .Help("HTTP request time, arrival to answer, by route")
                                                                   .Register(*registry);
  prometheus::Family<prometheus::Histogram>& pass_seconds = prometheus::BuildHistogram()
                                                                .Name("showroom_pass_gpu_seconds")
                                                                .Help("GPU time of a frame's pass (summed over its samples), by pass")
                                                                .Register(*registry);
  prometheus::Family<prometheus::Histogram>& render_seconds =
      prometheus::BuildHistogram()
          .Name("showroom_render_seconds")
          .Help("render time of frames (graph build to readback) by effect and the rung that ran; via http or stream")
          .Register(*registry);
  prometheus::Family<prometheus::Histogram>& queue_seconds = prometheus::BuildHistogram()
                                                                 .Name("showroom_queue_wait_seconds")
                                                                 .Help("time a frame waited in the render queue before the GPU, via http or stream")
                                                                 .Register(*registry);
  prometheus::Family<prometheus::Histogram>& pick_seconds = prometheus::BuildHistogram()
                                                                .Name("showroom_pick_seconds")
                                                                .Help("time to answer a stream's pick off the render queue (one ray)")
                                                                .Register(*registry);
  prometheus::Family<prometheus::Histogram>& slice_seconds =
      prometheus::BuildHistogram()
          .Name("showroom_job_slice_seconds")
          .Help("time the render thread spent on one job or one slice of a long job (a ladder's render), by class")
          .Register(*registry);
  prometheus::Family<prometheus::Counter>& frames = prometheus::BuildCounter()
                                                        .Name("showroom_frames_total")
                                                        .Help("frames rendered, via http or stream")
                                                        .Register(*registry);
  prometheus::Family<prometheus::Gauge>& gauges = prometheus::BuildGauge()
                                                      .Name("showroom_state")
                                                      .Help("the daemon's state at scrape time, by what")
                                                      .Register(*registry);
  // Frames by scene, for the scenes rendered last: which replica serves a scene is what a balancer
  // that hashes on the scene id decides, and what an operator checks (docs/deploy.md, "A local cluster").
  prometheus::Family<prometheus::Counter>& scene_frames =
      prometheus::BuildCounter()
          .Name("showroom_scene_frames_total")
          .Help("frames rendered of a stored scene (by id), for the 64 scenes this daemon rendered last")
          .Register(*registry);
  std::mutex mu;  // Family::Add is thread-safe; the serializer and the gauges' set are kept together
  std::mutex scenes_mu;
  std::list<std::pair<std::string, prometheus::Counter*>> scenes;  // most recently rendered first
};

Metrics::Metrics() : impl_(std::make_unique<Impl>()) {}
Metrics::~Metrics() = default;

void Metrics::request(const std::string& route, const std::string& method, int status, double ms) {
  impl_->requests.Add({{"route", route}, {"method", method}, {"status", std::to_string(status)}}).Increment();
  impl_->request_seconds.Add({{"route", route}}, seconds_buckets()).Observe(ms / 1000.0);
}

void Metrics::pick(double ms) {
  // A ray takes microseconds: buckets from 20 us.
  static const prometheus::Histogram::BucketBoundaries micro = {2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05};
  impl_->pick_seconds.Add({}, micro).Observe(ms / 1000.0);
}

void Metrics::slice(const char* job_class, double ms) {
  impl_->slice_seconds.Add({{"class", job_class}}, seconds_buckets()).Observe(ms / 1000.0);
}

void Metrics::render(const RenderReply& reply, const char* via, const std::string& scene) {
  impl_->frames.Add({{"via", via}}).Increment();
  if (!scene.empty()) {
    std::lock_guard lock(impl_->scenes_mu);
    auto& list = impl_->scenes;
    auto it = std::find_if(list.begin(), list.end(), [&](auto& e) { return e.first == scene; });
    if (it == list.end()) {
      list.emplace_front(scene, &impl_->scene_frames.Add({{"scene", scene}}));
      if (list.size() > kScenesCounted) {
        impl_->scene_frames.Remove(list.back().second);
        list.pop_back();
      }
    } else {
      list.splice(list.begin(), list, it);
    }
    list.front().second->Increment();
  }
  impl_->queue_seconds.Add({{"via", via}}, seconds_buckets()).Observe(reply.queue_ms / 1000.0);
  for (auto& p : reply.passes)
    if (!p.cpu) impl_->pass_seconds.Add({{"pass", p.name}}, seconds_buckets()).Observe(p.gpu_ms / 1000.0);
  if (reply.effects.empty()) impl_->render_seconds.Add({{"effect", "none"}, {"rung", "none"}, {"via", via}}, seconds_buckets()).Observe(reply.render_ms / 1000.0);
  for (auto& [effect, rung] : reply.effects)
    impl_->render_seconds.Add({{"effect", effect}, {"rung", rung}, {"via", via}}, seconds_buckets()).Observe(reply.render_ms / 1000.0);
}

std::string Metrics::text(const Gauges& g) {
  std::lock_guard lock(impl_->mu);
  auto set = [&](const char* what, uint64_t v) { impl_->gauges.Add({{"what", what}}).Set(double(v)); };
  set("queue_depth", g.queue_depth);
  set("queue_capacity", g.queue_capacity);
  set("streams_open", g.streams_open);
  set("connections_open", g.connections_open);
  set("scenes_resident", g.scenes_resident);
  set("scene_bytes_resident", g.scene_bytes_resident);
  set("vulkan_bytes", g.vulkan_bytes);
  set("validation_messages", g.validation_messages);
  set("nonfinite_values", g.nonfinite_values);
  set("requests_cancelled", g.requests_cancelled);
  set("admitted_bytes", g.admitted_bytes);
  return prometheus::TextSerializer().Serialize(impl_->registry->Collect());
}

}  // namespace showroom::server
