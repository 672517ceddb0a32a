#pragma once
// What one request may allocate (--max-request-mb): each stage charges its big allocations
// before making them, so a request that would exceed the budget is refused before the work,
// with a detail that names the part. Charges only add up (a conservative estimate of the peak).
#include <cstdint>
#include <cstdio>
#include <string>

#include "core/errors.h"

namespace showroom {

class MemoryBudget {
 public:
  explicit MemoryBudget(uint64_t limit_bytes) : limit_(limit_bytes) {}
  // Throws a 413 when `bytes` more would pass the limit; `what` names the part ("images[2]: 8192x8192 RGBA").
  void charge(uint64_t bytes, const std::string& what) {
    if (bytes > limit_ - std::min(used_, limit_))
      throw RenderError(ErrorKind::too_large, "request-too-large",
                        what + " needs " + mib(bytes) + ", which with the " + mib(used_) +
                            " already needed passes the per-request memory limit of " + mib(limit_) + " (--max-request-mb)");
    used_ += bytes;
  }
  uint64_t used() const { return used_; }
  uint64_t limit() const { return limit_; }
  static std::string mib(uint64_t bytes) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f MiB", double(bytes) / (1 << 20));
    return b;
  }

 private:
  uint64_t limit_;
  uint64_t used_ = 0;
};

// Saturating arithmetic for sizes computed from untrusted counts.
inline uint64_t mul_sat(uint64_t a, uint64_t b) { return (b && a > UINT64_MAX / b) ? UINT64_MAX : a * b; }

}  // namespace showroom
