#pragma once
#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>

#include "renderer.h"

namespace showroom::server {

// The GPU is driven by one thread that owns the Renderer. Sessions hand it jobs through a
// bounded queue; a full queue is refused (503) rather than buffered without limit.
class RenderQueue {
 public:
  using Job = std::function<void(Renderer&)>;
  RenderQueue(const vk::ContextOptions& options, size_t capacity);
  ~RenderQueue();
  // Blocks until the renderer is up; rethrows its construction error.
  void wait_ready();
  // false when `capacity` jobs are already waiting.
  bool try_push(Job job);
  // For streaming sessions, which keep at most one job queued each (their number is bounded by
  // --max-streams): never refused for depth. false only while stopping.
  bool push(Job job);
  void stop();
  // Runs on the render thread after the last job, before the renderer is destroyed: where
  // GPU objects that jobs kept (cached scenes) must be released.
  std::function<void()> on_shutdown;
  size_t depth() const;
  size_t capacity() const { return capacity_; }
  // Filled once the renderer is up.
  std::string device_name, device_type;
  uint32_t api_version = 0;
  uint64_t validation_messages() const { return validation_messages_.load(); }

 private:
  void run(vk::ContextOptions options);
  size_t capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Job> jobs_;
  bool stopping_ = false;
  bool ready_ = false;
  std::exception_ptr init_error_;
  std::condition_variable ready_cv_;
  std::atomic<uint64_t> validation_messages_{0};
  std::thread thread_;
};

}  // namespace showroom::server
