#pragma once
// What every Vulkan compute backend shares: the instance (with the Khronos validation
// layer and its messenger when asked for), the chosen device and its compute queue, one
// command buffer and fence, buffers, uploads through a staging buffer and compute
// pipelines built from the embedded SPIR-V. The pose matcher (vulkan_matcher.cc) and the
// curve matcher (vulkan_curve_matcher.cc) both run on one Context: shared_context()
// opens the device once per process and keeps it while any backend holds it.

#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "engine/match/vulkan/spirv.h"
#include "engine/match/vulkan/vk_check.h"
#include "engine/match/vulkan/vulkan_matcher.h"

namespace s2m::engine::vulkan {

// A buffer with its own allocation. The memory is declared first so the buffer goes first.
struct Buffer {
  vk::UniqueDeviceMemory memory;
  vk::UniqueBuffer buffer;
  vk::DeviceSize size = 0;
  void* mapped = nullptr;  // host-visible buffers stay mapped for their lifetime
};

class Context {
 public:
  // Throws std::runtime_error naming the reason; reasons that mean "this machine has no
  // usable Vulkan" start with "no Vulkan" (tests turn those into skips).
  explicit Context(const VulkanOptions& options);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  const std::string& device_name() const { return device_name_; }
  // A Vulkan implementation on the processor (Mesa's lavapipe), not a GPU.
  bool cpu_device() const { return cpu_device_; }
  const vk::PhysicalDeviceLimits& limits() const { return limits_; }
  vk::Device device() const { return *device_; }

  // One submission at a time: hold this lock from recording the command buffer to
  // reading what the submission wrote. Every function below that records or submits
  // expects the caller to hold it.
  [[nodiscard]] std::unique_lock<std::mutex> lock() const { return std::unique_lock<std::mutex>(mutex_); }
  vk::CommandBuffer cmd() const { return *cmd_; }
  // Submits cmd() and waits for it; a hung or lost device becomes an error after two minutes.
  void submit_and_wait() const;

  // A buffer of `size` bytes (at least 16: Vulkan has no empty buffers) in memory with
  // `required` properties, and `preferred` ones where the device has such a type;
  // host-visible memory comes back mapped.
  Buffer make_buffer(vk::DeviceSize size, vk::BufferUsageFlags usage, vk::MemoryPropertyFlags required,
                     vk::MemoryPropertyFlags preferred) const;
  // Fills `dst` [0, bytes) through a staging buffer, 16 MiB at a time: fill(first_byte,
  // byte_count, out) writes that piece of the contents to `out`. Later submissions'
  // compute shaders see the data. Caller holds lock().
  void upload(const Buffer& dst, vk::DeviceSize bytes, const std::function<void(size_t, size_t, void*)>& fill) const;
  // A compute pipeline running `code`'s main; `spec` (may be null) fills specialisation
  // constant 0 with an int32.
  vk::UniquePipeline make_pipeline(const spirv::Code& code, vk::PipelineLayout layout, const int32_t* spec) const;

 private:
  void create_instance(bool validation);
  void pick_device();
  void create_device();
  uint32_t memory_type(uint32_t allowed, vk::MemoryPropertyFlags required, vk::MemoryPropertyFlags preferred) const;

  // Declared in creation order: members are destroyed in reverse, the instance last.
  vk::UniqueInstance instance_;
  vk::DispatchLoaderDynamic ext_;  // VK_EXT_debug_utils entry points, which the loader does not export
  vk::UniqueHandle<vk::DebugUtilsMessengerEXT, vk::DispatchLoaderDynamic> messenger_;
  vk::PhysicalDevice physical_;
  uint32_t queue_family_ = 0;
  std::string device_name_;
  bool cpu_device_ = false;
  vk::PhysicalDeviceLimits limits_;
  vk::PhysicalDeviceMemoryProperties memory_;
  vk::UniqueDevice device_;
  vk::Queue queue_;
  vk::UniqueCommandPool command_pool_;
  vk::UniqueCommandBuffer cmd_;  // re-recorded by every query and upload
  vk::UniqueFence fence_;
  mutable std::mutex mutex_;
};

// The process's Context for these options: created on first use, shared by every backend
// created while one still holds it (so the pose and curve matchers open one device).
std::shared_ptr<Context> shared_context(const VulkanOptions& options);

// Work items to workgroups: ceil(items / per_group), at least 1, at most max_groups (the
// shaders loop over what one dispatch cannot cover).
uint32_t groups(uint64_t items, uint32_t per_group, uint32_t max_groups);

}  // namespace s2m::engine::vulkan
