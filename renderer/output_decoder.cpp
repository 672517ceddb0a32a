#include "output_decoder.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <glm/gtc/packing.hpp>

#include "passes/passes.h"

namespace showroom {

ReadbackPlan plan_readback(const FrameGraph& g, const std::vector<ResourceId>& sources) {
  ReadbackPlan p;
  // The outputs' size: the frame's, or the full size they were upscaled to (dynamic resolution).
  p.width = sources.empty() ? g.width() : g.extent(sources[0]).width;
  p.height = sources.empty() ? g.height() : g.extent(sources[0]).height;
  for (ResourceId r : sources)
    if (std::find(p.images.begin(), p.images.end(), r) == p.images.end()) p.images.push_back(r);
  for (ResourceId r : p.images) {
    p.offsets.push_back(p.total);
    VkExtent2D e = g.extent(r);
    p.total += VkDeviceSize(e.width) * e.height * vk::format_bytes_per_pixel(g.resource(r).format);
  }
  return p;
}

void record_readback(VkCommandBuffer cmd, const FrameGraph& g, const ReadbackPlan& plan, const vk::Buffer& buffer) {
  for (size_t i = 0; i < plan.images.size(); ++i) {
    VkExtent2D e = g.extent(plan.images[i]);
    VkBufferImageCopy c{};
    c.bufferOffset = plan.offsets[i];
    c.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    c.imageExtent = {e.width, e.height, 1};
    vkCmdCopyImageToBuffer(cmd, g.image(plan.images[i])->handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, buffer.handle(), 1, &c);
  }
}

DecodedOutputs decode_outputs(const FrameGraph& g, const ReadbackPlan& plan, const uint8_t* mapped,
                              const std::vector<Output>& outputs, const std::vector<ResourceId>& sources,
                              ColorEncoding color) {
  DecodedOutputs d;
  size_t n = size_t(plan.width) * plan.height;
  for (size_t i = 0; i < outputs.size(); ++i) {
    size_t k = size_t(std::find(plan.images.begin(), plan.images.end(), sources[i]) - plan.images.begin());
    const uint8_t* src = mapped + plan.offsets[k];
    VkFormat format = g.resource(sources[i]).format;
    if (format == passes::kDisplayFormat && color == ColorEncoding::display)
      d.rgba8.assign(src, src + n * 4);
    else
      d.layers.push_back(convert_output(outputs[i], format, src, n));
  }
  return d;
}

namespace {
float finite(float v) { return std::isfinite(v) ? v : 0.0f; }  // a last guard: the passes write no NaN
}

// One loop per source format.
OutputLayer convert_output(Output o, VkFormat format, const uint8_t* src, size_t n) {
  OutputLayer l{o, channel_names(o), {}};
  const size_t c = l.channels.size();
  l.data.resize(n * c);
  float* d = l.data.data();
  static_assert(passes::kAlbedoFormat == passes::kHdrFormat, "albedo is decoded as the half floats it is stored in");
  switch (format) {
    case passes::kHdrFormat: {  // and albedo, normals
      const uint16_t* s = reinterpret_cast<const uint16_t*>(src);
      for (size_t i = 0; i < n; ++i)
        for (size_t k = 0; k < c; ++k) d[i * c + k] = finite(glm::unpackHalf1x16(s[i * 4 + k]));
      break;
    }
    case passes::kAovVectorFormat:
    case passes::kAovDepthFormat: {
      const float* s = reinterpret_cast<const float*>(src);
      size_t stride = format == passes::kAovDepthFormat ? 1 : 4;
      for (size_t i = 0; i < n; ++i)
        for (size_t k = 0; k < c; ++k) d[i * c + k] = finite(s[i * stride + k]);
      break;
    }
    case passes::kMaterialFormat: {  // x metallic, z roughness
      size_t ch = o == Output::metallic ? 0 : 2;
      for (size_t i = 0; i < n; ++i) d[i] = src[i * 4 + ch] / 255.0f;
      break;
    }
    case passes::kIdsFormat: {  // x node, y material; -1 where nothing was drawn
      const uint32_t* s = reinterpret_cast<const uint32_t*>(src);
      size_t ch = o == Output::node_id ? 0 : 1;
      for (size_t i = 0; i < n; ++i) d[i] = s[i * 2 + ch] == passes::kNoId ? -1.0f : float(s[i * 2 + ch]);
      break;
    }
    default: throw std::logic_error("no conversion for this output's format");
  }
  return l;
}

uint64_t count_nonfinite(VkFormat format, const void* data, size_t texels) {
  uint64_t n = 0;
  switch (format) {
    case VK_FORMAT_R16G16B16A16_SFLOAT: {  // exponent all ones: Inf or NaN
      const uint16_t* h = static_cast<const uint16_t*>(data);
      for (size_t i = 0; i < texels * 4; ++i) n += (h[i] & 0x7C00) == 0x7C00;
      break;
    }
    case VK_FORMAT_R32_SFLOAT:
    case VK_FORMAT_D32_SFLOAT:
    case VK_FORMAT_R32G32B32A32_SFLOAT: {
      const uint32_t* f = static_cast<const uint32_t*>(data);
      size_t c = format == VK_FORMAT_R32G32B32A32_SFLOAT ? 4 : 1;
      for (size_t i = 0; i < texels * c; ++i) n += (f[i] & 0x7F800000u) == 0x7F800000u;
      break;
    }
    default: break;
  }
  return n;
}

}  // namespace showroom
