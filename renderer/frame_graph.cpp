#include "frame_graph.h"

#include <algorithm>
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
  compiled_ = true;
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
  if (std::find(outputs_.begin(), outputs_.end(), id) != outputs_.end()) u |= VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  return u;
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
              VK_ACCESS_2_TRANSFER_WRITE_BIT | VK_ACCESS_2_SHADER_WRITE_BIT);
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

void FrameGraph::execute(const vk::Context&, VkCommandBuffer cmd, ImageAllocator& allocator, VkQueryPool queries,
                         uint32_t first_query) {
  if (!compiled_) compile();
  images_.assign(resources_.size(), nullptr);
  transient_bytes_ = 0;
  for (ResourceId i = 0; i < resources_.size(); ++i) {
    if (!live_[i]) continue;
    images_[i] = &allocator.acquire(resources_[i], width_, height_, usage_of(i));
    transient_bytes_ += images_[i]->memory_size();
  }
  std::vector<State> state(resources_.size());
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
    ri.renderArea = {{0, 0}, {width_, height_}};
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
    q += 2;
  }
  for (ResourceId o : outputs_)
    transition(o, {VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT}, false);
  flush();
}

std::vector<std::string> FrameGraph::executed_pass_names() const {
  std::vector<std::string> out;
  for (auto& p : passes_)
    if (!p.culled) out.push_back(p.name);
  return out;
}

uint32_t FrameGraph::executed_pass_count() const { return uint32_t(executed_pass_names().size()); }

}  // namespace showroom
