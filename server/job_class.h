#pragma once
// What the render queue schedules by: a job's class and whose it is. Classes in priority order:
// interactive (a stream frame after a change, an HTTP render of real-time rungs, a pick, what
// answers at once), refine (the next sample of a resting view), batch (CPU or GPU references, more
// than 16 samples, ladders, uploads). Within a class the queue takes turns between tenants, then
// between a tenant's clients (connections and stream sessions), so one client's 50 renders get one
// turn in N; a job that waits kAgeStep counts as one class higher, so batch work is never starved,
// but after such a turn every client waiting in the highest class has one first
// (RenderQueue::next_job): an interactive job waits for at most one slice of lower-class work.
#include <chrono>
#include <cstdint>
#include <string>

namespace showroom::server {

enum class JobClass : int { interactive = 0, refine = 1, batch = 2 };
inline const char* to_string(JobClass c) {
  switch (c) {
    case JobClass::interactive: return "interactive";
    case JobClass::refine: return "refine";
    case JobClass::batch: return "batch";
  }
  return "interactive";
}

struct JobTag {
  JobClass cls = JobClass::interactive;
  std::string tenant;   // Principal::tenant
  uint64_t client = 0;  // the connection or stream session (0: none in particular)
  // What its aging counts from: unset, when it was queued. A long job's later slices keep their
  // first's (RenderQueue::again), and a stream's refinement samples the first sample's, so that
  // work cut into many jobs ages as one.
  std::chrono::steady_clock::time_point since{};
};

// Waiting this long raises a job one class: a batch job waits at most two steps for the interactive
// class, then takes its turn there.
inline constexpr std::chrono::milliseconds kAgeStep{2000};

}  // namespace showroom::server
