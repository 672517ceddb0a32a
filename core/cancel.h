#pragma once
// Cancellation of long work: a job's client hangs up, its time limit passes (--max-request-s), or
// the daemon stops at its drain deadline. The work checks at the end of each slice (a sample of
// the frame, a ladder frame, a block of CPU rays): cancellation_point() throws when the job
// running on this thread was cancelled. One slice is the most a cancelled job runs on.
#include <atomic>
#include <chrono>
#include <memory>
#include <string>

#include "core/errors.h"

namespace showroom {

class Cancel {
 public:
  // superseded: a stream's queued refinement sample, made stale by a newer message.
  enum class Reason : int { none = 0, client_gone, time_limit, shutdown, superseded };
  using Clock = std::chrono::steady_clock;
  // `parent`: cancelling it cancels this (a stream session's jobs follow the session).
  explicit Cancel(Clock::time_point deadline = Clock::time_point::max(), std::shared_ptr<const Cancel> parent = nullptr)
      : deadline_(deadline), parent_(std::move(parent)) {}
  // The first reason sticks.
  void cancel(Reason r) {
    int none = 0;
    reason_.compare_exchange_strong(none, int(r));
  }
  // Why it is cancelled (none: it is not); a passed deadline reads as time_limit.
  Reason reason() const {
    if (auto r = Reason(reason_.load(std::memory_order_relaxed)); r != Reason::none) return r;
    if (parent_)
      if (auto r = parent_->reason(); r != Reason::none) return r;
    if (deadline_ != Clock::time_point::max() && Clock::now() >= deadline_) return Reason::time_limit;
    return Reason::none;
  }
  bool cancelled() const { return reason() != Reason::none; }
  // Throws the RenderError of its reason when cancelled.
  void check() const {
    switch (reason()) {
      case Reason::none: return;
      case Reason::client_gone: throw RenderError(ErrorKind::cancelled, "client-gone", "the client closed the connection");
      case Reason::time_limit:
        throw RenderError(ErrorKind::cancelled, "time-limit",
                          "the request ran past its time limit (--max-request-s) and was stopped; ask for less (a smaller "
                          "size, fewer samples or rays)");
      case Reason::shutdown: throw RenderError(ErrorKind::cancelled, "shutting-down", "the daemon is shutting down");
      case Reason::superseded: throw RenderError(ErrorKind::cancelled, "superseded", "a newer message replaced this work");
    }
  }

  // The job running on this thread: set for the length of a job by whoever runs it.
  class Scope {
   public:
    explicit Scope(const Cancel* c) : previous_(current_) { current_ = c; }
    ~Scope() { current_ = previous_; }
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;

   private:
    const Cancel* previous_;
  };
  static const Cancel* current() { return current_; }

 private:
  std::atomic<int> reason_{0};
  Clock::time_point deadline_;
  std::shared_ptr<const Cancel> parent_;
  static inline thread_local const Cancel* current_ = nullptr;
};

// The end of a slice of long work: throws when the job running on this thread was cancelled.
inline void cancellation_point() {
  if (const Cancel* c = Cancel::current()) c->check();
}

}  // namespace showroom
