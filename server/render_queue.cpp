#include "render_queue.h"

#include <cstdio>

namespace showroom::server {

RenderQueue::RenderQueue(const vk::ContextOptions& options, size_t capacity) : capacity_(capacity) {
  for (size_t i = 0; i < kEncoders; ++i) encoders_.emplace_back([this] { encode_loop(); });
  thread_ = std::thread([this, options] { run(options); });
}

void RenderQueue::then(std::function<void()> work) {
  if (std::this_thread::get_id() != render_thread_) return work();
  // One follow-up per job carries its bytes (a second would get none: one call per job is meant).
  uint64_t bytes = running_handed_ ? 0 : running_bytes_;
  {
    std::unique_lock lock(mu_);
    slot_cv_.wait(lock, [&] { return follow_ups_in_flight_ < kFollowUpsInFlight; });
    follow_ups_.push_back({std::move(work), bytes});
    ++follow_ups_in_flight_;
  }
  running_handed_ = true;  // only once queued: else the job's end releases them
  follow_cv_.notify_one();
}

void RenderQueue::encode_loop() {
  for (;;) {
    FollowUp f;
    {
      std::unique_lock lock(mu_);
      follow_cv_.wait(lock, [&] { return encoders_stopping_ || !follow_ups_.empty(); });
      if (follow_ups_.empty()) return;  // stopping and drained
      f = std::move(follow_ups_.front());
      follow_ups_.pop_front();
    }
    try {
      f.work();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "showroomd: a job's follow-up escaped with: %s\n", e.what());
    }
    f.work = nullptr;  // what it captured goes before its bytes are released
    {
      std::lock_guard lock(mu_);
      admitted_ -= f.bytes;
      --follow_ups_in_flight_;
    }
    slot_cv_.notify_one();
  }
}

RenderQueue::~RenderQueue() { stop(); }

void RenderQueue::run(vk::ContextOptions options) {
  render_thread_ = std::this_thread::get_id();
  std::unique_ptr<Renderer> renderer;
  try {
    renderer = std::make_unique<Renderer>(options);
    const auto& ctx = renderer->context();
    device_name = ctx.device_name();
    device_type = ctx.device_type();
    api_version = ctx.properties().apiVersion;
    driver_version = ctx.properties().driverVersion;
    vendor_id = ctx.properties().vendorID;
    device_id = ctx.properties().deviceID;
    VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
    VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
    p2.pNext = &driver;
    vkGetPhysicalDeviceProperties2(ctx.physical(), &p2);
    driver_name = driver.driverName;
    driver_info = driver.driverInfo;
    validation_messages_ = ctx.validation_messages();
    effects = renderer->effects_catalog();
    renderer->warm_up();  // the built-in studio environment, prefiltered before the first request
  } catch (...) {
    std::lock_guard lock(mu_);
    init_error_ = std::current_exception();
    ready_ = finished_ = true;
    ready_cv_.notify_all();
    finished_cv_.notify_all();
    return;
  }
  {
    std::lock_guard lock(mu_);
    ready_ = true;
  }
  ready_cv_.notify_all();
  for (;;) {
    Entry entry;
    {
      std::unique_lock lock(mu_);
      // Nothing queued for a while (not merely between a stream's samples): big frames' memory
      // goes back before the wait goes on.
      if (!cv_.wait_for(lock, kIdleAfter, [&] { return stopping_ || !jobs_.empty(); })) {
        lock.unlock();
        renderer->idle();
        lock.lock();
      }
      cv_.wait(lock, [&] { return stopping_ || !jobs_.empty(); });
      if (jobs_.empty()) break;  // stopping and drained
      if (stopping_ && std::chrono::steady_clock::now() > deadline_) {
        std::fprintf(stderr, "showroomd: drain deadline passed; %zu queued jobs dropped\n", jobs_.size());
        std::deque<Entry> dropped;
        dropped.swap(jobs_);
        for (auto& e : dropped) admitted_ -= e.bytes;
        lock.unlock();  // what the jobs hold may push again (and be refused) as it goes
        dropped.clear();
        break;
      }
      size_t k = next_job(std::chrono::steady_clock::now());
      entry = std::move(jobs_[k]);
      jobs_.erase(jobs_.begin() + ptrdiff_t(k));
      served(entry.tag);
      running_cancel_ = entry.cancel;
    }
    running_bytes_ = entry.bytes;
    running_handed_ = false;
    running_waited_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - entry.queued).count();
    try {
      Cancel::Scope scope(entry.cancel.get());
      entry.job(*renderer);
    } catch (const std::exception& e) {
      // Jobs report their own errors; anything escaping is a bug, logged and survived.
      std::fprintf(stderr, "showroomd: render job escaped with: %s\n", e.what());
    }
    {
      std::lock_guard lock(mu_);
      running_cancel_.reset();
    }
    entry.job = nullptr;  // what it captured goes before its bytes are released
    if (!running_handed_) {
      std::lock_guard lock(mu_);
      admitted_ -= entry.bytes;
    }
    running_bytes_ = 0;  // a then() outside a job (after_job, on_shutdown) carries nothing
    running_handed_ = true;
    validation_messages_ = renderer->context().validation_messages();
    nonfinite_values_ = renderer->nonfinite_values();
    if (after_job) after_job();
  }
  if (on_shutdown) on_shutdown();
  validation_messages_ = renderer->context().validation_messages();
  renderer.reset();
  {
    std::lock_guard lock(mu_);
    finished_ = true;
  }
  finished_cv_.notify_all();
}

void RenderQueue::wait_ready() {
  std::unique_lock lock(mu_);
  ready_cv_.wait(lock, [&] { return ready_; });
  if (init_error_) std::rethrow_exception(init_error_);
}

size_t RenderQueue::next_job(std::chrono::steady_clock::time_point now) {
  auto served_at = [](const auto& map, const auto& key) {
    auto it = map.find(key);
    return it == map.end() ? uint64_t(0) : it->second;
  };
  size_t best = 0;
  std::tuple<int, uint64_t, uint64_t, std::chrono::steady_clock::time_point> best_key;
  for (size_t i = 0; i < jobs_.size(); ++i) {
    const Entry& e = jobs_[i];
    int aged = int((now - e.queued) / kAgeStep);
    std::tuple key{std::max(0, int(e.tag.cls) - aged), served_at(tenant_served_, e.tag.tenant),
                   served_at(client_served_, std::make_pair(e.tag.tenant, e.tag.client)), e.queued};
    if (i == 0 || key < best_key) best = i, best_key = key;
  }
  return best;
}

void RenderQueue::served(const JobTag& tag) {
  ++serve_tick_;
  tenant_served_[tag.tenant] = serve_tick_;
  client_served_[{tag.tenant, tag.client}] = serve_tick_;
  // Clients come and go (a connection each): the turns of those not served for long are forgotten.
  if (client_served_.size() > 4096)
    std::erase_if(client_served_, [&](auto& c) { return c.second + 2048 < serve_tick_; });
  if (tenant_served_.size() > 4096)
    std::erase_if(tenant_served_, [&](auto& t) { return t.second + 2048 < serve_tick_; });
}

RenderQueue::Admit RenderQueue::admit(Job job, uint64_t bytes, std::shared_ptr<Cancel> cancel, JobTag tag) {
  {
    std::lock_guard lock(mu_);
    if (stopping_) return Admit::stopping;
    if (jobs_.size() >= capacity_) return Admit::full;
    if (admitted_ > 0 && bytes > memory_limit_ - std::min(admitted_, memory_limit_)) return Admit::memory;
    admitted_ += bytes;
    // Every job can be cancelled (at the drain deadline), with a token of its own if it has none.
    jobs_.push_back({std::move(job), bytes, cancel ? std::move(cancel) : std::make_shared<Cancel>(), std::chrono::steady_clock::now(),
                     std::move(tag)});
  }
  cv_.notify_one();
  return Admit::ok;
}

std::optional<RenderQueue::Reservation> RenderQueue::reserve(uint64_t bytes) {
  std::lock_guard lock(mu_);
  if (bytes > memory_limit_ - std::min(admitted_, memory_limit_)) return std::nullopt;
  admitted_ += bytes;
  return Reservation(this, bytes);
}

bool RenderQueue::resize(Reservation& r, uint64_t bytes) {
  std::lock_guard lock(mu_);
  uint64_t held = r.q_ ? r.bytes_ : 0;
  if (bytes > held && bytes - held > memory_limit_ - std::min(admitted_, memory_limit_)) return false;
  admitted_ = admitted_ - held + bytes;
  r.q_ = this;
  r.bytes_ = bytes;
  return true;
}

void RenderQueue::Reservation::release() {
  if (!q_) return;
  std::lock_guard lock(q_->mu_);
  q_->admitted_ -= bytes_;
  q_ = nullptr;
}

uint64_t RenderQueue::admitted_bytes() const {
  std::lock_guard lock(mu_);
  return admitted_;
}

bool RenderQueue::push(Job job, std::shared_ptr<Cancel> cancel, JobTag tag) {
  {
    std::lock_guard lock(mu_);
    if (stopping_) return false;
    jobs_.push_back({std::move(job), 0, cancel ? std::move(cancel) : std::make_shared<Cancel>(), std::chrono::steady_clock::now(),
                     std::move(tag)});
  }
  cv_.notify_one();
  return true;
}

void RenderQueue::stop(std::chrono::steady_clock::time_point deadline) {
  {
    std::lock_guard lock(mu_);
    if (!stopping_ || deadline < deadline_) deadline_ = deadline;
    stopping_ = true;
  }
  cv_.notify_all();
  {
    // The queue runs out until the deadline; then the job still running is cancelled, and ends
    // at its next slice (a long ladder or an abandoned 256-sample render must not hold the
    // process past the drain timeout).
    std::unique_lock lock(mu_);
    auto done = [&] { return finished_; };
    if (deadline_ == std::chrono::steady_clock::time_point::max()) finished_cv_.wait(lock, done);
    else if (!finished_cv_.wait_until(lock, deadline_, done) && running_cancel_) {
      std::fprintf(stderr, "showroomd: drain deadline passed; the running job is stopped at its next slice\n");
      running_cancel_->cancel(Cancel::Reason::shutdown);
    }
  }
  if (thread_.joinable()) thread_.join();
  {
    std::lock_guard lock(mu_);
    encoders_stopping_ = true;
  }
  follow_cv_.notify_all();
  for (auto& t : encoders_)
    if (t.joinable()) t.join();
}

size_t RenderQueue::depth() const {
  std::lock_guard lock(mu_);
  return jobs_.size();
}

}  // namespace showroom::server
