#include "vk/spirv_reflect.h"

#include <map>
#include <stdexcept>

#include "shader_registry.h"

namespace showroom::vk {

namespace {
// SPIR-V opcodes and enums we read (SPIR-V 1.6 specification, 3.x).
enum : uint32_t {
  OpName = 5,
  OpTypeImage = 25,
  OpTypeSampledImage = 27,
  OpTypeArray = 28,
  OpTypeRuntimeArray = 29,
  OpTypeStruct = 30,
  OpTypePointer = 32,
  OpVariable = 59,
  OpDecorate = 71,
  DecorationBlock = 2,
  DecorationBufferBlock = 3,
  DecorationBinding = 33,
  DecorationDescriptorSet = 34,
  StorageUniformConstant = 0,
  StorageUniform = 2,
  StorageStorageBuffer = 12,
};

std::string literal_string(const uint32_t* w, size_t count) {
  std::string s;
  for (size_t i = 0; i < count; ++i)
    for (int b = 0; b < 4; ++b) {
      char c = char((w[i] >> (8 * b)) & 0xFF);
      if (!c) return s;
      s += c;
    }
  return s;
}
}  // namespace

std::vector<SpirvBinding> reflect_bindings(const uint32_t* words, size_t count) {
  if (count < 5 || words[0] != 0x07230203u) throw std::logic_error("not a SPIR-V module");
  std::map<uint32_t, uint32_t> set, binding, pointee, storage;
  std::map<uint32_t, uint32_t> opcode_of, element_of, image_sampled;
  std::map<uint32_t, bool> block, buffer_block;
  std::map<uint32_t, std::string> names;
  std::vector<uint32_t> variables;
  for (size_t i = 5; i < count;) {
    uint32_t op = words[i] & 0xFFFF, len = words[i] >> 16;
    if (len == 0 || i + len > count) throw std::logic_error("malformed SPIR-V");
    const uint32_t* w = words + i;
    switch (op) {
      case OpName: names[w[1]] = literal_string(w + 2, len - 2); break;
      case OpDecorate:
        if (w[2] == DecorationBinding) binding[w[1]] = w[3];
        else if (w[2] == DecorationDescriptorSet) set[w[1]] = w[3];
        else if (w[2] == DecorationBlock) block[w[1]] = true;
        else if (w[2] == DecorationBufferBlock) buffer_block[w[1]] = true;
        break;
      case OpTypeImage: opcode_of[w[1]] = op, image_sampled[w[1]] = w[7]; break;  // 1: sampled, 2: storage
      case OpTypeSampledImage:
      case OpTypeStruct: opcode_of[w[1]] = op; break;
      case OpTypeArray:
      case OpTypeRuntimeArray: opcode_of[w[1]] = op, element_of[w[1]] = w[2]; break;
      case OpTypePointer: opcode_of[w[1]] = op, pointee[w[1]] = w[3], storage[w[1]] = w[2]; break;
      case OpVariable: variables.push_back(w[2]), pointee[w[2]] = w[1], storage[w[2]] = w[3]; break;
      default: break;
    }
    i += len;
  }
  std::vector<SpirvBinding> out;
  for (uint32_t v : variables) {
    if (!binding.count(v)) continue;
    SpirvBinding b{set.count(v) ? set[v] : 0, binding[v], VK_DESCRIPTOR_TYPE_MAX_ENUM, names[v]};
    uint32_t type = pointee[pointee[v]];  // variable -> pointer type -> pointee
    while (opcode_of[type] == OpTypeArray || opcode_of[type] == OpTypeRuntimeArray) type = element_of[type];
    uint32_t sc = storage[v];
    if (opcode_of[type] == OpTypeSampledImage) b.type = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
    else if (opcode_of[type] == OpTypeImage) b.type = image_sampled[type] == 2 ? VK_DESCRIPTOR_TYPE_STORAGE_IMAGE : VK_DESCRIPTOR_TYPE_SAMPLED_IMAGE;
    else if (sc == StorageStorageBuffer || (sc == StorageUniform && buffer_block[type])) b.type = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    else if (sc == StorageUniform && block[type]) b.type = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;
    out.push_back(b);
  }
  return out;
}

std::vector<SpirvBinding> reflect_bindings(const char* shader_name) {
  const shaders::Spirv* s = shaders::find(shader_name);
  if (!s) throw std::logic_error(std::string("shader not compiled in: ") + shader_name);
  return reflect_bindings(s->words, s->word_count);
}

void check_bindings(const char* shader_name, uint32_t set, const std::vector<VkDescriptorType>& expected) {
  std::vector<VkDescriptorType> found(expected.size(), VK_DESCRIPTOR_TYPE_MAX_ENUM);
  for (auto& b : reflect_bindings(shader_name)) {
    if (b.set != set) continue;
    if (b.binding >= expected.size())
      throw std::logic_error(std::string(shader_name) + " binds set " + std::to_string(set) + " binding " +
                             std::to_string(b.binding) + " (" + b.name + "), which its pass does not declare");
    found[b.binding] = b.type;
  }
  for (size_t i = 0; i < expected.size(); ++i)
    if (found[i] != expected[i])
      throw std::logic_error(std::string(shader_name) + ": set " + std::to_string(set) + " binding " + std::to_string(i) +
                             " is declared as descriptor type " + std::to_string(int(expected[i])) + " by its pass but is " +
                             (found[i] == VK_DESCRIPTOR_TYPE_MAX_ENUM ? std::string("absent or unknown") : "type " + std::to_string(int(found[i]))) +
                             " in the shader");
}

}  // namespace showroom::vk
