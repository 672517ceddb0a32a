#include "graph_pool.h"

#include <algorithm>

namespace showroom {

GraphPool::Heap& GraphPool::heap_for(const MemoryPlan& plan) {
  std::string key = plan.key();
  auto it = std::find_if(heaps_.begin(), heaps_.end(), [&](const Heap& h) { return h.key == key; });
  if (it == heaps_.end()) {
    if (heaps_.size() >= kKeep) heaps_.pop_back();  // least recently used
    Heap h;
    h.key = key;
    h.memory = std::make_unique<vk::Memory>(ctx_, std::max<VkDeviceSize>(plan.heap_bytes, 1), plan.type_bits);
    for (auto& t : plan.images) h.images.emplace_back(ctx_, t.desc, h.memory->handle(), t.offset);
    for (auto& b : plan.buffers) h.buffers.emplace_back(ctx_, b.size, b.usage, false);
    heaps_.insert(heaps_.begin(), std::move(h));
  } else if (it != heaps_.begin()) {
    std::rotate(heaps_.begin(), it, it + 1);
  }
  return heaps_.front();
}

namespace {
uint64_t bytes_of(const std::unique_ptr<vk::Memory>& memory, const std::vector<vk::Buffer>& buffers) {
  uint64_t n = memory ? memory->size() : 0;
  for (auto& b : buffers) n += b.size();
  return n;
}
}  // namespace

uint64_t GraphPool::heap_bytes() const {
  uint64_t n = 0;
  for (auto& h : heaps_) n += bytes_of(h.memory, h.buffers);
  return n;
}

void GraphPool::trim(uint64_t keep_bytes) {
  uint64_t kept = 0;
  auto first_dropped = std::find_if(heaps_.begin(), heaps_.end(), [&](const Heap& h) {
    kept += bytes_of(h.memory, h.buffers);
    return kept > keep_bytes;
  });
  heaps_.erase(first_dropped, heaps_.end());
}

std::vector<const vk::Image*> GraphPool::acquire(const MemoryPlan& plan) {
  std::vector<const vk::Image*> out;
  for (auto& img : heap_for(plan).images) out.push_back(&img);
  return out;
}

std::vector<VkBuffer> GraphPool::acquire_buffers(const MemoryPlan& plan) {
  std::vector<VkBuffer> out;
  for (auto& b : heap_for(plan).buffers) out.push_back(b.handle());
  return out;
}

HistoryImages GraphPool::acquire_history(const std::string& name, const vk::ImageDesc& desc) {
  auto it = history_.find(name);
  if (it == history_.end() || !(it->second.desc == desc)) {  // new, or another size: starts over
    History h;
    h.desc = desc;
    h.images[0] = vk::Image(ctx_, desc);
    h.images[1] = vk::Image(ctx_, desc);
    it = history_.insert_or_assign(name, std::move(h)).first;
  }
  History& h = it->second;
  return {&h.images[h.current], &h.images[1 - h.current], h.previous_layout};
}

void GraphPool::end_history(const std::string& name, VkImageLayout layout) {
  auto it = history_.find(name);
  if (it == history_.end()) return;
  History& h = it->second;
  h.previous_layout = layout;  // what this frame wrote is the next frame's previous image
  h.current = 1 - h.current;
}

}  // namespace showroom
