#pragma once
#include <atomic>
#include <cstdint>
#include <string>
#include <vulkan/vulkan.h>

#include "vk/check.h"

namespace showroom::vk {

struct ContextOptions {
  std::string device_name;  // substring of the device name; empty: prefer a discrete, then integrated GPU
  bool validation = false;  // enable VK_LAYER_KHRONOS_validation and count its messages
  // A file the pipeline cache is read from at start and written back to at the end, so that a
  // later process skips compiling the pipelines this one compiled (the tests share one in the
  // build tree). Empty: SHOWROOM_PIPELINE_CACHE if set, else a cache for this process alone.
  std::string pipeline_cache;
};

// Instance, physical device choice and one graphics+compute queue. Headless: no surface.
class Context {
 public:
  explicit Context(const ContextOptions& options);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physical() const { return physical_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return queue_family_; }
  const VkPhysicalDeviceProperties& properties() const { return properties_; }
  std::string device_name() const { return properties_.deviceName; }
  std::string device_type() const;
  float timestamp_period_ns() const { return properties_.limits.timestampPeriod; }
  bool timestamps_supported() const { return timestamp_valid_bits_ > 0; }
  bool validation_enabled() const { return validation_; }
  // Validation messages of severity warning or error seen so far; tests require zero.
  uint64_t validation_messages() const { return validation_messages_.load(); }

  uint32_t memory_type(uint32_t type_bits, VkMemoryPropertyFlags props) const;
  // Every pipeline is created through it (vk/pipeline.h).
  VkPipelineCache pipeline_cache() const { return pipeline_cache_; }
  // What the cache file held at start that this device could use (0: none, or not for it).
  size_t pipeline_cache_loaded_bytes() const { return pipeline_cache_loaded_; }

 private:
  void create(const ContextOptions& options);
  void create_pipeline_cache(const std::string& path);
  void save_pipeline_cache() const;
  void destroy();
  static VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                       VkDebugUtilsMessageTypeFlagsEXT types,
                                                       const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                       void* user);
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkPipelineCache pipeline_cache_ = VK_NULL_HANDLE;
  std::string pipeline_cache_path_;
  size_t pipeline_cache_loaded_ = 0;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queue_family_ = 0;
  uint32_t timestamp_valid_bits_ = 0;
  VkPhysicalDeviceProperties properties_{};
  VkPhysicalDeviceMemoryProperties memory_{};
  bool validation_ = false;
  std::atomic<uint64_t> validation_messages_{0};
};

}  // namespace showroom::vk
