#include "render_queue.h"

#include <cstdio>

namespace showroom::server {

RenderQueue::RenderQueue(const vk::ContextOptions& options, size_t capacity)
    : capacity_(capacity), thread_([this, options] { run(options); }) {}

RenderQueue::~RenderQueue() { stop(); }

void RenderQueue::run(vk::ContextOptions options) {
  std::unique_ptr<Renderer> renderer;
  try {
    renderer = std::make_unique<Renderer>(options);
    const auto& ctx = renderer->context();
    device_name = ctx.device_name();
    device_type = ctx.device_type();
    api_version = ctx.properties().apiVersion;
    validation_messages_ = ctx.validation_messages();
  } catch (...) {
    std::lock_guard lock(mu_);
    init_error_ = std::current_exception();
    ready_ = true;
    ready_cv_.notify_all();
    return;
  }
  {
    std::lock_guard lock(mu_);
    ready_ = true;
  }
  ready_cv_.notify_all();
  for (;;) {
    Job job;
    {
      std::unique_lock lock(mu_);
      cv_.wait(lock, [&] { return stopping_ || !jobs_.empty(); });
      if (jobs_.empty()) break;  // stopping and drained
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    try {
      job(*renderer);
    } catch (const std::exception& e) {
      // Jobs report their own errors; anything escaping is a bug, logged and survived.
      std::fprintf(stderr, "showroomd: render job escaped with: %s\n", e.what());
    }
    validation_messages_ = renderer->context().validation_messages();
  }
  if (on_shutdown) on_shutdown();
  validation_messages_ = renderer->context().validation_messages();
}

void RenderQueue::wait_ready() {
  std::unique_lock lock(mu_);
  ready_cv_.wait(lock, [&] { return ready_; });
  if (init_error_) std::rethrow_exception(init_error_);
}

bool RenderQueue::try_push(Job job) {
  {
    std::lock_guard lock(mu_);
    if (stopping_ || jobs_.size() >= capacity_) return false;
    jobs_.push_back(std::move(job));
  }
  cv_.notify_one();
  return true;
}

bool RenderQueue::push(Job job) {
  {
    std::lock_guard lock(mu_);
    if (stopping_) return false;
    jobs_.push_back(std::move(job));
  }
  cv_.notify_one();
  return true;
}

void RenderQueue::stop() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

size_t RenderQueue::depth() const {
  std::lock_guard lock(mu_);
  return jobs_.size();
}

}  // namespace showroom::server
