#include "frame_graph.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "vk/resources.h"

namespace showroom {

namespace {
// Every id of a graph of n resources, in order.
std::vector<ResourceId> ids(size_t n) {
  std::vector<ResourceId> v;
  for (uint32_t i = 0; i < n; ++i) v.emplace_back(i);
  return v;
}

bool is_write(Use u) {
  return u == Use::color_attachment || u == Use::depth_attachment || u == Use::storage_write || u == Use::transfer_dst;
}
}  // namespace

ResourceId FrameGraph::add_resource(ImageResource r) {
  resources_.push_back(std::move(r));
  return ResourceId(resources_.size() - 1);
}

ResourceId FrameGraph::create_image(std::string name, VkFormat format) {
  ImageInfo info;
  info.format = format;
  return create_image(std::move(name), info);
}

ResourceId FrameGraph::create_image(std::string name, const ImageInfo& info) {
  if (info.size == SizeClass::absolute && (info.width == 0 || info.height == 0))
    throw std::logic_error("image " + name + " is absolute but has no size");
  if (info.cube && (info.layers == 0 || info.layers % 6))
    throw std::logic_error("cube image " + name + " needs a multiple of 6 layers");
  ImageResource r;
  r.name = std::move(name);
  r.format = info.format;
  r.info = info;
  return add_resource(std::move(r));
}

BufferId FrameGraph::create_buffer(std::string name, VkDeviceSize size) {
  ImageResource r;
  r.name = std::move(name);
  r.buffer = true;
  r.size = std::max<VkDeviceSize>(size, 4);
  return BufferId(add_resource(std::move(r)));
}

BufferId FrameGraph::as_buffer(ResourceId id) const {
  if (!id.valid() || id.index() >= resources_.size() || !resources_[id.index()].buffer)
    throw std::logic_error("frame graph: " + (id.valid() && id.index() < resources_.size() ? resources_[id.index()].name : std::string("an unknown resource")) +
                           " is not a buffer");
  return BufferId(id);
}

ResourceId FrameGraph::import_image(std::string name, const vk::Image& image, VkImageLayout layout) {
  ImageResource r;
  r.name = std::move(name);
  r.format = image.desc().format;
  r.info = {image.desc().format, SizeClass::absolute, 1.0f, image.desc().width, image.desc().height, image.desc().mip_levels,
            image.desc().layers, image.desc().cube};
  r.lifetime = Lifetime::imported;
  r.imported_image = &image;
  r.imported_layout = layout;
  return add_resource(std::move(r));
}

BufferId FrameGraph::import_buffer(std::string name, VkBuffer buffer, VkDeviceSize size) {
  ImageResource r;
  r.name = std::move(name);
  r.buffer = true;
  r.size = size;
  r.lifetime = Lifetime::imported;
  r.imported_buffer = buffer;
  return BufferId(add_resource(std::move(r)));
}

ResourceId FrameGraph::create_history(std::string name, const ImageInfo& info) {
  ResourceId current = create_image(name, info);
  resources_[current.index()].lifetime = Lifetime::history;
  ImageResource prev = resources_[current.index()];
  prev.name = name + ".previous";
  prev.is_previous = true;
  ResourceId previous = add_resource(std::move(prev));
  resources_[current.index()].previous = previous;
  return current;
}

void FrameGraph::add_pass(std::string name, const std::function<void(PassBuilder&)>& setup, ExecuteFn execute, PassKind kind) {
  PassNode node;
  node.name = std::move(name);
  node.kind = kind;
  PassBuilder b(node);
  setup(b);
  node.execute = std::move(execute);
  for (auto& a : node.reads) {
    if (!a.id.valid() || a.id.index() >= resources_.size()) throw std::logic_error("pass " + node.name + " reads an unknown resource");
    if (is_write(a.use) && a.use != Use::color_attachment && a.use != Use::depth_attachment)
      throw std::logic_error("pass " + node.name + " declares a write use as a read");
  }
  for (auto& a : node.writes) {
    if (!a.id.valid() || a.id.index() >= resources_.size()) throw std::logic_error("pass " + node.name + " writes an unknown resource");
    if (resources_[a.id.index()].is_previous) throw std::logic_error("pass " + node.name + " writes the previous frame's " + resources_[a.id.index()].name);
    if (resources_[a.id.index()].buffer && (a.use == Use::color_attachment || a.use == Use::depth_attachment))
      throw std::logic_error("pass " + node.name + " renders to a buffer");
  }
  if (kind != PassKind::graphics)
    for (auto& a : node.writes)
      if (a.use == Use::color_attachment || a.use == Use::depth_attachment)
        throw std::logic_error("pass " + node.name + " is not a graphics pass but has attachments");
  passes_.push_back(std::move(node));
}

void FrameGraph::add_output(ResourceId id) {
  if (std::find(outputs_.begin(), outputs_.end(), id) == outputs_.end()) outputs_.push_back(id);
}

bool FrameGraph::is_output(ResourceId id) const { return std::find(outputs_.begin(), outputs_.end(), id) != outputs_.end(); }

VkExtent2D FrameGraph::extent(ResourceId id) const {
  const ImageInfo& i = resources_[id.index()].info;
  if (i.size == SizeClass::absolute) return {i.width, i.height};
  auto scaled = [&](uint32_t v) { return std::max(1u, uint32_t(std::ceil(double(v) * i.scale))); };
  return {scaled(width_), scaled(height_)};
}

vk::ImageDesc FrameGraph::image_desc(ResourceId id) const {
  const ImageResource& r = resources_[id.index()];
  VkExtent2D e = extent(id);
  vk::ImageDesc d;
  d.width = e.width;
  d.height = e.height;
  d.mip_levels = r.info.mips ? r.info.mips : uint32_t(std::bit_width(std::max(e.width, e.height)));
  d.layers = std::max(1u, r.info.layers);
  d.cube = r.info.cube;
  d.format = r.format;
  d.usage = usage_of(id);
  return d;
}

namespace {
// The mips and layers an access names, made concrete.
struct Range {
  uint32_t mip, mips, layer, layers;
};
Range resolve(const vk::Subresource& s, uint32_t mips, uint32_t layers) {
  Range r{std::min(s.mip, mips - 1), 0, std::min(s.layer, layers - 1), 0};
  r.mips = s.mips == VK_REMAINING_MIP_LEVELS ? mips - r.mip : std::min(s.mips, mips - r.mip);
  r.layers = s.layers == VK_REMAINING_ARRAY_LAYERS ? layers - r.layer : std::min(s.layers, layers - r.layer);
  return r;
}
// Whether the pass also reads some of the mips and layers `w` writes (then the write keeps them).
bool reads_overlap(const PassNode& p, const Access& w, uint32_t mips, uint32_t layers) {
  Range a = resolve(w.sub, mips, layers);
  for (auto& r : p.reads) {
    if (r.id != w.id) continue;
    Range b = resolve(r.sub, mips, layers);
    bool mips_meet = a.mip < b.mip + b.mips && b.mip < a.mip + a.mips;
    bool layers_meet = a.layer < b.layer + b.layers && b.layer < a.layer + a.layers;
    if (mips_meet && layers_meet) return true;
  }
  return false;
}
}  // namespace

void FrameGraph::compile() {
  // Walk the passes backwards with the set of subresources still needed. A pass runs when it
  // writes one of them; then its reads are needed before it, and what it clears or overwrites
  // whole (unless it also reads it) is satisfied by it.
  size_t n = resources_.size();
  std::vector<std::vector<bool>> needed(n);
  std::vector<uint32_t> mips(n, 1), layers(n, 1);
  for (size_t i = 0; i < n; ++i) {
    if (!resources_[i].buffer) {
      const ImageInfo& info = resources_[i].info;
      VkExtent2D e = extent(ResourceId(i));
      mips[i] = info.mips ? info.mips : uint32_t(std::bit_width(std::max(e.width, e.height)));
      layers[i] = std::max(1u, info.layers);
    }
    needed[i].assign(size_t(mips[i]) * layers[i], false);
  }
  auto mark = [&](const Access& a, bool value) {
    Range r = resolve(a.sub, mips[a.id.index()], layers[a.id.index()]);
    for (uint32_t l = r.layer; l < r.layer + r.layers; ++l)
      for (uint32_t m = r.mip; m < r.mip + r.mips; ++m) needed[a.id.index()][size_t(l) * mips[a.id.index()] + m] = value;
  };
  auto any_needed = [&](const Access& a) {
    Range r = resolve(a.sub, mips[a.id.index()], layers[a.id.index()]);
    for (uint32_t l = r.layer; l < r.layer + r.layers; ++l)
      for (uint32_t m = r.mip; m < r.mip + r.mips; ++m)
        if (needed[a.id.index()][size_t(l) * mips[a.id.index()] + m]) return true;
    return false;
  };
  live_.assign(n, false);
  std::vector<ResourceId> roots = outputs_;
  // The next frame reads what this frame writes into a history image.
  for (auto& p : passes_)
    for (auto& a : p.writes)
      if (resources_[a.id.index()].lifetime == Lifetime::history && std::find(roots.begin(), roots.end(), a.id) == roots.end())
        roots.push_back(a.id);
  for (ResourceId o : roots) {
    needed[o.index()].assign(needed[o.index()].size(), true);
    live_[o.index()] = true;
  }
  for (auto it = passes_.rbegin(); it != passes_.rend(); ++it) {
    PassNode& p = *it;
    std::string feeds;
    for (auto& a : p.writes)
      if (any_needed(a) && feeds.find(resources_[a.id.index()].name) == std::string::npos)
        feeds += (feeds.empty() ? "" : ", ") + resources_[a.id.index()].name;
    if (feeds.empty()) {
      p.culled = true;
      std::string w;
      for (auto& a : p.writes) w += (w.empty() ? "" : ", ") + resources_[a.id.index()].name;
      p.why = "culled: nothing requested needs " + (w.empty() ? std::string("its output") : w);
      continue;
    }
    p.culled = false;
    p.why = "runs: writes " + feeds;
    auto reads_it = [&](const Access& w) { return reads_overlap(p, w, mips[w.id.index()], layers[w.id.index()]); };
    for (auto& a : p.writes) {
      // Produced here: cleared or overwritten whole (a pass with a render area of its own keeps
      // what lies outside it).
      if (a.clear && !reads_it(a) && !p.area) mark(a, false);
      live_[a.id.index()] = true;
    }
    for (auto& a : p.reads) {
      mark(a, true);
      live_[a.id.index()] = true;
    }
  }
  // Whatever is still needed before the first pass is read (or loaded) but never produced:
  // a declaration error in the renderer, not a user error. Imported resources and the previous
  // frame's images come from outside the frame.
  for (size_t i = 0; i < n; ++i) {
    if (resources_[i].lifetime == Lifetime::imported || resources_[i].is_previous) continue;
    if (std::find(needed[i].begin(), needed[i].end(), true) != needed[i].end())
      throw std::logic_error("resource " + resources_[i].name + " is read but no running pass writes it");
  }
  // Lifetimes over the executed passes; roots stay alive to the end.
  lifetime_.assign(n, MemoryBlock{0, 1, UINT32_MAX, 0});
  uint32_t index = 0;
  auto touch = [&](ResourceId id) {
    lifetime_[id.index()].first = std::min(lifetime_[id.index()].first, index);
    lifetime_[id.index()].last = std::max(lifetime_[id.index()].last, index);
  };
  for (auto& p : passes_) {
    if (p.culled) continue;
    for (auto& a : p.reads) touch(a.id);
    for (auto& a : p.writes) touch(a.id);
    ++index;
  }
  for (ResourceId o : roots) {
    lifetime_[o.index()].first = std::min(lifetime_[o.index()].first, index);
    lifetime_[o.index()].last = index;
  }
  compiled_ = true;
}

std::vector<VkDeviceSize> place_aliased(const std::vector<MemoryBlock>& blocks, VkDeviceSize& heap_size) {
  std::vector<size_t> order(blocks.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return blocks[a].size > blocks[b].size; });
  std::vector<VkDeviceSize> offset(blocks.size(), 0);
  std::vector<size_t> placed;
  heap_size = 0;
  for (size_t i : order) {
    const MemoryBlock& b = blocks[i];
    // Memory ranges of already placed blocks alive at the same time, by offset.
    std::vector<std::pair<VkDeviceSize, VkDeviceSize>> busy;
    for (size_t j : placed)
      if (blocks[j].first <= b.last && b.first <= blocks[j].last) busy.push_back({offset[j], offset[j] + blocks[j].size});
    std::sort(busy.begin(), busy.end());
    VkDeviceSize align = std::max<VkDeviceSize>(b.alignment, 1);
    VkDeviceSize at = 0;
    for (auto& [lo, hi] : busy) {
      if (at + b.size <= lo) break;  // fits in the gap before this range
      at = std::max(at, (hi + align - 1) / align * align);
    }
    offset[i] = at;
    placed.push_back(i);
    heap_size = std::max(heap_size, at + b.size);
  }
  return offset;
}

std::string MemoryPlan::key() const {
  std::ostringstream k;
  for (auto& t : images)
    k << t.desc.width << 'x' << t.desc.height << 'x' << t.desc.mip_levels << 'x' << t.desc.layers << (t.desc.cube ? "c" : "")
      << ':' << t.desc.format << ':' << t.desc.usage << '@' << t.offset << ';';
  for (auto& b : buffers) k << "b" << b.size << ':' << b.usage << ';';
  return k.str();
}

MemoryPlan FrameGraph::plan_memory(const vk::Context& ctx) const {
  if (!compiled_) throw std::logic_error("plan_memory before compile");
  MemoryPlan plan;
  std::vector<MemoryBlock> blocks;
  for (ResourceId i : ids(resources_.size())) {
    if (!live_[i.index()]) continue;
    const ImageResource& r = resources_[i.index()];
    if (r.buffer) {
      if (r.lifetime == Lifetime::transient) plan.buffers.push_back({i, r.size, buffer_usage_of(i)});
      continue;
    }
    if (r.lifetime == Lifetime::history) {
      if (!r.is_previous) plan.history.push_back({i, r.previous, r.name, image_desc(i)});
      continue;
    }
    if (r.lifetime != Lifetime::transient) continue;
    TransientImage t;
    t.id = i;
    t.desc = image_desc(i);
    VkMemoryRequirements req = vk::image_memory_requirements(ctx, t.desc);
    t.block = lifetime_[i.index()];
    t.block.size = req.size;
    t.block.alignment = req.alignment;
    plan.type_bits &= req.memoryTypeBits;
    plan.unaliased_bytes += req.size;
    blocks.push_back(t.block);
    plan.images.push_back(t);
  }
  if (plan.type_bits == 0) throw std::runtime_error("the frame's images share no memory type; cannot alias them");
  auto offsets = place_aliased(blocks, plan.heap_bytes);
  for (size_t i = 0; i < plan.images.size(); ++i) {
    TransientImage& t = plan.images[i];
    t.offset = offsets[i];
    for (size_t j = 0; j < plan.images.size(); ++j) {
      const TransientImage& o = plan.images[j];
      bool memory_overlap = offsets[j] < t.offset + t.block.size && t.offset < offsets[j] + o.block.size;
      if (j != i && memory_overlap && o.block.first < t.block.first) t.aliases = true;
    }
  }
  return plan;
}

VkImageUsageFlags FrameGraph::usage_of(ResourceId id) const {
  // A history image alternates between this frame's and the previous frame's role: both uses.
  std::vector<ResourceId> ids{id};
  if (resources_[id.index()].previous != kNoResource) ids.push_back(resources_[id.index()].previous);
  VkImageUsageFlags u = 0;
  auto flag = [](Use use) -> VkImageUsageFlags {
    switch (use) {
      case Use::color_attachment: return VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT;
      case Use::depth_attachment:
      case Use::depth_read_attachment: return VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT;
      case Use::depth_test_sampled: return VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT;
      case Use::sampled: return VK_IMAGE_USAGE_SAMPLED_BIT;
      case Use::storage_read:
      case Use::storage_write: return VK_IMAGE_USAGE_STORAGE_BIT;
      case Use::transfer_src: return VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
      case Use::transfer_dst: return VK_IMAGE_USAGE_TRANSFER_DST_BIT;
      case Use::uniform_read: return 0;
    }
    return 0;
  };
  for (auto& p : passes_) {
    if (p.culled) continue;
    for (auto& a : p.reads)
      if (std::find(ids.begin(), ids.end(), a.id) != ids.end()) u |= flag(a.use);
    for (auto& a : p.writes)
      if (std::find(ids.begin(), ids.end(), a.id) != ids.end()) u |= flag(a.use);
  }
  if (is_output(id) || inspected(id)) u |= VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  if (resources_[id.index()].lifetime == Lifetime::history) u |= VK_IMAGE_USAGE_TRANSFER_DST_BIT;  // cleared on its first frame
  // vk::Image makes a default view, which needs a usage a view can have: an image only copied
  // into and read back (an uploaded reference) is also declared sampled.
  constexpr VkImageUsageFlags kViewable = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT |
                                          VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT;
  if (!(u & kViewable)) u |= VK_IMAGE_USAGE_SAMPLED_BIT;
  return u;
}

VkBufferUsageFlags FrameGraph::buffer_usage_of(ResourceId id) const {
  VkBufferUsageFlags u = 0;
  for (auto& p : passes_) {
    if (p.culled) continue;
    auto add = [&](const Access& a) {
      if (a.id != id) return;
      if (a.use == Use::storage_read || a.use == Use::storage_write) u |= VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
      if (a.use == Use::uniform_read) u |= VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT;
      if (a.use == Use::transfer_src) u |= VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
      if (a.use == Use::transfer_dst) u |= VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    };
    for (auto& a : p.reads) add(a);
    for (auto& a : p.writes) add(a);
  }
  if (is_output(id)) u |= VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
  return u ? u : VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
}

bool FrameGraph::inspected(ResourceId id) const {
  if (!inspect_ || !compiled_ || !live_[id.index()] || resources_[id.index()].buffer || resources_[id.index()].lifetime == Lifetime::imported) return false;
  switch (resources_[id.index()].format) {
    case VK_FORMAT_R16G16B16A16_SFLOAT:
    case VK_FORMAT_R32_SFLOAT:
    case VK_FORMAT_R32G32B32A32_SFLOAT:
    case VK_FORMAT_D32_SFLOAT: return true;
    default: return false;
  }
}

namespace {
struct State {
  VkImageLayout layout = VK_IMAGE_LAYOUT_UNDEFINED;
  VkPipelineStageFlags2 stage = VK_PIPELINE_STAGE_2_NONE;
  VkAccessFlags2 access = VK_ACCESS_2_NONE;
  bool operator==(const State&) const = default;
};

// The state an access needs; shader stages follow the kind of the pass that makes it (a
// graphics pass's vertex shader may sample too: the glow sprites' occlusion taps).
State state_for(Use use, PassKind kind) {
  VkPipelineStageFlags2 shader = kind == PassKind::compute
                                     ? VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT
                                     : VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT;
  switch (use) {
    case Use::color_attachment:
      return {VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
              VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT};
    case Use::depth_attachment:
      return {VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL,
              VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT,
              VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT};
    case Use::depth_read_attachment:
      return {VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL,
              VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT,
              VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT};
    case Use::depth_test_sampled:  // the read-only depth layout serves the test and the shader's reads
      return {VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL,
              VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT | shader,
              VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT | VK_ACCESS_2_SHADER_SAMPLED_READ_BIT};
    case Use::sampled: return {VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, shader, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT};
    case Use::storage_read: return {VK_IMAGE_LAYOUT_GENERAL, shader, VK_ACCESS_2_SHADER_STORAGE_READ_BIT};
    case Use::storage_write: return {VK_IMAGE_LAYOUT_GENERAL, shader, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT};
    case Use::transfer_src:
      return {VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_READ_BIT};
    case Use::transfer_dst:
      return {VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT};
    case Use::uniform_read: return {VK_IMAGE_LAYOUT_UNDEFINED, shader, VK_ACCESS_2_UNIFORM_READ_BIT};
  }
  return {};
}

bool writes(VkAccessFlags2 a) {
  return a & (VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT |
              VK_ACCESS_2_TRANSFER_WRITE_BIT | VK_ACCESS_2_SHADER_WRITE_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT |
              VK_ACCESS_2_MEMORY_WRITE_BIT);
}

class Resources : public PassResources {
 public:
  Resources(const std::vector<const vk::Image*>& images, const std::vector<VkBuffer>& buffers, const std::vector<bool>& valid)
      : images_(images), buffers_(buffers), valid_(valid) {}
  const vk::Image& image(ResourceId id) const override {
    if (id.index() >= images_.size() || !images_[id.index()]) throw std::logic_error("pass asked for an image it did not declare");
    return *images_[id.index()];
  }
  VkImageView view(ResourceId id) const override { return image(id).view(); }
  VkImageView view(ResourceId id, const vk::Subresource& sub, VkImageViewType type) const override {
    return image(id).view(sub, type);
  }
  VkBuffer buffer(BufferId id) const override {
    if (id.index() >= buffers_.size() || !buffers_[id.index()]) throw std::logic_error("pass asked for a buffer it did not declare");
    return buffers_[id.index()];
  }
  bool history_valid(ResourceId previous) const override { return previous.index() < valid_.size() && valid_[previous.index()]; }

 private:
  const std::vector<const vk::Image*>& images_;
  const std::vector<VkBuffer>& buffers_;
  const std::vector<bool>& valid_;
};
}  // namespace

void FrameGraph::execute(const MemoryPlan& plan, VkCommandBuffer cmd, ImageAllocator& allocator, VkQueryPool queries,
                         uint32_t first_query) {
  if (!compiled_) throw std::logic_error("execute before compile");
  size_t n = resources_.size();
  std::vector<const vk::Image*> acquired = allocator.acquire(plan);
  std::vector<VkBuffer> acquired_buffers = allocator.acquire_buffers(plan);
  images_.assign(n, nullptr);
  buffers_.assign(n, VK_NULL_HANDLE);
  history_valid_.assign(n, false);
  transient_bytes_ = plan.heap_bytes;
  unaliased_bytes_ = plan.unaliased_bytes;
  // Per subresource (images: mip-major within each layer) or one per buffer.
  std::vector<std::vector<State>> state(n);
  auto init = [&](ResourceId id, const State& s) {
    size_t count = resources_[id.index()].buffer ? 1 : size_t(images_[id.index()]->desc().mip_levels) * images_[id.index()]->desc().layers;
    state[id.index()].assign(count, s);
  };
  const State kUnknown{VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_WRITE_BIT};
  for (size_t i = 0; i < plan.images.size(); ++i) {
    ResourceId id = plan.images[i].id;
    images_[id.index()] = acquired[i];
    // An image that takes over memory an earlier one used must wait for that one's accesses.
    init(id, plan.images[i].aliases ? kUnknown : State{});
  }
  for (size_t i = 0; i < plan.buffers.size() && i < acquired_buffers.size(); ++i) {
    buffers_[plan.buffers[i].id.index()] = acquired_buffers[i];
    init(plan.buffers[i].id, kUnknown);
  }
  std::vector<std::pair<ResourceId, VkImageLayout>> history_clears;
  for (auto& h : plan.history) {
    HistoryImages hi = allocator.acquire_history(h.name, h.desc);
    if (!hi.current || !hi.previous) throw std::logic_error("the allocator has no history image " + h.name);
    images_[h.current.index()] = hi.current;
    init(h.current, kUnknown);  // what it held two frames ago is overwritten
    images_[h.previous.index()] = hi.previous;
    history_valid_[h.previous.index()] = hi.previous_layout != VK_IMAGE_LAYOUT_UNDEFINED;
    init(h.previous, {hi.previous_layout, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_WRITE_BIT});
    if (!history_valid_[h.previous.index()]) history_clears.push_back({h.previous, hi.previous_layout});
  }
  for (ResourceId id : ids(n)) {
    const ImageResource& r = resources_[id.index()];
    if (r.lifetime != Lifetime::imported || !live_[id.index()]) continue;
    if (r.buffer) {
      buffers_[id.index()] = r.imported_buffer;
      init(id, {VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_WRITE_BIT});
    } else {
      images_[id.index()] = r.imported_image;
      init(id, {r.imported_layout, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_WRITE_BIT});
    }
  }

  std::vector<VkImageMemoryBarrier2> barriers;
  std::vector<VkBufferMemoryBarrier2> buffer_barriers;
  auto flush = [&] {
    if (barriers.empty() && buffer_barriers.empty()) return;
    VkDependencyInfo di{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
    di.imageMemoryBarrierCount = uint32_t(barriers.size());
    di.pImageMemoryBarriers = barriers.data();
    di.bufferMemoryBarrierCount = uint32_t(buffer_barriers.size());
    di.pBufferMemoryBarriers = buffer_barriers.data();
    vkCmdPipelineBarrier2(cmd, &di);
    barriers.clear();
    buffer_barriers.clear();
  };
  auto src_stage = [](VkPipelineStageFlags2 s) { return s == VK_PIPELINE_STAGE_2_NONE ? VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT : s; };
  // Moves the subresources of `sub` to `want`: one barrier per run of subresources in the same
  // state; reads after reads in the same layout only widen the state.
  auto transition = [&](ResourceId id, const vk::Subresource& sub, const State& want, bool discard) {
    if (resources_[id.index()].buffer) {
      State& cur = state[id.index()][0];
      if (!writes(cur.access) && !writes(want.access)) {
        cur.stage |= want.stage;
        cur.access |= want.access;
        return;
      }
      VkBufferMemoryBarrier2 b{VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER_2};
      b.srcStageMask = src_stage(cur.stage);
      b.srcAccessMask = cur.access;
      b.dstStageMask = want.stage;
      b.dstAccessMask = want.access;
      b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
      b.buffer = buffers_[id.index()];
      b.size = VK_WHOLE_SIZE;
      buffer_barriers.push_back(b);
      cur = {VK_IMAGE_LAYOUT_UNDEFINED, want.stage, want.access};
      return;
    }
    const vk::ImageDesc& d = images_[id.index()]->desc();
    Range r = resolve(sub, d.mip_levels, d.layers);
    for (uint32_t l = r.layer; l < r.layer + r.layers; ++l) {
      for (uint32_t m = r.mip; m < r.mip + r.mips;) {
        State& first = state[id.index()][size_t(l) * d.mip_levels + m];
        State from = first;
        uint32_t end = m + 1;  // a run of mips in the same state
        while (end < r.mip + r.mips && state[id.index()][size_t(l) * d.mip_levels + end] == from) ++end;
        bool same = from.layout == want.layout && !writes(from.access) && !writes(want.access);
        for (uint32_t k = m; k < end; ++k) {
          State& s = state[id.index()][size_t(l) * d.mip_levels + k];
          if (same) s.stage |= want.stage, s.access |= want.access;
          else s = want;
        }
        if (!same) {
          VkImageMemoryBarrier2 b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
          b.srcStageMask = src_stage(from.stage);
          b.srcAccessMask = from.access;
          b.dstStageMask = want.stage;
          b.dstAccessMask = want.access;
          b.oldLayout = discard ? VK_IMAGE_LAYOUT_UNDEFINED : from.layout;
          b.newLayout = want.layout;
          b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
          b.image = images_[id.index()]->handle();
          b.subresourceRange = {images_[id.index()]->aspect(), m, end - m, l, 1};
          barriers.push_back(b);
        }
        m = end;
      }
    }
  };

  // The first frame of a history image: its previous frame is cleared, so reading it is defined.
  for (auto& [id, layout] : history_clears) {
    transition(id, {}, state_for(Use::transfer_dst, PassKind::transfer), true);
    flush();
    VkClearColorValue zero{};
    VkImageSubresourceRange all{images_[id.index()]->aspect(), 0, VK_REMAINING_MIP_LEVELS, 0, VK_REMAINING_ARRAY_LAYERS};
    vkCmdClearColorImage(cmd, images_[id.index()]->handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &zero, 1, &all);
  }

  Resources res(images_, buffers_, history_valid_);
  const vk::Subresource all{};
  const State kTransferSrc{VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT};
  uint32_t q = first_query;
  uint32_t executed = 0;  // index among the executed passes, as lifetimes count them
  for (auto& p : passes_) {
    if (p.culled) continue;
    for (auto& a : p.reads) transition(a.id, a.sub, state_for(a.use, p.kind), false);
    for (auto& a : p.writes) {
      bool whole = a.clear && !p.area &&
                   !(images_[a.id.index()] && reads_overlap(p, a, images_[a.id.index()]->desc().mip_levels, images_[a.id.index()]->desc().layers)) &&
                   !(resources_[a.id.index()].buffer && std::any_of(p.reads.begin(), p.reads.end(), [&](const Access& r) { return r.id == a.id; }));
      transition(a.id, a.sub, state_for(a.use, p.kind), whole);
    }
    flush();
    if (queries) vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT, queries, q);

    if (p.kind == PassKind::graphics) {
      std::vector<VkRenderingAttachmentInfo> colors;
      VkRenderingAttachmentInfo depth{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
      bool has_depth = false;
      VkExtent2D target{0, 0};
      bool frame_sized = true;
      auto attachment_extent = [&](const Access& a) {
        const vk::Image& img = *images_[a.id.index()];
        uint32_t mip = std::min(a.sub.mip, img.desc().mip_levels - 1);
        if (target.width == 0) target = {img.width(mip), img.height(mip)};
        frame_sized = frame_sized && img.width(mip) == width_ && img.height(mip) == height_;
        return mip;
      };
      for (auto& a : p.writes) {
        if (a.use != Use::color_attachment && a.use != Use::depth_attachment) continue;
        uint32_t mip = attachment_extent(a);
        VkRenderingAttachmentInfo ai{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
        ai.imageView = images_[a.id.index()]->view({mip, 1, a.sub.layer, 1}, VK_IMAGE_VIEW_TYPE_2D);
        ai.imageLayout = state_for(a.use, p.kind).layout;
        ai.loadOp = a.clear ? VK_ATTACHMENT_LOAD_OP_CLEAR : VK_ATTACHMENT_LOAD_OP_LOAD;
        ai.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
        ai.clearValue = a.clear_value;
        if (a.use == Use::depth_attachment) depth = ai, has_depth = true;
        else colors.push_back(ai);
      }
      for (auto& a : p.reads) {
        if (a.use != Use::depth_read_attachment && a.use != Use::depth_test_sampled) continue;
        uint32_t mip = attachment_extent(a);
        depth.imageView = images_[a.id.index()]->view({mip, 1, a.sub.layer, 1}, VK_IMAGE_VIEW_TYPE_2D);
        depth.imageLayout = VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL;
        depth.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
        depth.storeOp = VK_ATTACHMENT_STORE_OP_NONE;
        has_depth = true;
      }
      if (target.width == 0) target = {width_, height_};
      VkRect2D area = p.area ? *p.area : frame_sized ? area_ : VkRect2D{{0, 0}, target};
      VkRenderingInfo ri{VK_STRUCTURE_TYPE_RENDERING_INFO};
      ri.renderArea = area;
      ri.layerCount = 1;
      ri.colorAttachmentCount = uint32_t(colors.size());
      ri.pColorAttachments = colors.data();
      ri.pDepthAttachment = has_depth ? &depth : nullptr;
      vkCmdBeginRendering(cmd, &ri);
      VkViewport vp{0, 0, float(target.width), float(target.height), 0.0f, 1.0f};
      VkRect2D sc{{0, 0}, target};
      vkCmdSetViewport(cmd, 0, 1, &vp);
      vkCmdSetScissor(cmd, 0, 1, &sc);
      p.execute(cmd, res);
      vkCmdEndRendering(cmd);
    } else {
      p.execute(cmd, res);
    }
    if (queries) vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT, queries, q + 1);
    // Images whose last use this was, before another may take their memory.
    bool any = false;
    for (ResourceId id : ids(n))
      if (inspected(id) && lifetime_[id.index()].last == executed && !is_output(id)) {
        transition(id, all, kTransferSrc, false);
        any = true;
      }
    flush();
    if (any)
      for (ResourceId id : ids(n))
        if (inspected(id) && lifetime_[id.index()].last == executed && !is_output(id)) inspect_(cmd, id, *images_[id.index()]);
    ++executed;
    q += 2;
  }
  for (ResourceId o : outputs_) transition(o, all, kTransferSrc, false);
  // A history image's last use is past the last pass (the next frame's), so the loop above never
  // inspects it: here, before it is left readable.
  std::vector<ResourceId> history_inspected;
  for (auto& h : plan.history)
    if (!is_output(h.current) && inspected(h.current)) {
      transition(h.current, all, kTransferSrc, false);
      history_inspected.push_back(h.current);
    }
  if (!history_inspected.empty()) {
    flush();
    for (ResourceId id : history_inspected) inspect_(cmd, id, *images_[id.index()]);
  }
  // Imported images go back to the layout they came in.
  for (ResourceId id : ids(n))
    if (resources_[id.index()].lifetime == Lifetime::imported && !resources_[id.index()].buffer && live_[id.index()] &&
        resources_[id.index()].imported_layout != VK_IMAGE_LAYOUT_UNDEFINED)
      transition(id, all, {resources_[id.index()].imported_layout, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT},
                 false);
  // History images are left readable as the next frame's previous image.
  for (auto& h : plan.history)
    if (!is_output(h.current))
      transition(h.current, all,
                 {VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT},
                 false);
  flush();
  for (ResourceId o : outputs_)
    if (inspected(o)) inspect_(cmd, o, *images_[o.index()]);
  for (auto& h : plan.history) allocator.end_history(h.name, state[h.current.index()][0].layout);
}

std::vector<std::string> FrameGraph::executed_pass_names() const {
  std::vector<std::string> out;
  for (auto& p : passes_)
    if (!p.culled) out.push_back(p.name);
  return out;
}

static const char* use_name(Use u) {
  switch (u) {
    case Use::color_attachment: return "color_attachment";
    case Use::depth_attachment: return "depth_attachment";
    case Use::depth_read_attachment: return "depth_read_attachment";
    case Use::depth_test_sampled: return "depth_test_sampled";
    case Use::sampled: return "sampled";
    case Use::storage_read: return "storage_read";
    case Use::storage_write: return "storage_write";
    case Use::transfer_src: return "transfer_src";
    case Use::transfer_dst: return "transfer_dst";
    case Use::uniform_read: return "uniform_read";
  }
  return "?";
}

static const char* kind_name(PassKind k) {
  switch (k) {
    case PassKind::graphics: return "graphics";
    case PassKind::compute: return "compute";
    case PassKind::transfer: return "transfer";
  }
  return "?";
}

nlohmann::json FrameGraph::describe(const MemoryPlan* plan) const {
  using nlohmann::json;
  auto access = [&](const Access& a) {
    json j = {{"image", resources_[a.id.index()].name}, {"use", use_name(a.use)}};
    if (a.sub.mip || a.sub.mips != VK_REMAINING_MIP_LEVELS || a.sub.layer || a.sub.layers != VK_REMAINING_ARRAY_LAYERS) {
      if (!(a.sub.mip == 0 && a.sub.mips == 1 && a.sub.layer == 0 && a.sub.layers == 1 && resources_[a.id.index()].info.mips == 1 &&
            resources_[a.id.index()].info.layers == 1))
        j["subresource"] = {{"mip", a.sub.mip}, {"mips", a.sub.mips}, {"layer", a.sub.layer}, {"layers", a.sub.layers}};
    }
    return j;
  };
  json passes = json::array();
  for (auto& p : passes_) {
    json reads = json::array(), writes = json::array();
    for (auto& a : p.reads) reads.push_back(access(a));
    for (auto& a : p.writes) {
      json w = access(a);
      w["clear"] = a.clear;
      writes.push_back(w);
    }
    json pj = {{"name", p.name}, {"kind", kind_name(p.kind)}, {"runs", !p.culled}, {"why", p.why}, {"reads", reads}, {"writes", writes}};
    if (p.area) pj["area"] = {p.area->offset.x, p.area->offset.y, p.area->extent.width, p.area->extent.height};
    passes.push_back(pj);
  }
  json images = json::array();
  for (ResourceId i : ids(resources_.size())) {
    const ImageResource& res = resources_[i.index()];
    json r = {{"name", res.name}, {"live", bool(live_[i.index()])}};
    static const char* lifetimes[] = {"transient", "imported", "history"};
    r["lifetime_kind"] = lifetimes[int(res.lifetime)];
    if (res.buffer) {
      r["buffer_bytes"] = res.size;
    } else {
      r["format"] = int(res.format);
      VkExtent2D e = extent(i);
      r["extent"] = {e.width, e.height};
      if (res.info.mips != 1) r["mips"] = res.info.mips;
      if (res.info.layers != 1) r["layers"] = res.info.layers;
      if (res.info.cube) r["cube"] = true;
    }
    if (live_[i.index()]) r["lifetime"] = {lifetime_[i.index()].first, lifetime_[i.index()].last};
    if (plan)
      for (auto& t : plan->images)
        if (t.id == i) r["memory"] = {{"offset", t.offset}, {"bytes", t.block.size}, {"aliases", t.aliases}};
    images.push_back(r);
  }
  json outputs = json::array();
  for (ResourceId o : outputs_) outputs.push_back(resources_[o.index()].name);
  json j = {{"width", width_}, {"height", height_}, {"passes", passes}, {"images", images}, {"outputs", outputs}};
  if (plan) j["memory"] = {{"heap_bytes", plan->heap_bytes}, {"unaliased_bytes", plan->unaliased_bytes}};
  return j;
}

uint32_t FrameGraph::executed_pass_count() const { return uint32_t(executed_pass_names().size()); }

}  // namespace showroom
