#pragma once
// Where the frame graph's resources come from, across frames: the aliased heaps of the last
// few memory plans (a warm request allocates nothing), the transient buffers of those plans, and
// the history images, two per name, swapped at the end of each frame.
#include <list>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "frame_graph.h"
#include "vk/resources.h"

namespace showroom {

class GraphPool : public ImageAllocator {
 public:
  explicit GraphPool(const vk::Context& ctx) : ctx_(ctx) {}
  std::vector<const vk::Image*> acquire(const MemoryPlan& plan) override;
  std::vector<VkBuffer> acquire_buffers(const MemoryPlan& plan) override;
  HistoryImages acquire_history(const std::string& name, const vk::ImageDesc& desc) override;
  void end_history(const std::string& name, VkImageLayout layout) override;
  // Forgets a history (its images and what they held).
  void drop_history(const std::string& name) { history_.erase(name); }
  // Forgets every history whose name ends with `suffix` (a refinement's: Renderer::end_refinement).
  void drop_histories_ending(const std::string& suffix) {
    std::erase_if(history_, [&](auto& h) { return h.first.ends_with(suffix); });
  }
  size_t heap_count() const { return heaps_.size(); }
  // Keeps the most recently used heaps (with their buffers) while they total at most
  // `keep_bytes`; the rest are freed. A huge frame's heap is not held for ever.
  void trim(uint64_t keep_bytes);
  uint64_t heap_bytes() const;

 private:
  struct Heap {
    std::string key;
    std::unique_ptr<vk::Memory> memory;
    std::vector<vk::Image> images;  // destroyed before the memory they live in
    std::vector<vk::Buffer> buffers;
  };
  struct History {
    vk::ImageDesc desc;
    vk::Image images[2];
    int current = 0;  // which of the two this frame writes
    VkImageLayout previous_layout = VK_IMAGE_LAYOUT_UNDEFINED;
    VkImageLayout current_layout = VK_IMAGE_LAYOUT_UNDEFINED;
  };
  Heap& heap_for(const MemoryPlan& plan);
  static constexpr size_t kKeep = 6;
  const vk::Context& ctx_;
  std::vector<Heap> heaps_;  // front: most recently used
  std::map<std::string, History> history_;
};

}  // namespace showroom
