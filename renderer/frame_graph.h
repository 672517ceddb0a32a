#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>
#include <nlohmann/json.hpp>
#include <vulkan/vulkan.h>

#include "vk/resources.h"

namespace showroom {

// A frame graph after Filament's FrameGraph and Granite's render graph. Passes declare the
// images they read and write; the requested outputs are the roots; a pass whose writes no root
// needs is culled; images are created by the graph and barriers come from the declarations.
//
// How a pass states what it needs: inside its setup callback it calls read() for every image
// it samples and write() for every attachment it renders to. A pass that needs something only
// for some scenes is simply not added for the others (see Renderer::build_graph).
using ResourceId = uint32_t;

enum class Use {
  color_attachment,       // write: rendered to
  depth_attachment,       // write: depth test and write
  depth_read_attachment,  // read: depth test without write
  sampled,                // read: sampled in a fragment shader
};

struct ImageResource {
  std::string name;
  VkFormat format;
};

struct Attachment {
  ResourceId id;
  Use use;
  bool clear = false;
  VkClearValue clear_value{};
};

class PassBuilder;

// What a pass's execute callback can ask of the graph.
class PassResources {
 public:
  virtual ~PassResources() = default;
  virtual VkImageView view(ResourceId id) const = 0;
};

using ExecuteFn = std::function<void(VkCommandBuffer, const PassResources&)>;

struct PassNode {
  std::string name;
  std::vector<std::pair<ResourceId, Use>> reads;
  std::vector<Attachment> writes;
  ExecuteFn execute;
  bool culled = false;
  std::string why;  // why it runs or why it was culled
};

class PassBuilder {
 public:
  explicit PassBuilder(PassNode& n) : node_(n) {}
  void read(ResourceId id, Use use = Use::sampled) { node_.reads.push_back({id, use}); }
  void write_color(ResourceId id, bool clear, VkClearColorValue value = {}) {
    Attachment a{id, Use::color_attachment, clear, {}};
    a.clear_value.color = value;
    node_.writes.push_back(a);
  }
  void write_depth(ResourceId id, bool clear, float value) {
    Attachment a{id, Use::depth_attachment, clear, {}};
    a.clear_value.depthStencil = {value, 0};
    node_.writes.push_back(a);
  }

 private:
  PassNode& node_;
};

// Transient memory aliasing: images whose lifetimes (first to last executed pass that touches
// them) do not overlap may share memory. A block is placed at the lowest aligned offset that
// does not overlap, in time and in memory, a block placed before it; blocks go largest first.
struct MemoryBlock {
  VkDeviceSize size = 0, alignment = 1;
  uint32_t first = 0, last = 0;  // executed-pass indices, inclusive
};
std::vector<VkDeviceSize> place_aliased(const std::vector<MemoryBlock>& blocks, VkDeviceSize& heap_size);

struct TransientImage {
  ResourceId id;
  vk::ImageDesc desc;
  MemoryBlock block;
  VkDeviceSize offset = 0;
  bool aliases = false;  // shares memory with an image used earlier in the frame
};

// Where every live image of a frame goes: one heap, offsets in it.
struct MemoryPlan {
  std::vector<TransientImage> images;
  VkDeviceSize heap_bytes = 0;       // what the frame allocates
  VkDeviceSize unaliased_bytes = 0;  // what it would allocate without aliasing
  uint32_t type_bits = ~0u;
  std::string key() const;  // equal keys: the same images at the same offsets
};

// Where the graph gets its images: a pool that keeps the heaps of recent plans across frames.
class ImageAllocator {
 public:
  virtual ~ImageAllocator() = default;
  // One image per plan entry, in plan order, valid until the next acquire.
  virtual std::vector<const vk::Image*> acquire(const MemoryPlan& plan) = 0;
};

struct PassTiming {
  std::string name;
  double gpu_ms = 0.0;
};

class FrameGraph {
 public:
  FrameGraph(uint32_t width, uint32_t height) : width_(width), height_(height) {}

  ResourceId create_image(std::string name, VkFormat format);
  void add_pass(std::string name, const std::function<void(PassBuilder&)>& setup, ExecuteFn execute);
  // Restricts every pass's rendering (and clears) to this rectangle; the viewport stays the
  // whole image. Picking uses a 1x1 area: same projection, one pixel of work.
  void set_render_area(VkRect2D area) { area_ = area; }
  // A root: something the request asked for. It ends in TRANSFER_SRC layout for readback.
  void add_output(ResourceId id);

  // Culls passes no output needs (backwards liveness over the declaration order) and finds
  // each live image's lifetime.
  void compile();
  // Sizes and places the live images in one aliased heap.
  MemoryPlan plan_memory(const vk::Context& ctx) const;
  // Inspection (a debug check): every live float image gets TRANSFER_SRC usage, and right after
  // the last pass that touches it (before an aliasing image may take its memory) it is moved to
  // TRANSFER_SRC_OPTIMAL and `inspect` is called to record a copy of it.
  using InspectFn = std::function<void(VkCommandBuffer, ResourceId, const vk::Image&)>;
  void set_inspection(InspectFn inspect) { inspect_ = std::move(inspect); }
  bool inspected(ResourceId id) const;  // a live float image, when inspection is on
  // Takes the live images from `images` as `plan` places them, records every pass with its barriers, and per-pass timestamps
  // into `queries` (two per pass, from `first_query`) when given.
  void execute(const MemoryPlan& plan, VkCommandBuffer cmd, ImageAllocator& images, VkQueryPool queries,
               uint32_t first_query);

  const std::vector<PassNode>& passes() const { return passes_; }
  const std::vector<ImageResource>& resources() const { return resources_; }
  const std::vector<ResourceId>& outputs() const { return outputs_; }
  bool resource_live(ResourceId id) const { return live_[id]; }
  const vk::Image* image(ResourceId id) const { return images_[id]; }
  std::vector<std::string> executed_pass_names() const;
  uint32_t executed_pass_count() const;
  uint64_t transient_bytes() const { return transient_bytes_; }
  uint64_t unaliased_bytes() const { return unaliased_bytes_; }
  // The graph as JSON: passes (runs or culled, and why; reads, writes), images (format,
  // lifetime, and with a plan, offset and size), outputs.
  nlohmann::json describe(const MemoryPlan* plan) const;
  uint32_t width() const { return width_; }
  uint32_t height() const { return height_; }

 private:
  VkImageUsageFlags usage_of(ResourceId id) const;
  bool is_output(ResourceId id) const;
  uint32_t width_, height_;
  VkRect2D area_{{0, 0}, {width_, height_}};
 public:
  const VkRect2D& render_area() const { return area_; }

 private:
  std::vector<ImageResource> resources_;
  std::vector<PassNode> passes_;
  std::vector<ResourceId> outputs_;
  std::vector<bool> live_;
  std::vector<MemoryBlock> lifetime_;  // per resource; valid where live_
  std::vector<const vk::Image*> images_;
  uint64_t transient_bytes_ = 0, unaliased_bytes_ = 0;
  bool compiled_ = false;
  InspectFn inspect_;
};

}  // namespace showroom
