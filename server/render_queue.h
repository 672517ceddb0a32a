#pragma once
#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <tuple>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "core/cancel.h"
#include "job_class.h"
#include "renderer.h"

namespace showroom::server {

// The GPU is driven by one thread that owns the Renderer. Sessions hand it jobs through a
// bounded queue; a full queue is refused (503) rather than buffered without limit. The queue is
// not FIFO: it takes the highest class first, tenants and clients in turn (job_class.h). What a job
// does after the GPU (encoding its image, answering) it hands on with then(), to encoder
// threads, so that the render thread starts the next frame meanwhile.
class RenderQueue {
 public:
  using Job = std::function<void(Renderer&)>;
  RenderQueue(const vk::ContextOptions& options, size_t capacity);
  ~RenderQueue();
  // Blocks until the renderer is up; rethrows its construction error.
  void wait_ready();
  enum class Admit { ok, full, memory, stopping, tenant_full };
  // Admits a job that will need about `bytes` of memory (its body, its frame): refused when
  // `capacity` jobs wait already, or when the admitted jobs' bytes (waiting and running) would
  // pass the memory limit. A job alone is admitted whatever its size (the per-request limit is
  // below the daemon's). The bytes are released when the job has run.
  // `cancel`: the job's cancellation (its client left, its time limit): the job runs with it as
  // Cancel::current(), so that its long work stops at the next slice (core/cancel.h).
  // `tag`: its class and whose it is, for the order jobs run in; tenant_full when its tenant has
  // the per-tenant limit (set_tenant_limit) of jobs of its class waiting already.
  Admit admit(Job job, uint64_t bytes, std::shared_ptr<Cancel> cancel = nullptr, JobTag tag = {});
  // admit() without a size; false when refused.
  bool try_push(Job job, std::shared_ptr<Cancel> cancel = nullptr, JobTag tag = {}) {
    return admit(std::move(job), 0, std::move(cancel), std::move(tag)) == Admit::ok;
  }
  // For streaming sessions, which keep at most one job queued each (their number is bounded by
  // --max-streams): never refused for depth. false only while stopping.
  bool push(Job job, std::shared_ptr<Cancel> cancel = nullptr, JobTag tag = {});
  // Memory held outside any job for as long as the reservation lives (a stream session's frames
  // and refinement sums), counted with the admitted bytes: nothing when it would pass the memory
  // limit. Given back when destroyed.
  class Reservation {
   public:
    Reservation() = default;
    Reservation(Reservation&& o) noexcept : q_(std::exchange(o.q_, nullptr)), bytes_(o.bytes_) {}
    Reservation& operator=(Reservation&& o) noexcept {
      release();
      q_ = std::exchange(o.q_, nullptr);
      bytes_ = o.bytes_;
      return *this;
    }
    ~Reservation() { release(); }
    uint64_t bytes() const { return q_ ? bytes_ : 0; }
    void release();

   private:
    friend class RenderQueue;
    Reservation(RenderQueue* q, uint64_t bytes) : q_(q), bytes_(bytes) {}
    RenderQueue* q_ = nullptr;
    uint64_t bytes_ = 0;
  };
  std::optional<Reservation> reserve(uint64_t bytes);
  // Makes `r` hold `bytes` (r may hold none yet): a decrease always, an increase when the
  // difference fits the memory limit. false, and `r` unchanged, when it does not.
  bool resize(Reservation& r, uint64_t bytes);
  // From a job, on the render thread: `work` runs on an encoder thread while the render thread
  // takes the next job. At most kFollowUpsInFlight wait or run at once; past that the render
  // thread waits for one to end, so the frames in flight (one rendering, that many encoding)
  // and their memory stay bounded. The job's admitted bytes are released when its follow-up
  // has run (one then() per job). Called from any other thread, `work` runs there and then.
  static constexpr size_t kEncoders = 2, kFollowUpsInFlight = 2;
  // From a job, on the render thread: the job is not done; when it returns, the same job (its
  // captures as it left them) is queued again as a new job of its class, its bytes still
  // admitted and its cancellation still in force. A long job so becomes a sequence of slices with
  // other jobs between them (a ladder: one render a slice). `beside`, when given, runs first on
  // the CPU worker, a thread beside the render thread at a lower OS priority (CPU references
  // trace there), under the job's cancellation; the job is queued again when it has run. Not
  // refused for depth: the job was admitted.
  void again(std::function<void()> beside = nullptr);
  // From a job, on the render thread: whether it called again().
  bool continues() const { return running_again_; }
  // Nice value of the CPU worker's threads (and the threads its work starts): the render thread
  // and lavapipe's own threads go first when both want the cores.
  static constexpr int kWorkerNice = 10;
  // Nice value of the render thread (and the threads a CPU driver starts from it).
  static constexpr int kRenderNice = 4;
  // How long the queue stays empty before the renderer gives back what big frames held (Renderer::idle).
  static constexpr std::chrono::milliseconds kIdleAfter{1000};
  void then(std::function<void()> work);
  // Runs the queued jobs and their follow-ups, then stops; at `deadline` the running job is
  // cancelled (it ends at its next slice) and the jobs still queued are dropped unrun.
  void stop(std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max());
  // Runs on the render thread after the last job, before the renderer is destroyed: where
  // GPU objects that jobs kept (cached scenes) must be released.
  std::function<void()> on_shutdown;
  // Runs on the render thread after each job or slice of one (the metrics' view of what only that
  // thread may read): its class and how long the render thread spent on it, ms.
  std::function<void(JobClass, double ms)> after_job;
  // At most `k` jobs of one class waiting per tenant (0: no limit but the capacity); a stream's
  // frames (push) are not counted against it, being one per session.
  void set_tenant_limit(size_t k) { tenant_limit_ = k; }
  size_t tenant_limit() const { return tenant_limit_; }
  // When a refused `tag` might be admitted: its tenant's waiting jobs of its class times the
  // class's mean slice on the render thread lately, whole seconds, at least 1.
  int retry_after_s(const JobTag& tag) const;
  // What waits (GET /v1/queue): per class and tenant, the jobs waiting and the oldest one's wait;
  // the running job; the jobs on the CPU worker.
  nlohmann::json snapshot() const;
  size_t depth() const;
  // Jobs parked on the CPU worker (again() with work beside), not counted in depth().
  size_t beside() const;
  // From a job, on the render thread: how long it waited in the queue before it ran, ms.
  double waited_ms() const { return running_waited_ms_; }
  size_t capacity() const { return capacity_; }
  void set_memory_limit(uint64_t bytes) { memory_limit_ = bytes; }
  uint64_t memory_limit() const { return memory_limit_; }
  uint64_t admitted_bytes() const;
  // Filled once the renderer is up.
  std::string device_name, device_type, driver_name, driver_info;
  uint32_t api_version = 0, driver_version = 0, vendor_id = 0, device_id = 0;
  nlohmann::json effects;  // the renderer's effect registry (GET /v1/effects)
  uint64_t validation_messages() const { return validation_messages_.load(); }
  uint64_t nonfinite_values() const { return nonfinite_values_.load(); }

 private:
  void run(vk::ContextOptions options);
  size_t capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  struct Entry {
    Job job;
    uint64_t bytes;
    std::shared_ptr<Cancel> cancel;
    std::chrono::steady_clock::time_point queued = std::chrono::steady_clock::now();
    JobTag tag;
    bool last_run = false;  // past the drain deadline: it runs once more, cancelled, to answer
  };
  // Which job runs next (mu_ held, jobs_ not empty): the lowest class after aging, then the tenant
  // and then the client served least recently, then the oldest.
  size_t next_job(std::chrono::steady_clock::time_point now);
  void served(const JobTag& tag);
  void arrived(const JobTag& tag);  // mu_ held
  size_t owed_turns_ = 0;  // turns by class alone before the next aged one (mu_)
  uint64_t serve_tick_ = 0;
  std::map<std::string, uint64_t> tenant_served_;
  std::map<std::pair<std::string, uint64_t>, uint64_t> client_served_;
  std::deque<Entry> jobs_;
  size_t tenant_limit_ = 0;
  size_t waiting(const JobTag& tag) const;  // mu_ held: jobs of tag's tenant and class waiting or parked
  std::array<double, 3> mean_slice_ms_{};  // by class: a running mean of slices (mu_)
  JobTag running_tag_;                     // the running job's (mu_)
  std::chrono::steady_clock::time_point running_since_;
  // Jobs whose work runs on the CPU worker, then queued again (guarded by mu_).
  struct Parked {
    Entry entry;
    std::function<void()> work;
  };
  std::deque<Parked> parked_;
  size_t parked_running_ = 0;  // taken by the worker, not yet queued again
  std::shared_ptr<Cancel> worker_cancel_;  // the cancellation of the work the worker runs
  std::condition_variable worker_cv_;
  bool worker_stopping_ = false;
  void worker_loop();
  std::thread worker_;
  // again() from the running job (render thread only).
  bool running_again_ = false;
  std::function<void()> running_beside_;
  uint64_t admitted_ = 0;  // bytes of the jobs waiting and running
  uint64_t memory_limit_ = UINT64_MAX;
  bool stopping_ = false;
  std::chrono::steady_clock::time_point deadline_ = std::chrono::steady_clock::time_point::max();
  bool ready_ = false;
  bool finished_ = false;                 // the render thread has left its loop
  std::shared_ptr<Cancel> running_cancel_;  // the running job's (guarded by mu_)
  std::condition_variable finished_cv_;
  std::exception_ptr init_error_;
  std::condition_variable ready_cv_;
  std::atomic<uint64_t> validation_messages_{0};
  std::atomic<uint64_t> nonfinite_values_{0};
  // The running job's admitted bytes, and whether a follow-up took them (render thread only).
  std::atomic<std::thread::id> render_thread_{};
  uint64_t running_bytes_ = 0;
  double running_waited_ms_ = 0.0;
  bool running_handed_ = false;
  // Follow-ups: waiting or running, guarded by mu_.
  struct FollowUp {
    std::function<void()> work;
    uint64_t bytes;
  };
  std::deque<FollowUp> follow_ups_;
  size_t follow_ups_in_flight_ = 0;
  bool encoders_stopping_ = false;
  std::condition_variable follow_cv_, slot_cv_;
  void encode_loop();
  std::vector<std::thread> encoders_;
  std::thread thread_;
};

}  // namespace showroom::server
