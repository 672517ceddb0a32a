#pragma once
#include <cstdint>
#include <algorithm>
#include <functional>
#include <map>
#include <utility>
#include <vulkan/vulkan.h>

#include "vk/context.h"

namespace showroom::vk {

// A buffer with its own allocation; host-visible ones stay mapped.
class Buffer {
 public:
  Buffer() = default;
  Buffer(const Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage, bool host_visible);
  ~Buffer() { reset(); }
  Buffer(Buffer&& o) noexcept { *this = std::move(o); }
  Buffer& operator=(Buffer&& o) noexcept;
  void reset();
  VkBuffer handle() const { return buffer_; }
  void* mapped() const { return mapped_; }
  VkDeviceSize size() const { return size_; }
  explicit operator bool() const { return buffer_ != VK_NULL_HANDLE; }

 private:
  VkDevice device_ = VK_NULL_HANDLE;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  void* mapped_ = nullptr;
  VkDeviceSize size_ = 0;
  VkDeviceSize allocated_ = 0;
};

struct ImageDesc {
  uint32_t width = 1, height = 1, mip_levels = 1;
  VkFormat format = VK_FORMAT_R8G8B8A8_UNORM;
  VkImageUsageFlags usage = VK_IMAGE_USAGE_SAMPLED_BIT;
  uint32_t layers = 1;
  bool cube = false;  // layers a multiple of 6, viewed as a cube (array)
  bool operator==(const ImageDesc&) const = default;
};

// A range of mips and layers of an image.
struct Subresource {
  uint32_t mip = 0, mips = VK_REMAINING_MIP_LEVELS, layer = 0, layers = VK_REMAINING_ARRAY_LAYERS;
  bool operator==(const Subresource&) const = default;
  auto operator<=>(const Subresource&) const = default;
};

// One device-local allocation that images are placed in (the frame graph's transient heap).
class Memory {
 public:
  Memory(const Context& ctx, VkDeviceSize size, uint32_t type_bits);
  ~Memory();
  Memory(const Memory&) = delete;
  Memory& operator=(const Memory&) = delete;
  VkDeviceMemory handle() const { return memory_; }
  VkDeviceSize size() const { return size_; }

 private:
  VkDevice device_;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkDeviceSize size_;
};

// What an image of this description would need, without creating it.
VkMemoryRequirements image_memory_requirements(const Context& ctx, const ImageDesc& desc);

// A 2D image, its allocation and a view of all its mips.
class Image {
 public:
  Image() = default;
  Image(const Context& ctx, const ImageDesc& desc);
  // Placed at `offset` in memory the caller owns and keeps alive longer than the image.
  Image(const Context& ctx, const ImageDesc& desc, VkDeviceMemory memory, VkDeviceSize offset);
  ~Image() { reset(); }
  Image(Image&& o) noexcept { *this = std::move(o); }
  Image& operator=(Image&& o) noexcept;
  void reset();
  VkImage handle() const { return image_; }
  VkImageView view() const { return view_; }  // every mip and layer: 2D, 2D array or cube
  // A view of some mips and layers, made on first use and kept with the image. `type` may ask
  // for a 2D view of one layer of an array, say; by default the type of the whole view.
  VkImageView view(const Subresource& sub, VkImageViewType type = VK_IMAGE_VIEW_TYPE_MAX_ENUM) const;
  uint32_t width(uint32_t mip = 0) const { return std::max(1u, desc_.width >> mip); }
  uint32_t height(uint32_t mip = 0) const { return std::max(1u, desc_.height >> mip); }
  const ImageDesc& desc() const { return desc_; }
  VkImageAspectFlags aspect() const;
  VkDeviceSize memory_size() const { return memory_size_; }

 private:
  VkDevice device_ = VK_NULL_HANDLE;
  VkImage image_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkImageView view_ = VK_NULL_HANDLE;
  VkDeviceSize memory_size_ = 0;
  ImageDesc desc_;
  mutable std::map<std::pair<Subresource, int>, VkImageView> views_;
};

// Device memory the vk:: objects hold now, all of them together (the soak benchmark watches it).
struct MemoryStats {
  uint64_t bytes = 0, allocations = 0;
};
MemoryStats memory_stats();

bool is_depth_format(VkFormat f);
uint32_t format_bytes_per_pixel(VkFormat f);

// Records a command buffer and waits for it: uploads and one-off work outside a frame.
void submit_and_wait(const Context& ctx, VkCommandPool pool, const std::function<void(VkCommandBuffer)>& record);

// The view type of a whole image of this description.
VkImageViewType view_type(const ImageDesc& desc);

// A pipeline barrier for one whole image (all mips) between layouts.
void image_barrier(VkCommandBuffer cmd, VkImage image, VkImageAspectFlags aspect, VkImageLayout from,
                   VkImageLayout to, VkPipelineStageFlags2 src_stage, VkAccessFlags2 src_access,
                   VkPipelineStageFlags2 dst_stage, VkAccessFlags2 dst_access, uint32_t base_mip = 0,
                   uint32_t mip_count = VK_REMAINING_MIP_LEVELS);

}  // namespace showroom::vk
