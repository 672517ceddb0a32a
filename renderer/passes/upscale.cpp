// Dynamic resolution (Filament's DynamicResolutionOptions, Unreal's screen percentage): a frame
// rendered at a fraction of its size is brought to the full size on the GPU before readback, by
// one vkCmdBlitImage per output. Colour is filtered bilinearly (in linear light: the display
// image is sRGB-encoded, and a blit between sRGB images filters decoded values); depth, ids and
// the other AOVs take the nearest texel, since a mean of two depths or two ids is neither.
#include "passes/passes.h"

namespace showroom::passes {

ResourceId add_upscale(FrameGraph& g, ResourceId src, uint32_t width, uint32_t height, bool bilinear) {
  const std::string name = "upscale." + g.resource(src).name;  // copied: create_image grows the list
  ImageInfo info;
  info.format = g.resource(src).format;
  info.size = SizeClass::absolute;
  info.width = width;
  info.height = height;
  ResourceId out = g.create_image(name, info);
  g.add_pass(
      name,
      [&](PassBuilder& b) {
        b.read(src, Use::transfer_src);
        b.write(out, Use::transfer_dst);
      },
      [src, out, bilinear](VkCommandBuffer cmd, const PassResources& res) {
        const vk::Image& s = res.image(src);
        const vk::Image& d = res.image(out);
        VkImageBlit blit{};
        blit.srcSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        blit.srcOffsets[1] = {int32_t(s.width()), int32_t(s.height()), 1};
        blit.dstSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        blit.dstOffsets[1] = {int32_t(d.width()), int32_t(d.height()), 1};
        vkCmdBlitImage(cmd, s.handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, d.handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1,
                       &blit, bilinear ? VK_FILTER_LINEAR : VK_FILTER_NEAREST);
      },
      PassKind::transfer);
  return out;
}

}  // namespace showroom::passes
