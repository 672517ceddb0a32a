#include "render_queue.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace showroom::server {

RenderQueue::RenderQueue(const vk::ContextOptions& options, size_t capacity) : capacity_(capacity) {
  for (size_t i = 0; i < kEncoders; ++i) encoders_.emplace_back([this] { encode_loop(); });
  worker_ = std::thread([this] { worker_loop(); });
  thread_ = std::thread([this, options] { run(options); });
}

void RenderQueue::again(std::function<void()> beside) {
  if (std::this_thread::get_id() != render_thread_) return;  // only a running job goes on
  running_again_ = true;
  running_beside_ = std::move(beside);
}

void RenderQueue::worker_loop() {
  // Per thread on Linux, and inherited by the threads the work starts (for_each_parallel's).
  setpriority(PRIO_PROCESS, pid_t(syscall(SYS_gettid)), kWorkerNice);
  for (;;) {
    Parked p;
    {
      std::unique_lock lock(mu_);
      worker_cv_.wait(lock, [&] { return worker_stopping_ || !parked_.empty(); });
      if (parked_.empty()) return;  // stopping and drained
      p = std::move(parked_.front());
      parked_.pop_front();
      ++parked_running_;
      worker_cancel_ = p.entry.cancel;
    }
    try {
      Cancel::Scope scope(p.entry.cancel.get());
      p.work();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "showroomd: a job's CPU work escaped with: %s\n", e.what());
    } catch (...) {
      std::fprintf(stderr, "showroomd: a job's CPU work escaped\n");
    }
    p.work = nullptr;
    {
      std::lock_guard lock(mu_);
      worker_cancel_.reset();
      --parked_running_;
      p.entry.queued = std::chrono::steady_clock::now();
      jobs_.push_back(std::move(p.entry));
    }
    cv_.notify_one();
  }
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
  // Before the device is made: a CPU driver's threads (lavapipe's) are started here and inherit
  // it, so that the network threads (picks answered on a session's strand) and the encoders go
  // first when the cores are busy rendering. The CPU worker is lower still.
  setpriority(PRIO_PROCESS, pid_t(syscall(SYS_gettid)), kRenderNice);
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
      // Stopping, the queue runs out: the jobs on the CPU worker come back to it first.
      cv_.wait(lock, [&] { return !jobs_.empty() || (stopping_ && parked_.empty() && parked_running_ == 0); });
      if (jobs_.empty()) break;  // stopping and drained
      if (stopping_ && std::chrono::steady_clock::now() > deadline_) {
        // A job cut into slices that has begun (a sampled render, a ladder, one back from the CPU
        // worker) is running work: cancelled, it runs once more and answers (503, shutting down).
        // Jobs that never ran are dropped.
        std::deque<Entry> dropped, begun;
        for (auto& e : jobs_) {
          bool started = e.tag.since != std::chrono::steady_clock::time_point{} && !e.last_run;
          if (started) {
            e.last_run = true;
            e.cancel->cancel(Cancel::Reason::shutdown);
          }
          (started ? begun : dropped).push_back(std::move(e));
        }
        jobs_.swap(begun);
        if (!dropped.empty()) std::fprintf(stderr, "showroomd: drain deadline passed; %zu queued jobs dropped\n", dropped.size());
        for (auto& e : dropped) admitted_ -= e.bytes;
        if (jobs_.empty()) {
          lock.unlock();  // what the jobs hold may push again (and be refused) as it goes
          dropped.clear();
          break;
        }
        lock.unlock();
        dropped.clear();
        lock.lock();
        if (jobs_.empty()) break;
      }
      size_t k = next_job(std::chrono::steady_clock::now());
      entry = std::move(jobs_[k]);
      jobs_.erase(jobs_.begin() + ptrdiff_t(k));
      if (!entry.cancel->cancelled()) served(entry.tag);  // a cancelled job's run is not its client's turn
      running_cancel_ = entry.cancel;
      running_tag_ = entry.tag;
      running_since_ = std::chrono::steady_clock::now();
    }
    running_bytes_ = entry.bytes;
    running_handed_ = false;
    running_again_ = false;
    running_beside_ = nullptr;
    running_waited_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - entry.queued).count();
    auto started = std::chrono::steady_clock::now();
    auto slice_ms = [&] { return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count(); };
    try {
      Cancel::Scope scope(entry.cancel.get());
      entry.job(*renderer);
    } catch (const std::exception& e) {
      // Jobs report their own errors; anything escaping is a bug, logged and survived.
      std::fprintf(stderr, "showroomd: render job escaped with: %s\n", e.what());
    }
    const JobClass entry_class = entry.tag.cls;
    const double ran_ms = slice_ms();
    {
      std::lock_guard lock(mu_);
      double& mean = mean_slice_ms_[size_t(entry_class)];
      mean = mean > 0 ? 0.8 * mean + 0.2 * ran_ms : ran_ms;
    }
    validation_messages_ = renderer->context().validation_messages();
    nonfinite_values_ = renderer->nonfinite_values();
    if (running_again_) {  // a slice of it ran: queued again, its bytes still admitted
      if (entry.tag.since == std::chrono::steady_clock::time_point{}) entry.tag.since = entry.queued;  // it ages as one job
      std::unique_lock lock(mu_);
      running_cancel_.reset();
      if (running_handed_) entry.bytes = 0;  // a follow-up took them
      running_again_ = false;
      if (running_beside_) {
        parked_.push_back({std::move(entry), std::move(running_beside_)});
        running_beside_ = nullptr;
        lock.unlock();
        worker_cv_.notify_one();
      } else {
        entry.queued = std::chrono::steady_clock::now();
        jobs_.push_back(std::move(entry));
      }
      running_bytes_ = 0;
      running_handed_ = true;
      if (after_job) after_job(entry_class, ran_ms);
      continue;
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
    if (after_job) after_job(entry_class, ran_ms);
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
  // An aged job takes a turn above its class, and then every client that had a job of the highest
  // class waiting then takes its turn, by class alone, before the next aged one. So an interactive
  // job waits for at most one slice of lower-class work, and under any load aged work gets one
  // turn in (1 + the interactive clients waiting).
  const bool aging = owed_turns_ == 0;
  size_t best = 0;
  int top = int(JobClass::batch);  // the highest class waiting, by class alone
  std::tuple<int, uint64_t, uint64_t, std::chrono::steady_clock::time_point> best_key;
  for (size_t i = 0; i < jobs_.size(); ++i) {
    const Entry& e = jobs_[i];
    // A cancelled job (its client left, a newer message made it stale) ends at its first
    // cancellation point: it goes first, so that what waits on it (a stream's next frame) does not.
    if (e.cancel && e.cancel->cancelled()) return i;
    top = std::min(top, int(e.tag.cls));
    auto since = e.tag.since == std::chrono::steady_clock::time_point{} ? e.queued : std::min(e.queued, e.tag.since);
    int aged = aging ? int((now - since) / kAgeStep) : 0;
    std::tuple key{std::max(0, int(e.tag.cls) - aged), served_at(tenant_served_, e.tag.tenant),
                   served_at(client_served_, std::make_pair(e.tag.tenant, e.tag.client)), e.queued};
    if (i == 0 || key < best_key) best = i, best_key = key;
  }
  if (int(jobs_[best].tag.cls) > top) {  // aged past the class waiting: those clients go next
    std::set<std::pair<std::string, uint64_t>> owed;
    for (auto& e : jobs_)
      if (int(e.tag.cls) == top) owed.insert({e.tag.tenant, e.tag.client});
    owed_turns_ = owed.size();
  } else if (owed_turns_ > 0) {
    --owed_turns_;
  }
  return best;
}

void RenderQueue::arrived(const JobTag& tag) {
  // A client not seen before takes its turn after those served before it came, not ahead of them
  // all: a script that opens a connection for each request would otherwise go first every time.
  client_served_.try_emplace({tag.tenant, tag.client}, serve_tick_);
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
    if (tenant_limit_ && waiting(tag) >= tenant_limit_) return Admit::tenant_full;
    if (admitted_ > 0 && bytes > memory_limit_ - std::min(admitted_, memory_limit_)) return Admit::memory;
    admitted_ += bytes;
    arrived(tag);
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
    arrived(tag);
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
    else if (!finished_cv_.wait_until(lock, deadline_, done)) {
      if (running_cancel_ || worker_cancel_ || !parked_.empty())
        std::fprintf(stderr, "showroomd: drain deadline passed; the running job is stopped at its next slice\n");
      if (running_cancel_) running_cancel_->cancel(Cancel::Reason::shutdown);
      if (worker_cancel_) worker_cancel_->cancel(Cancel::Reason::shutdown);
      for (auto& p : parked_) p.entry.cancel->cancel(Cancel::Reason::shutdown);
    }
  }
  if (thread_.joinable()) thread_.join();
  {
    std::lock_guard lock(mu_);
    worker_stopping_ = true;
  }
  worker_cv_.notify_all();
  if (worker_.joinable()) worker_.join();
  {
    std::lock_guard lock(mu_);
    encoders_stopping_ = true;
  }
  follow_cv_.notify_all();
  for (auto& t : encoders_)
    if (t.joinable()) t.join();
}

size_t RenderQueue::waiting(const JobTag& tag) const {
  auto same = [&](const Entry& e) { return e.tag.cls == tag.cls && e.tag.tenant == tag.tenant; };
  size_t n = size_t(std::count_if(jobs_.begin(), jobs_.end(), same));
  for (auto& p : parked_) n += same(p.entry);
  return n;
}

int RenderQueue::retry_after_s(const JobTag& tag) const {
  std::lock_guard lock(mu_);
  double s = double(waiting(tag)) * mean_slice_ms_[size_t(tag.cls)] / 1000.0;
  return int(std::clamp(std::ceil(s), 1.0, 3600.0));
}

nlohmann::json RenderQueue::snapshot() const {
  std::lock_guard lock(mu_);
  auto now = std::chrono::steady_clock::now();
  auto ms = [&](std::chrono::steady_clock::time_point t) { return std::round(std::chrono::duration<double, std::milli>(now - t).count() * 10) / 10; };
  // class -> tenant -> (depth, oldest)
  std::map<int, std::map<std::string, std::pair<size_t, std::chrono::steady_clock::time_point>>> by;
  for (auto& e : jobs_) {
    auto [it, fresh] = by[int(e.tag.cls)].try_emplace(e.tag.tenant, 0, e.queued);
    ++it->second.first;
    it->second.second = std::min(it->second.second, e.queued);
  }
  nlohmann::json classes = nlohmann::json::array();
  for (int c = 0; c < 3; ++c) {
    nlohmann::json tenants = nlohmann::json::array();
    size_t depth = 0;
    for (auto& [tenant, d] : by[c]) {
      tenants.push_back({{"tenant", tenant}, {"depth", d.first}, {"oldest_wait_ms", ms(d.second)}});
      depth += d.first;
    }
    classes.push_back({{"class", to_string(JobClass(c))}, {"depth", depth}, {"tenants", tenants},
                       {"mean_slice_ms", std::round(mean_slice_ms_[size_t(c)] * 10) / 10}});
  }
  nlohmann::json running = nullptr;
  if (running_cancel_)
    running = {{"class", to_string(running_tag_.cls)}, {"tenant", running_tag_.tenant}, {"for_ms", ms(running_since_)}};
  return {{"depth", jobs_.size()},
          {"capacity", capacity_},
          {"tenant_limit", tenant_limit_},
          {"classes", classes},
          {"running", running},
          {"on_cpu_worker", parked_.size() + parked_running_}};
}

size_t RenderQueue::beside() const {
  std::lock_guard lock(mu_);
  return parked_.size() + parked_running_;
}

size_t RenderQueue::depth() const {
  std::lock_guard lock(mu_);
  return jobs_.size();
}

}  // namespace showroom::server
