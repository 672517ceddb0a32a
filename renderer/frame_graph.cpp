#include "frame_graph.h"

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include "vk/resources.h"

namespace showroom {

namespace {
bool reads(const PassNode& p, ResourceId id) {
  return std::any_of(p.reads.begin(), p.reads.end(), [&](auto& r) { return r.first == id; });
}
}  // namespace

ResourceId FrameGraph::create_image(std::string name, VkFormat format) {
  resources_.push_back({std::move(name), format});
  return ResourceId(resources_.size() - 1);
}

void FrameGraph::add_pass(std::string name, const std::function<void(PassBuilder&)>& setup, ExecuteFn execute) {
  PassNode node;
  node.name = std::move(name);
  PassBuilder b(node);
  setup(b);
  node.execute = std::move(execute);
  for (auto& [id, use] : node.reads)
    if (id >= resources_.size()) throw std::logic_error("pass " + node.name + " reads an unknown resource");
  for (auto& a : node.writes)
    if (a.id >= resources_.size()) throw std::logic_error("pass " + node.name + " writes an unknown resource");
  passes_.push_back(std::move(node));
}

void FrameGraph::add_output(ResourceId id) {
  if (std::find(outputs_.begin(), outputs_.end(), id) == outputs_.end()) outputs_.push_back(id);
}

void FrameGraph::compile() {
  // Walk the passes backwards with the set of images still needed. A pass runs when it writes
  // one of them; then its reads are needed before it, and its writes (unless it also reads or
  // loads them) are satisfied by it.
  std::vector<bool> needed(resources_.size(), false);
  live_.assign(resources_.size(), false);
  for (ResourceId o : outputs_) needed[o] = live_[o] = true;
  for (auto it = passes_.rbegin(); it != passes_.rend(); ++it) {
    PassNode& p = *it;
    std::string feeds;
    for (auto& a : p.writes)
      if (needed[a.id]) feeds += (feeds.empty() ? "" : ", ") + resources_[a.id].name;
    if (feeds.empty()) {
      p.culled = true;
      std::string w;
      for (auto& a : p.writes) w += (w.empty() ? "" : ", ") + resources_[a.id].name;
      p.why = "culled: nothing requested needs " + (w.empty() ? std::string("its output") : w);
      continue;
    }
    p.culled = false;
    p.why = "runs: writes " + feeds;
    for (auto& a : p.writes) {
      if (!reads(p, a.id) && a.clear) needed[a.id] = false;
      live_[a.id] = true;
    }
    for (auto& [id, use] : p.reads) needed[id] = live_[id] = true;
  }
  // Whatever is still needed before the first pass is read (or loaded) but never produced:
  // a declaration error in the renderer, not a user error.
  for (size_t i = 0; i < resources_.size(); ++i)
    if (needed[i]) throw std::logic_error("resource " + resources_[i].name + " is read but no running pass writes it");
  // Lifetimes over the executed passes; outputs stay alive to the end for the readback.
  lifetime_.assign(resources_.size(), MemoryBlock{0, 1, UINT32_MAX, 0});
  uint32_t index = 0;
  auto touch = [&](ResourceId id) {
    lifetime_[id].first = std::min(lifetime_[id].first, index);
    lifetime_[id].last = std::max(lifetime_[id].last, index);
  };
  for (auto& p : passes_) {
    if (p.culled) continue;
    for (auto& [id, use] : p.reads) touch(id);
    for (auto& a : p.writes) touch(a.id);
    ++index;
  }
  for (ResourceId o : outputs_) lifetime_[o].last = index;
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
    k << t.desc.width << 'x' << t.desc.height << ':' << t.desc.format << ':' << t.desc.usage << '@' << t.offset << ';';
  return k.str();
}

MemoryPlan FrameGraph::plan_memory(const vk::Context& ctx) const {
  if (!compiled_) throw std::logic_error("plan_memory before compile");
  MemoryPlan plan;
  std::vector<MemoryBlock> blocks;
  for (ResourceId i = 0; i < resources_.size(); ++i) {
    if (!live_[i]) continue;
    TransientImage t;
    t.id = i;
    t.desc.width = width_;
    t.desc.height = height_;
    t.desc.format = resources_[i].format;
    t.desc.usage = usage_of(i);
    VkMemoryRequirements req = vk::image_memory_requirements(ctx, t.desc);
    t.block = lifetime_[i];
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

bool FrameGraph::is_output(ResourceId id) const {
  return std::find(outputs_.begin(), outputs_.end(), id) != outputs_.end();
}

VkImageUsageFlags FrameGraph::usage_of(ResourceId id) const {
  VkImageUsageFlags u = 0;
  for (auto& p : passes_) {
    if (p.culled) continue;
    for (auto& [rid, use] : p.reads)
      if (rid == id)
        u |= use == Use::depth_read_attachment ? VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT
             : use == Use::color_attachment    ? VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT
                                               : VK_IMAGE_USAGE_SAMPLED_BIT;
    for (auto& a : p.writes)
      if (a.id == id)
        u |= a.use == Use::depth_attachment ? VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT : VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT;
  }
  if (std::find(outputs_.begin(), outputs_.end(), id) != outputs_.end() || inspected(id)) u |= VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  return u;
}

bool FrameGraph::inspected(ResourceId id) const {
  if (!inspect_ || !compiled_ || !live_[id]) return false;
  switch (resources_[id].format) {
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
};

State state_for(Use use) {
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
    case Use::sampled:
      return {VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT,
              VK_ACCESS_2_SHADER_SAMPLED_READ_BIT};
  }
  return {};
}

bool writes(VkAccessFlags2 a) {
  return a & (VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT |
              VK_ACCESS_2_TRANSFER_WRITE_BIT | VK_ACCESS_2_SHADER_WRITE_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT);
}

class Views : public PassResources {
 public:
  explicit Views(const std::vector<const vk::Image*>& images) : images_(images) {}
  VkImageView view(ResourceId id) const override {
    if (id >= images_.size() || !images_[id]) throw std::logic_error("pass asked for an image it did not declare");
    return images_[id]->view();
  }

 private:
  const std::vector<const vk::Image*>& images_;
};
}  // namespace

void FrameGraph::execute(const MemoryPlan& plan, VkCommandBuffer cmd, ImageAllocator& allocator, VkQueryPool queries,
                         uint32_t first_query) {
  if (!compiled_) throw std::logic_error("execute before compile");
  std::vector<const vk::Image*> acquired = allocator.acquire(plan);
  images_.assign(resources_.size(), nullptr);
  transient_bytes_ = plan.heap_bytes;
  unaliased_bytes_ = plan.unaliased_bytes;
  std::vector<State> state(resources_.size());
  for (size_t i = 0; i < plan.images.size(); ++i) {
    images_[plan.images[i].id] = acquired[i];
    // An image that takes over memory an earlier one used must wait for that one's accesses.
    if (plan.images[i].aliases)
      state[plan.images[i].id] = {VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_WRITE_BIT};
  }
  std::vector<VkImageMemoryBarrier2> barriers;
  auto transition = [&](ResourceId id, const State& want, bool discard) {
    State& cur = state[id];
    if (cur.layout == want.layout && !writes(cur.access) && !writes(want.access)) {
      cur.stage |= want.stage;
      cur.access |= want.access;
      return;
    }
    VkImageMemoryBarrier2 b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
    b.srcStageMask = cur.stage == VK_PIPELINE_STAGE_2_NONE ? VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT : cur.stage;
    b.srcAccessMask = cur.access;
    b.dstStageMask = want.stage;
    b.dstAccessMask = want.access;
    b.oldLayout = discard ? VK_IMAGE_LAYOUT_UNDEFINED : cur.layout;
    b.newLayout = want.layout;
    b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.image = images_[id]->handle();
    b.subresourceRange = {images_[id]->aspect(), 0, 1, 0, 1};
    barriers.push_back(b);
    cur = want;
  };
  auto flush = [&] {
    if (barriers.empty()) return;
    VkDependencyInfo di{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
    di.imageMemoryBarrierCount = uint32_t(barriers.size());
    di.pImageMemoryBarriers = barriers.data();
    vkCmdPipelineBarrier2(cmd, &di);
    barriers.clear();
  };

  Views views(images_);
  uint32_t q = first_query;
  uint32_t executed = 0;  // index among the executed passes, as lifetimes count them
  const State kTransferSrc{VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT};
  for (auto& p : passes_) {
    if (p.culled) continue;
    for (auto& [id, use] : p.reads) transition(id, state_for(use), false);
    for (auto& a : p.writes) {
      transition(a.id, state_for(a.use), a.clear && !reads(p, a.id));
    }
    flush();
    if (queries) vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT, queries, q);

    std::vector<VkRenderingAttachmentInfo> colors;
    VkRenderingAttachmentInfo depth{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
    bool has_depth = false;
    for (auto& a : p.writes) {
      VkRenderingAttachmentInfo ai{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
      ai.imageView = images_[a.id]->view();
      ai.imageLayout = state[a.id].layout;
      ai.loadOp = a.clear ? VK_ATTACHMENT_LOAD_OP_CLEAR : VK_ATTACHMENT_LOAD_OP_LOAD;
      ai.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
      ai.clearValue = a.clear_value;
      if (a.use == Use::depth_attachment) depth = ai, has_depth = true;
      else colors.push_back(ai);
    }
    for (auto& [id, use] : p.reads) {
      if (use != Use::depth_read_attachment) continue;
      depth.imageView = images_[id]->view();
      depth.imageLayout = VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL;
      depth.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
      depth.storeOp = VK_ATTACHMENT_STORE_OP_NONE;
      has_depth = true;
    }
    VkRenderingInfo ri{VK_STRUCTURE_TYPE_RENDERING_INFO};
    ri.renderArea = area_;
    ri.layerCount = 1;
    ri.colorAttachmentCount = uint32_t(colors.size());
    ri.pColorAttachments = colors.data();
    ri.pDepthAttachment = has_depth ? &depth : nullptr;
    vkCmdBeginRendering(cmd, &ri);
    VkViewport vp{0, 0, float(width_), float(height_), 0.0f, 1.0f};
    VkRect2D sc{{0, 0}, {width_, height_}};
    vkCmdSetViewport(cmd, 0, 1, &vp);
    vkCmdSetScissor(cmd, 0, 1, &sc);
    p.execute(cmd, views);
    vkCmdEndRendering(cmd);
    if (queries) vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT, queries, q + 1);
    // Images whose last use this was, before another may take their memory.
    bool any = false;
    for (ResourceId id = 0; id < resources_.size(); ++id)
      if (inspected(id) && lifetime_[id].last == executed && !is_output(id)) {
        transition(id, kTransferSrc, false);
        any = true;
      }
    flush();
    if (any)
      for (ResourceId id = 0; id < resources_.size(); ++id)
        if (inspected(id) && lifetime_[id].last == executed && !is_output(id)) inspect_(cmd, id, *images_[id]);
    ++executed;
    q += 2;
  }
  for (ResourceId o : outputs_) transition(o, kTransferSrc, false);
  flush();
  for (ResourceId o : outputs_)
    if (inspected(o)) inspect_(cmd, o, *images_[o]);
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
    case Use::sampled: return "sampled";
  }
  return "?";
}

nlohmann::json FrameGraph::describe(const MemoryPlan* plan) const {
  using nlohmann::json;
  json passes = json::array();
  for (auto& p : passes_) {
    json reads = json::array(), writes = json::array();
    for (auto& [id, use] : p.reads) reads.push_back({{"image", resources_[id].name}, {"use", use_name(use)}});
    for (auto& a : p.writes)
      writes.push_back({{"image", resources_[a.id].name}, {"use", use_name(a.use)}, {"clear", a.clear}});
    passes.push_back({{"name", p.name}, {"runs", !p.culled}, {"why", p.why}, {"reads", reads}, {"writes", writes}});
  }
  json images = json::array();
  for (ResourceId i = 0; i < resources_.size(); ++i) {
    json r = {{"name", resources_[i].name}, {"format", int(resources_[i].format)}, {"live", bool(live_[i])}};
    if (live_[i]) r["lifetime"] = {lifetime_[i].first, lifetime_[i].last};
    if (plan)
      for (auto& t : plan->images)
        if (t.id == i) r["memory"] = {{"offset", t.offset}, {"bytes", t.block.size}, {"aliases", t.aliases}};
    images.push_back(r);
  }
  json outputs = json::array();
  for (ResourceId o : outputs_) outputs.push_back(resources_[o].name);
  json j = {{"width", width_}, {"height", height_}, {"passes", passes}, {"images", images}, {"outputs", outputs}};
  if (plan) j["memory"] = {{"heap_bytes", plan->heap_bytes}, {"unaliased_bytes", plan->unaliased_bytes}};
  return j;
}

uint32_t FrameGraph::executed_pass_count() const { return uint32_t(executed_pass_names().size()); }

}  // namespace showroom
