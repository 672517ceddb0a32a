#pragma once
// The descriptor bindings a SPIR-V module declares, read from its decorations and types: so that
// a pass's declared inputs and its shader's bindings are one truth, checked when the pass is made.
#include <cstdint>
#include <string>
#include <vector>
#include <vulkan/vulkan.h>

namespace showroom::vk {

struct SpirvBinding {
  uint32_t set = 0, binding = 0;
  VkDescriptorType type = VK_DESCRIPTOR_TYPE_MAX_ENUM;
  std::string name;
};

// Every descriptor binding of the module: combined image samplers, storage images, uniform and
// storage buffers (other kinds are reported as VK_DESCRIPTOR_TYPE_MAX_ENUM).
std::vector<SpirvBinding> reflect_bindings(const uint32_t* words, size_t word_count);
std::vector<SpirvBinding> reflect_bindings(const char* shader_name);  // a compiled-in shader

// Throws std::logic_error naming the shader when its bindings of `set` are not `expected`, in
// binding order 0..n-1.
void check_bindings(const char* shader_name, uint32_t set, const std::vector<VkDescriptorType>& expected);

}  // namespace showroom::vk
