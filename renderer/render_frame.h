#pragma once
// The renderer's per-frame state, shared by the render path (renderer.cpp) and the picker.
#include <map>
#include <memory>

#include "renderer.h"

namespace showroom {

// The frame's constants, lights and draw lists, set before its graph is built.
struct Renderer::Frame {
  passes::FrameSetup setup;
  std::unique_ptr<FrameGraph> graph;
  std::vector<ResourceId> sources;  // per requested output
  ResourceId depth;             // the depth buffer, when it is a root
  View view;
  MemoryPlan plan;
  double compile_ms = 0.0;  // declare, cull, lifetimes and memory plan
  std::map<ResourceId, VkDeviceSize> inspect_offset;  // where each inspected image is copied
  std::vector<effects::EffectRun> effects;             // what each effect of the registry did
  size_t scene_lights = 0;                             // the lights before culling (f.lights: after)
};

}  // namespace showroom
