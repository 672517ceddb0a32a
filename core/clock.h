#pragma once
// Milliseconds since a steady-clock instant: what every stage time and slice time is measured in.
#include <chrono>

namespace showroom {

using Clock = std::chrono::steady_clock;
inline double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

}  // namespace showroom
