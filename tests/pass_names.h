#pragma once
// Pass names the render-path tests expect in order, built from parts: the probes effect's first
// capture of a scene state at its `scene` rung (renderer/effects/probes.cpp) is 15 passes.
#include <initializer_list>
#include <string>
#include <vector>

namespace showroom::test {

using PassNames = std::vector<std::string>;

// The first frame of a scene state at `balanced` or `high` captures the scene's own probe: its
// sky, six faces, the mips of a 128-texel face and the prefilter. Later frames of it capture none.
inline PassNames probe_capture_passes() {
  PassNames n{"probes.sky0"};
  for (const char* face : {"+x", "-x", "+y", "-y", "+z", "-z"}) n.push_back(std::string("probes.capture0.") + face);
  for (int mip = 1; mip <= 7; ++mip) n.push_back("probes.mips0." + std::to_string(mip));
  n.push_back("probes.prefilter0");
  return n;
}

// The first frame of a scene under the studio's three lights at a map rung: each light's map
// (kept for the frames after), then one lookup for all three.
inline PassNames studio_shadow_passes() { return {"shadows.map", "shadows.map.1", "shadows.map.2", "shadows.lookup"}; }

inline PassNames cat(std::initializer_list<PassNames> parts) {
  PassNames out;
  for (const PassNames& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

}  // namespace showroom::test
