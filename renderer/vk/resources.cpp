#include "vk/resources.h"

#include <atomic>

#include "vk/unique.h"

namespace showroom::vk {

namespace {
std::atomic<uint64_t> g_bytes{0}, g_allocations{0};
VkDeviceMemory allocate(VkDevice device, const VkMemoryAllocateInfo& info) {
  VkDeviceMemory m;
  VK_CHECK(vkAllocateMemory(device, &info, nullptr, &m));
  g_bytes += info.allocationSize;
  ++g_allocations;
  return m;
}
void release(VkDevice device, VkDeviceMemory m, VkDeviceSize size) {
  vkFreeMemory(device, m, nullptr);
  g_bytes -= size;
  --g_allocations;
}
}  // namespace

MemoryStats memory_stats() { return {g_bytes.load(), g_allocations.load()}; }

Buffer::Buffer(const Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage, bool host_visible)
    : device_(ctx.device()), size_(size) {
  VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bci.size = size ? size : 16;
  bci.usage = usage;
  bci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  VK_CHECK(vkCreateBuffer(device_, &bci, nullptr, &buffer_));
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device_, buffer_, &req);
  VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  mai.allocationSize = req.size;
  mai.memoryTypeIndex = ctx.memory_type(
      req.memoryTypeBits, host_visible ? VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT
                                       : VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
  memory_ = allocate(device_, mai);
  allocated_ = req.size;
  VK_CHECK(vkBindBufferMemory(device_, buffer_, memory_, 0));
  if (host_visible) VK_CHECK(vkMapMemory(device_, memory_, 0, VK_WHOLE_SIZE, 0, &mapped_));
}

Buffer& Buffer::operator=(Buffer&& o) noexcept {
  if (this != &o) {
    reset();
    std::swap(device_, o.device_);
    std::swap(buffer_, o.buffer_);
    std::swap(memory_, o.memory_);
    std::swap(mapped_, o.mapped_);
    std::swap(size_, o.size_);
    std::swap(allocated_, o.allocated_);
  }
  return *this;
}

void Buffer::reset() {
  if (buffer_) vkDestroyBuffer(device_, buffer_, nullptr);
  if (memory_) release(device_, memory_, allocated_);
  buffer_ = VK_NULL_HANDLE;
  memory_ = VK_NULL_HANDLE;
  mapped_ = nullptr;
  size_ = 0;
}

bool is_depth_format(VkFormat f) {
  return f == VK_FORMAT_D32_SFLOAT || f == VK_FORMAT_D32_SFLOAT_S8_UINT || f == VK_FORMAT_D16_UNORM ||
         f == VK_FORMAT_D24_UNORM_S8_UINT;
}

uint32_t format_bytes_per_pixel(VkFormat f) {
  switch (f) {
    case VK_FORMAT_R8G8B8A8_UNORM:
    case VK_FORMAT_R8G8B8A8_SRGB:
    case VK_FORMAT_B8G8R8A8_UNORM:
    case VK_FORMAT_R32_SFLOAT:
    case VK_FORMAT_R32_UINT:
    case VK_FORMAT_D32_SFLOAT: return 4;
    case VK_FORMAT_R16G16B16A16_SFLOAT:
    case VK_FORMAT_R32G32_UINT: return 8;
    case VK_FORMAT_R32G32B32A32_SFLOAT: return 16;
    default: return 0;
  }
}

namespace {
VkImageCreateInfo image_info(const ImageDesc& desc) {
  VkImageCreateInfo ici{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
  ici.imageType = VK_IMAGE_TYPE_2D;
  ici.format = desc.format;
  ici.extent = {desc.width, desc.height, 1};
  ici.mipLevels = desc.mip_levels;
  ici.arrayLayers = desc.layers;
  if (desc.cube) ici.flags |= VK_IMAGE_CREATE_CUBE_COMPATIBLE_BIT;
  ici.samples = VK_SAMPLE_COUNT_1_BIT;
  ici.tiling = VK_IMAGE_TILING_OPTIMAL;
  ici.usage = desc.usage;
  ici.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  return ici;
}
}  // namespace

VkMemoryRequirements image_memory_requirements(const Context& ctx, const ImageDesc& desc) {
  VkImageCreateInfo ici = image_info(desc);
  VkDeviceImageMemoryRequirements q{VK_STRUCTURE_TYPE_DEVICE_IMAGE_MEMORY_REQUIREMENTS};
  q.pCreateInfo = &ici;
  VkMemoryRequirements2 r{VK_STRUCTURE_TYPE_MEMORY_REQUIREMENTS_2};
  vkGetDeviceImageMemoryRequirements(ctx.device(), &q, &r);
  return r.memoryRequirements;
}

Image::Image(const Context& ctx, const ImageDesc& desc) : Image(ctx, desc, VK_NULL_HANDLE, 0) {}

Image::Image(const Context& ctx, const ImageDesc& desc, VkDeviceMemory memory, VkDeviceSize offset)
    : device_(ctx.device()), desc_(desc) {
  VkImageCreateInfo ici = image_info(desc);
  VK_CHECK(vkCreateImage(device_, &ici, nullptr, &image_));
  VkMemoryRequirements req;
  vkGetImageMemoryRequirements(device_, image_, &req);
  memory_size_ = req.size;
  if (memory) {  // placed in memory someone else owns (the frame graph's aliased heap)
    VK_CHECK(vkBindImageMemory(device_, image_, memory, offset));
  } else {
    VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    mai.allocationSize = req.size;
    mai.memoryTypeIndex = ctx.memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    memory_ = allocate(device_, mai);
    VK_CHECK(vkBindImageMemory(device_, image_, memory_, 0));
  }
  VkImageViewCreateInfo vci{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
  vci.image = image_;
  vci.viewType = view_type(desc);
  vci.format = desc.format;
  vci.subresourceRange = {aspect(), 0, desc.mip_levels, 0, desc.layers};
  VK_CHECK(vkCreateImageView(device_, &vci, nullptr, &view_));
}

VkImageViewType view_type(const ImageDesc& desc) {
  if (desc.cube) return desc.layers > 6 ? VK_IMAGE_VIEW_TYPE_CUBE_ARRAY : VK_IMAGE_VIEW_TYPE_CUBE;
  return desc.layers > 1 ? VK_IMAGE_VIEW_TYPE_2D_ARRAY : VK_IMAGE_VIEW_TYPE_2D;
}

VkImageView Image::view(const Subresource& sub, VkImageViewType type) const {
  uint32_t mips = sub.mips == VK_REMAINING_MIP_LEVELS ? desc_.mip_levels - sub.mip : sub.mips;
  uint32_t layers = sub.layers == VK_REMAINING_ARRAY_LAYERS ? desc_.layers - sub.layer : sub.layers;
  if (sub.mip == 0 && mips == desc_.mip_levels && sub.layer == 0 && layers == desc_.layers &&
      (type == VK_IMAGE_VIEW_TYPE_MAX_ENUM || type == view_type(desc_)))
    return view_;
  if (type == VK_IMAGE_VIEW_TYPE_MAX_ENUM) {
    ImageDesc d = desc_;
    d.layers = layers;
    d.cube = desc_.cube && layers % 6 == 0;
    type = view_type(d);
  }
  auto key = std::make_pair(Subresource{sub.mip, mips, sub.layer, layers}, int(type));
  auto it = views_.find(key);
  if (it != views_.end()) return it->second;
  VkImageViewCreateInfo vci{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
  vci.image = image_;
  vci.viewType = type;
  vci.format = desc_.format;
  vci.subresourceRange = {aspect(), sub.mip, mips, sub.layer, layers};
  VkImageView v;
  VK_CHECK(vkCreateImageView(device_, &vci, nullptr, &v));
  views_[key] = v;
  return v;
}

Memory::Memory(const Context& ctx, VkDeviceSize size, uint32_t type_bits) : device_(ctx.device()), size_(size) {
  VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  mai.allocationSize = size;
  mai.memoryTypeIndex = ctx.memory_type(type_bits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
  memory_ = allocate(device_, mai);
}
Memory::~Memory() {
  if (memory_) release(device_, memory_, size_);
}

Image& Image::operator=(Image&& o) noexcept {
  if (this != &o) {
    reset();
    std::swap(device_, o.device_);
    std::swap(image_, o.image_);
    std::swap(memory_, o.memory_);
    std::swap(view_, o.view_);
    std::swap(memory_size_, o.memory_size_);
    std::swap(desc_, o.desc_);
    std::swap(views_, o.views_);
  }
  return *this;
}

void Image::reset() {
  for (auto& [key, v] : views_) vkDestroyImageView(device_, v, nullptr);
  views_.clear();
  if (view_) vkDestroyImageView(device_, view_, nullptr);
  if (image_) vkDestroyImage(device_, image_, nullptr);
  if (memory_) release(device_, memory_, memory_size_);
  view_ = VK_NULL_HANDLE;
  image_ = VK_NULL_HANDLE;
  memory_ = VK_NULL_HANDLE;
}

VkImageAspectFlags Image::aspect() const {
  return is_depth_format(desc_.format) ? VK_IMAGE_ASPECT_DEPTH_BIT : VK_IMAGE_ASPECT_COLOR_BIT;
}

void submit_and_wait(const Context& ctx, VkCommandPool pool, const std::function<void(VkCommandBuffer)>& record) {
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = pool;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkCommandBuffer cmd;
  VK_CHECK(vkAllocateCommandBuffers(ctx.device(), &ai, &cmd));
  // Freed however this returns: `record` may throw.
  struct Free {
    VkDevice d;
    VkCommandPool p;
    VkCommandBuffer c;
    ~Free() { vkFreeCommandBuffers(d, p, 1, &c); }
  } free_cmd{ctx.device(), pool, cmd};
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VK_CHECK(vkBeginCommandBuffer(cmd, &bi));
  record(cmd);
  VK_CHECK(vkEndCommandBuffer(cmd));
  VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  VkFence f;
  VK_CHECK(vkCreateFence(ctx.device(), &fci, nullptr, &f));
  UniqueFence fence(ctx.device(), f);
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  VK_CHECK(vkQueueSubmit(ctx.queue(), 1, &si, fence));
  VK_CHECK(vkWaitForFences(ctx.device(), 1, &f, VK_TRUE, UINT64_MAX));
}

void image_barrier(VkCommandBuffer cmd, VkImage image, VkImageAspectFlags aspect, VkImageLayout from,
                   VkImageLayout to, VkPipelineStageFlags2 src_stage, VkAccessFlags2 src_access,
                   VkPipelineStageFlags2 dst_stage, VkAccessFlags2 dst_access, uint32_t base_mip,
                   uint32_t mip_count) {
  VkImageMemoryBarrier2 b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
  b.srcStageMask = src_stage;
  b.srcAccessMask = src_access;
  b.dstStageMask = dst_stage;
  b.dstAccessMask = dst_access;
  b.oldLayout = from;
  b.newLayout = to;
  b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  b.image = image;
  b.subresourceRange = {aspect, base_mip, mip_count, 0, VK_REMAINING_ARRAY_LAYERS};
  VkDependencyInfo di{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  di.imageMemoryBarrierCount = 1;
  di.pImageMemoryBarriers = &b;
  vkCmdPipelineBarrier2(cmd, &di);
}

}  // namespace showroom::vk
