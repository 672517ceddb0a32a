#pragma once
// The output decoder: which graph images a frame reads back, the copies that read them, and
// their conversion into what the encoder takes (RGBA8 for display images, float layers for the
// rest). The renderer records the copies; this file knows the formats.
#include <cstdint>
#include <vector>

#include <vulkan/vulkan.h>

#include "core/settings.h"
#include "frame_graph.h"
#include "vk/resources.h"

namespace showroom {

// One requested output as float data: `channels` values per pixel, rows top to bottom.
struct OutputLayer {
  Output output;
  std::vector<std::string> channels;  // EXR channel names (channel_names)
  std::vector<float> data;
};

// Where each distinct output image lands in the host-visible readback buffer.
struct ReadbackPlan {
  std::vector<ResourceId> images;      // distinct, in first-request order
  std::vector<VkDeviceSize> offsets;   // per image
  VkDeviceSize total = 0;
  uint32_t width = 0, height = 0;
};

ReadbackPlan plan_readback(const FrameGraph& g, const std::vector<ResourceId>& sources);
// Copies mip 0 of each planned image into `buffer` (after the graph, in the same command buffer).
void record_readback(VkCommandBuffer cmd, const FrameGraph& g, const ReadbackPlan& plan, const vk::Buffer& buffer);

struct DecodedOutputs {
  std::vector<uint8_t> rgba8;        // the display colour, when one was asked for as display
  std::vector<OutputLayer> layers;   // every other output, in request order
};
// `sources[i]` is the image output `outputs[i]` reads (build_graph's answer).
DecodedOutputs decode_outputs(const FrameGraph& g, const ReadbackPlan& plan, const uint8_t* mapped,
                              const std::vector<Output>& outputs, const std::vector<ResourceId>& sources,
                              ColorEncoding color);

// Converts `n` read-back texels of `format` into the channels of output `o`.
OutputLayer convert_output(Output o, VkFormat format, const uint8_t* src, size_t n);

// NaN and Inf components among `texels` texels of a float format (others: 0).
uint64_t count_nonfinite(VkFormat format, const void* data, size_t texels);

}  // namespace showroom
