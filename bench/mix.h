#pragma once
// Issue 35's mixed load (showroom-soak --mix), on the default scene at the stream's defaults:
// - 2 stream sessions orbiting: a camera message every 100 ms, or as soon as the last one's frame
//   came when that is later (closed loop: every message is answered by its own frame);
// - picks every 250 ms on the first of them;
// - 2 sessions resting and refining (64 samples, then a one-degree turn starts them over);
// - 1 client looping GET /v1/ladder?effect=ao at 256x256;
// - 1 client looping GET /v1/render?quality=balanced at 512x512, whose unloaded latency is measured
//   first (20 renders alone).
// Latency is message or request to answer, at the client.
#include <string>
#include <vector>

namespace showroom::soak {

struct Latencies {
  std::vector<double> ms;
  double p(double q) const;  // the q-quantile (0.5, 0.99), 0 when empty
  double max() const;
};

struct MixResult {
  std::string daemon;  // the binary ("this build" when empty)
  double seconds = 0;
  Latencies orbit, orbit_render, orbit_queue, pick, refine, http, http_alone, ladder;
  int refine_samples = 0;  // the most samples a resting view reached
  unsigned long long lost = 0;  // answers that never came or were errors
  double rss_start_mb = 0, rss_end_mb = 0;
};

// interactive_ms > 0: the orbiting sessions ask for dynamic resolution (the stream option).
MixResult run_mix(const std::string& daemon, double minutes, double interactive_ms = 0);
void print_mix(const std::vector<MixResult>& results);

}  // namespace showroom::soak
