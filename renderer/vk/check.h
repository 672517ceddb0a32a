#pragma once
#include <stdexcept>
#include <string>
#include <vulkan/vulkan.h>

namespace showroom::vk {
// A Vulkan call that failed: the renderer treats it as a server error, never as bad input.
struct VulkanError : std::runtime_error {
  VkResult result;
  VulkanError(const std::string& what, VkResult r) : std::runtime_error(what), result(r) {}
};
const char* result_name(VkResult r);
}  // namespace showroom::vk

#define VK_CHECK(expr)                                                                               \
  do {                                                                                               \
    VkResult vk_check_result_ = (expr);                                                              \
    if (vk_check_result_ != VK_SUCCESS)                                                              \
      throw ::showroom::vk::VulkanError(std::string(#expr) + " failed: " +                           \
                                            ::showroom::vk::result_name(vk_check_result_),           \
                                        vk_check_result_);                                           \
  } while (0)
