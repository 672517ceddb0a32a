#pragma once
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>
#include <nlohmann/json.hpp>
#include <vulkan/vulkan.h>

#include "vk/resources.h"

namespace showroom {

// A frame graph after Filament's FrameGraph and Granite's render graph. Passes declare the
// resources they read and write (images with their mips and layers, buffers); the requested
// outputs are the roots; a pass whose writes no root needs is culled; transient resources are
// created by the graph (aliased where their lifetimes allow) and barriers come from the
// declarations, per subresource, with the stages of the reading pass's kind.
//
// How a pass states what it needs: inside its setup callback it calls read() for every resource
// it samples or loads and write_*() for every one it renders to, stores to or copies into. A
// pass that needs something only for some scenes is simply not added for the others.
//
// A resource is named by a ResourceId (Filament's FrameGraphId): an index the graph hands out, or
// none. It is not an integer: a default-made id is none, and no number becomes one by accident
// (G-buffer depth was resource 0, and 0 served as "none" in places).
class ResourceId {
 public:
  constexpr ResourceId() = default;
  constexpr explicit ResourceId(uint32_t index) : index_(index) {}
  constexpr bool valid() const { return index_ != kNone; }
  constexpr uint32_t index() const { return index_; }  // the graph's own tables
  friend constexpr auto operator<=>(ResourceId, ResourceId) = default;

 private:
  static constexpr uint32_t kNone = UINT32_MAX;
  uint32_t index_ = kNone;
};
inline constexpr ResourceId kNoResource{};

// A buffer of the graph: the kind PassResources::buffer takes, so that binding an image as a
// buffer does not compile (images are ResourceId, the graph's common kind). Only the graph makes
// one: create_buffer, import_buffer, or as_buffer, which checks a blackboard entry's kind.
class BufferId : public ResourceId {
 public:
  constexpr BufferId() = default;

 private:
  friend class FrameGraph;
  constexpr explicit BufferId(ResourceId id) : ResourceId(id) {}
};

enum class Use {
  color_attachment,       // write: rendered to (read: loaded, for blending over)
  depth_attachment,       // write: depth test and write (read: loaded, for drawing over)
  depth_read_attachment,  // read: depth test without write
  depth_test_sampled,     // read: depth test without write, and sampled by the same pass's shader
  sampled,                // read: sampled in a shader
  storage_read,           // read: an image load or a storage buffer read in a shader
  storage_write,          // write: an image store or a storage buffer write in a shader
  transfer_src,           // read: the source of a copy or blit
  transfer_dst,           // write: the destination of a copy, blit or clear
  uniform_read,           // read: a buffer read as uniforms
};

// graphics: dynamic rendering over its attachments; compute: dispatches; transfer: copies.
enum class PassKind { graphics, compute, transfer };

// How big an image is: relative to the frame (`scale` of its width and height, at least 1), or
// absolute (a shadow map, a cube face).
enum class SizeClass { frame, absolute };

// transient: made and placed by the graph for this frame; imported: owned by someone else (an
// environment map), with the layout it comes in and must be left in; history: kept by the
// allocator from frame to frame, the previous frame's image readable through history_of().
enum class Lifetime { transient, imported, history };

struct ImageInfo {
  VkFormat format = VK_FORMAT_UNDEFINED;
  SizeClass size = SizeClass::frame;
  float scale = 1.0f;
  uint32_t width = 0, height = 0;  // absolute
  uint32_t mips = 1;               // 0: the full chain
  uint32_t layers = 1;
  bool cube = false;
};

// A resource of the graph (named for its most common kind). Buffers have `buffer` set.
struct ImageResource {
  std::string name;
  VkFormat format = VK_FORMAT_UNDEFINED;
  ImageInfo info;
  bool buffer = false;
  VkDeviceSize size = 0;  // buffers
  Lifetime lifetime = Lifetime::transient;
  const vk::Image* imported_image = nullptr;
  VkImageLayout imported_layout = VK_IMAGE_LAYOUT_UNDEFINED;  // comes in and is left in
  VkBuffer imported_buffer = VK_NULL_HANDLE;
  ResourceId previous = kNoResource;  // history: the resource holding the previous frame's image
  bool is_previous = false;           // this is another resource's previous frame (read only)
};

// An access of a pass: a resource, how, and which mips and layers (images).
struct Access {
  ResourceId id;
  Use use;
  vk::Subresource sub;
  bool clear = false;
  VkClearValue clear_value{};
};

class PassBuilder;

// What a pass's execute callback can ask of the graph.
class PassResources {
 public:
  virtual ~PassResources() = default;
  virtual VkImageView view(ResourceId id) const = 0;  // every mip and layer
  virtual VkImageView view(ResourceId id, const vk::Subresource& sub, VkImageViewType type) const = 0;
  virtual const vk::Image& image(ResourceId id) const = 0;
  virtual VkBuffer buffer(BufferId id) const = 0;
  // History: false on the first frame, when the previous image holds nothing yet.
  virtual bool history_valid(ResourceId previous) const = 0;
  VkImageView view(ResourceId id, const vk::Subresource& sub) const { return view(id, sub, VK_IMAGE_VIEW_TYPE_MAX_ENUM); }
};

using ExecuteFn = std::function<void(VkCommandBuffer, const PassResources&)>;

struct PassNode {
  std::string name;
  PassKind kind = PassKind::graphics;
  std::vector<Access> reads;
  std::vector<Access> writes;
  std::optional<VkRect2D> area;  // graphics: where to render; default the attachments' extent
  ExecuteFn execute;
  bool culled = false;
  std::string why;  // why it runs or why it was culled
};

class PassBuilder {
 public:
  explicit PassBuilder(PassNode& n) : node_(n) {}
  void read(ResourceId id, Use use = Use::sampled, vk::Subresource sub = {}) { node_.reads.push_back({id, use, sub}); }
  void write_color(ResourceId id, bool clear, VkClearColorValue value = {}, vk::Subresource sub = {0, 1, 0, 1}) {
    Access a{id, Use::color_attachment, sub, clear, {}};
    a.clear_value.color = value;
    node_.writes.push_back(a);
  }
  void write_depth(ResourceId id, bool clear, float value, vk::Subresource sub = {0, 1, 0, 1}) {
    Access a{id, Use::depth_attachment, sub, clear, {}};
    a.clear_value.depthStencil = {value, 0};
    node_.writes.push_back(a);
  }
  // A shader store (image or buffer) or a copy's destination. `discard`: the pass writes all of
  // it, so what was there before need not be kept (and nothing before is needed).
  void write(ResourceId id, Use use, vk::Subresource sub = {}, bool discard = true) {
    node_.writes.push_back({id, use, sub, discard, {}});
  }
  // Graphics passes: render only this rectangle (the viewport stays the attachment's extent).
  void render_area(VkRect2D area) { node_.area = area; }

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

// Where every live transient image of a frame goes (one heap, offsets in it), and what else the
// allocator must provide: transient buffers, history images.
struct MemoryPlan {
  std::vector<TransientImage> images;
  VkDeviceSize heap_bytes = 0;       // what the frame allocates
  VkDeviceSize unaliased_bytes = 0;  // what it would allocate without aliasing
  uint32_t type_bits = ~0u;
  struct Buffer {
    ResourceId id;
    VkDeviceSize size;
    VkBufferUsageFlags usage;
  };
  std::vector<Buffer> buffers;
  struct History {
    ResourceId current, previous;
    std::string name;
    vk::ImageDesc desc;
  };
  std::vector<History> history;
  std::string key() const;  // equal keys: the same images at the same offsets
};

// A history image as the allocator keeps it between frames.
struct HistoryImages {
  const vk::Image* current = nullptr;
  const vk::Image* previous = nullptr;
  VkImageLayout previous_layout = VK_IMAGE_LAYOUT_UNDEFINED;  // UNDEFINED: no previous frame yet
};

// Where the graph gets its resources: a pool that keeps the heaps of recent plans, and the
// history images, across frames.
class ImageAllocator {
 public:
  virtual ~ImageAllocator() = default;
  // One image per plan entry, in plan order, valid until the next acquire.
  virtual std::vector<const vk::Image*> acquire(const MemoryPlan& plan) = 0;
  // One buffer per plan buffer, in order.
  virtual std::vector<VkBuffer> acquire_buffers(const MemoryPlan&) { return {}; }
  // This frame's and the previous frame's image of a history resource.
  virtual HistoryImages acquire_history(const std::string&, const vk::ImageDesc&) { return {}; }
  // After the frame was recorded: the layout each history image was left in; the current image
  // becomes the next frame's previous one.
  virtual void end_history(const std::string&, VkImageLayout) {}
};

struct PassTiming {
  std::string name;
  double gpu_ms = 0.0;  // cpu: the stage's wall time instead
  bool cpu = false;     // a CPU stage of the frame (a reference's rays, "ao.reference.rays"), not a GPU pass
};

class FrameGraph {
 public:
  FrameGraph(uint32_t width, uint32_t height) : width_(width), height_(height) {}

  // A frame-sized 2D image with one mip and one layer.
  ResourceId create_image(std::string name, VkFormat format);
  ResourceId create_image(std::string name, const ImageInfo& info);
  BufferId create_buffer(std::string name, VkDeviceSize size);
  // Someone else's image (an environment map): read (or written) in `layout`, and left in it.
  ResourceId import_image(std::string name, const vk::Image& image, VkImageLayout layout);
  BufferId import_buffer(std::string name, VkBuffer buffer, VkDeviceSize size);
  // `id` as the buffer it is (a blackboard entry); std::logic_error when it is an image.
  BufferId as_buffer(ResourceId id) const;
  // An image kept from frame to frame: write it this frame; read history_of(it) for the previous
  // frame's (valid from the second frame on: PassResources::history_valid).
  ResourceId create_history(std::string name, const ImageInfo& info);
  ResourceId history_of(ResourceId current) const { return resources_.at(current.index()).previous; }

  void add_pass(std::string name, const std::function<void(PassBuilder&)>& setup, ExecuteFn execute,
                PassKind kind = PassKind::graphics);
  // Restricts the rendering (and clears) of every frame-sized pass without an area of its own to
  // this rectangle; the viewport stays the whole image. Picking uses a 1x1 area.
  void set_render_area(VkRect2D area) { area_ = area; }
  const VkRect2D& render_area() const { return area_; }
  // A root: something the request asked for. It ends in TRANSFER_SRC layout for readback.
  void add_output(ResourceId id);

  // Culls passes no output needs (backwards liveness over the declaration order) and finds
  // each live resource's lifetime. A written history image is a root: the next frame needs it.
  void compile();
  // Sizes and places the live transient images in one aliased heap.
  MemoryPlan plan_memory(const vk::Context& ctx) const;

  // Inspection (a debug check): every live float image gets TRANSFER_SRC usage, and right after
  // the last pass that touches it (before an aliasing image may take its memory) it is moved to
  // TRANSFER_SRC_OPTIMAL and `inspect` is called to record a copy of it.
  using InspectFn = std::function<void(VkCommandBuffer, ResourceId, const vk::Image&)>;
  void set_inspection(InspectFn inspect) { inspect_ = std::move(inspect); }
  bool inspected(ResourceId id) const;  // a live float image, when inspection is on

  // Takes the live resources from `allocator` as `plan` places them, records every pass with its
  // barriers, and per-pass timestamps into `queries` (two per pass, from `first_query`) when given.
  void execute(const MemoryPlan& plan, VkCommandBuffer cmd, ImageAllocator& allocator, VkQueryPool queries,
               uint32_t first_query);

  const std::vector<PassNode>& passes() const { return passes_; }
  const std::vector<ImageResource>& resources() const { return resources_; }
  const ImageResource& resource(ResourceId id) const { return resources_.at(id.index()); }
  const std::vector<ResourceId>& outputs() const { return outputs_; }
  bool resource_live(ResourceId id) const { return live_[id.index()]; }
  const vk::Image* image(ResourceId id) const { return images_[id.index()]; }  // after execute
  VkBuffer buffer(BufferId id) const { return buffers_[id.index()]; }        // after execute
  // The extent of an image's mip 0 in this frame.
  VkExtent2D extent(ResourceId id) const;
  vk::ImageDesc image_desc(ResourceId id) const;  // as the graph would create it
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
  ResourceId add_resource(ImageResource r);
  VkImageUsageFlags usage_of(ResourceId id) const;
  VkBufferUsageFlags buffer_usage_of(ResourceId id) const;
  bool is_output(ResourceId id) const;
  uint32_t width_, height_;
  VkRect2D area_{{0, 0}, {width_, height_}};
  std::vector<ImageResource> resources_;
  std::vector<PassNode> passes_;
  std::vector<ResourceId> outputs_;
  std::vector<bool> live_;
  std::vector<MemoryBlock> lifetime_;  // per resource; valid where live_
  std::vector<const vk::Image*> images_;
  std::vector<VkBuffer> buffers_;
  std::vector<bool> history_valid_;
  uint64_t transient_bytes_ = 0, unaliased_bytes_ = 0;
  bool compiled_ = false;
  InspectFn inspect_;
};

}  // namespace showroom
