// The shared Vulkan setup: instance, validation messenger, device choice, device and
// queue, buffers, uploads and pipelines (moved here from vulkan_matcher.cc so every
// compute backend uses the one copy).

#include "engine/match/vulkan/context.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <map>
#include <stdexcept>
#include <vector>

#include "engine/match/vulkan/gpu_layout.h"

namespace s2m::engine {
namespace vulkan {

std::string vk_failure(const char* call, vk::Result result, const char* file, int line) {
  std::string where = file;
  const size_t cut = where.rfind("engine/match/vulkan/");
  if (cut != std::string::npos) where = where.substr(cut);
  return where + ":" + std::to_string(line) + ": " + call + " returned " + vk::to_string(result);
}

void throw_vk_failure(const char* call, vk::Result result, const char* file, int line) {
  throw std::runtime_error(vk_failure(call, result, file, line));
}

namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";
// Longest wait for one query or upload before the matcher gives up: a hung or lost
// device should become an error, never a frozen program.
constexpr uint64_t kFenceTimeoutNs = 120'000'000'000ull;
// Staging buffer size for the one-time upload: the database goes up in pieces this large.
constexpr vk::DeviceSize kStagingBytes = 16u << 20;

// Validation messages of every matcher created with validation on, process-wide: the
// layer reports some of them (leaks) while the matcher is being destroyed.
struct ValidationLog {
  std::mutex mutex;
  std::vector<std::string> messages;
  std::atomic<size_t> count{0};
};
ValidationLog& validation_log() {
  static ValidationLog log;
  return log;
}

VKAPI_ATTR VkBool32 VKAPI_CALL on_debug_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                VkDebugUtilsMessageTypeFlagsEXT types,
                                                const VkDebugUtilsMessengerCallbackDataEXT* data, void*) {
  const bool error = (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) != 0;
  // The loader's own notes (an ICD that failed to load, a layer manifest it skipped) come
  // as "general" messages: shown, but only the layer's validation and performance
  // findings count against the program.
  const bool counted =
      (types & (VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT)) != 0;
  std::string text = std::string("Vulkan ") + (counted ? "validation " : "loader ") + (error ? "error" : "warning") +
                     ": " + (data && data->pMessage ? data->pMessage : "(no message)");
  ValidationLog& log = validation_log();
  {
    std::lock_guard<std::mutex> lock(log.mutex);
    std::cerr << text << "\n";
    if (counted) {
      log.messages.push_back(std::move(text));
      ++log.count;
    }
  }
  return VK_FALSE;  // never abort the call that triggered it
}

vk::DebugUtilsMessengerCreateInfoEXT messenger_info() {
  return vk::DebugUtilsMessengerCreateInfoEXT(
      {}, vk::DebugUtilsMessageSeverityFlagBitsEXT::eWarning | vk::DebugUtilsMessageSeverityFlagBitsEXT::eError,
      vk::DebugUtilsMessageTypeFlagBitsEXT::eGeneral | vk::DebugUtilsMessageTypeFlagBitsEXT::eValidation |
          vk::DebugUtilsMessageTypeFlagBitsEXT::ePerformance,
      &on_debug_message);
}

std::string version_string(uint32_t v) {
  return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) + "." +
         std::to_string(VK_API_VERSION_PATCH(v));
}

// Lower is preferred: a discrete GPU, then integrated, virtual, and a CPU (lavapipe).
int type_rank(vk::PhysicalDeviceType t) {
  switch (t) {
    case vk::PhysicalDeviceType::eDiscreteGpu: return 0;
    case vk::PhysicalDeviceType::eIntegratedGpu: return 1;
    case vk::PhysicalDeviceType::eVirtualGpu: return 2;
    case vk::PhysicalDeviceType::eCpu: return 3;
    default: return 4;
  }
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

uint32_t groups(uint64_t items, uint32_t per_group, uint32_t max_groups) {
  return static_cast<uint32_t>(std::clamp<uint64_t>((items + per_group - 1) / per_group, 1, max_groups));
}

Context::Context(const VulkanOptions& options) {
  create_instance(options.validation);
  pick_device();
  create_device();
}

Context::~Context() {
  // Every submission waits for its fence, so the device is idle; this only guards one
  // that threw half way. A destructor cannot throw, so its result is not checked.
  if (device_) (void)device_->waitIdle();
}

void Context::create_instance(bool validation) {
  // Errors before a device is chosen mean "no Vulkan here": their messages start with
  // "no Vulkan", which tests/vulkan_test.cc turns into a skip.
  uint32_t loader = 0;
  try {
    loader = S2M_VK(vk::enumerateInstanceVersion());
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(std::string("no Vulkan loader: ") + e.what());
  }
  if (loader < VK_API_VERSION_1_1)
    throw std::runtime_error("no Vulkan 1.1: the Vulkan loader is version " + version_string(loader));

  std::vector<const char*> layers, extensions;
  const std::vector<vk::ExtensionProperties> available = S2M_VK(vk::enumerateInstanceExtensionProperties());
  const auto has_extension = [&](const char* name) {
    return std::any_of(available.begin(), available.end(),
                       [&](const vk::ExtensionProperties& e) { return std::strcmp(e.extensionName, name) == 0; });
  };
  vk::InstanceCreateFlags flags;
  // Portability drivers (MoltenVK) are listed only when asked for.
  if (has_extension(VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME)) {
    extensions.push_back(VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME);
    flags |= vk::InstanceCreateFlagBits::eEnumeratePortabilityKHR;
  }
  if (validation) {
    const std::vector<vk::LayerProperties> installed = S2M_VK(vk::enumerateInstanceLayerProperties());
    const bool found = std::any_of(installed.begin(), installed.end(), [](const vk::LayerProperties& l) {
      return std::strcmp(l.layerName, kValidationLayer) == 0;
    });
    if (!found)
      throw std::runtime_error(std::string("Vulkan validation was asked for, but the layer ") + kValidationLayer +
                               " is not installed (install vulkan-validationlayers, or the Vulkan SDK)");
    if (!has_extension(VK_EXT_DEBUG_UTILS_EXTENSION_NAME))
      throw std::runtime_error(std::string("Vulkan validation was asked for, but the loader lacks ") +
                               VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    layers.push_back(kValidationLayer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  const vk::ApplicationInfo app("sketch2mocap", 1, "sketch2mocap", 1, VK_API_VERSION_1_1);
  vk::InstanceCreateInfo info(flags, &app, layers, extensions);
  // Chained, the messenger also hears vkCreateInstance and vkDestroyInstance.
  const vk::DebugUtilsMessengerCreateInfoEXT chained = messenger_info();
  if (validation) info.pNext = &chained;
  try {
    instance_ = S2M_VK(vk::createInstanceUnique(info));
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(std::string("no Vulkan driver could start: ") + e.what());
  }
  if (validation) {
    ext_.init(*instance_, vkGetInstanceProcAddr);
    messenger_ = S2M_VK(instance_->createDebugUtilsMessengerEXTUnique(messenger_info(), nullptr, ext_));
  }
}

// A Vulkan 1.1 device with a compute queue: the one S2M_VULKAN_DEVICE names (an index
// in the driver's list, or part of the name), else the best by type.
void Context::pick_device() {
  const std::vector<vk::PhysicalDevice> devices = S2M_VK(instance_->enumeratePhysicalDevices());
  if (devices.empty()) throw std::runtime_error("no Vulkan device: the Vulkan driver lists none");
  std::string listing;
  struct Candidate {
    vk::PhysicalDevice device;
    uint32_t family;
    int rank;
    size_t index;
  };
  std::vector<Candidate> usable;
  for (size_t i = 0; i < devices.size(); ++i) {
    const vk::PhysicalDeviceProperties props = devices[i].getProperties();
    const std::vector<vk::QueueFamilyProperties> families = devices[i].getQueueFamilyProperties();
    int64_t family = -1;
    for (size_t f = 0; f < families.size() && family < 0; ++f)
      if (families[f].queueFlags & vk::QueueFlagBits::eCompute) family = static_cast<int64_t>(f);
    listing += (listing.empty() ? "" : ", ") + std::to_string(i) + ": " + props.deviceName.data() + " (Vulkan " +
               version_string(props.apiVersion) + (family < 0 ? ", no compute queue" : "") + ")";
    if (props.apiVersion >= VK_API_VERSION_1_1 && family >= 0)
      usable.push_back({devices[i], static_cast<uint32_t>(family), type_rank(props.deviceType), i});
  }
  const char* wanted = std::getenv("S2M_VULKAN_DEVICE");
  const Candidate* pick = nullptr;
  if (wanted && *wanted) {
    const std::string w = wanted;
    const bool is_index =
        std::all_of(w.begin(), w.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
    for (const Candidate& c : usable) {
      const std::string name = c.device.getProperties().deviceName.data();
      if (is_index ? c.index == std::stoul(w) : lower(name).find(lower(w)) != std::string::npos) {
        pick = &c;
        break;
      }
    }
    if (!pick)
      throw std::runtime_error("S2M_VULKAN_DEVICE=" + w + " names no usable Vulkan device (Vulkan 1.1, compute); " +
                               "devices: " + listing);
  } else {
    for (const Candidate& c : usable)
      if (!pick || c.rank < pick->rank) pick = &c;
    if (!pick) throw std::runtime_error("no Vulkan device with Vulkan 1.1 and a compute queue; devices: " + listing);
  }
  physical_ = pick->device;
  queue_family_ = pick->family;
  const vk::PhysicalDeviceProperties props = physical_.getProperties();
  device_name_ = props.deviceName.data();
  cpu_device_ = props.deviceType == vk::PhysicalDeviceType::eCpu;
  limits_ = props.limits;
  memory_ = physical_.getMemoryProperties();

  // Limits in the user's terms. The shared-memory, workgroup-size and push-constant
  // needs are within the minimums Vulkan guarantees; checked anyway, to name a broken driver.
  if (limits_.maxComputeSharedMemorySize < kTopKChunk * sizeof(GpuKey) ||
      limits_.maxComputeWorkGroupInvocations < kTopKGroup || limits_.maxComputeWorkGroupSize[0] < kTopKGroup ||
      limits_.maxPushConstantsSize < sizeof(GpuPass) || limits_.maxUniformBufferRange < sizeof(GpuQuery))
    throw std::runtime_error("the Vulkan device " + device_name_ + " reports limits below the Vulkan minimums");
}

void Context::create_device() {
  const float priority = 1.0f;
  const vk::DeviceQueueCreateInfo queue_info({}, queue_family_, 1, &priority);
  const vk::DeviceCreateInfo info({}, queue_info);
  device_ = S2M_VK(physical_.createDeviceUnique(info));
  queue_ = device_->getQueue(queue_family_, 0);
  command_pool_ = S2M_VK(device_->createCommandPoolUnique(
      vk::CommandPoolCreateInfo(vk::CommandPoolCreateFlagBits::eResetCommandBuffer, queue_family_)));
  std::vector<vk::UniqueCommandBuffer> cmds = S2M_VK(device_->allocateCommandBuffersUnique(
      vk::CommandBufferAllocateInfo(*command_pool_, vk::CommandBufferLevel::ePrimary, 1)));
  cmd_ = std::move(cmds.front());
  fence_ = S2M_VK(device_->createFenceUnique(vk::FenceCreateInfo()));
}

uint32_t Context::memory_type(uint32_t allowed, vk::MemoryPropertyFlags required,
                              vk::MemoryPropertyFlags preferred) const {
  for (const vk::MemoryPropertyFlags want : {required | preferred, required})
    for (uint32_t i = 0; i < memory_.memoryTypeCount; ++i)
      if ((allowed & (1u << i)) && (memory_.memoryTypes[i].propertyFlags & want) == want) return i;
  throw std::runtime_error("the Vulkan device " + device_name_ + " has no memory type with " + vk::to_string(required) +
                           " for a buffer");
}

Buffer Context::make_buffer(vk::DeviceSize size, vk::BufferUsageFlags usage, vk::MemoryPropertyFlags required,
                            vk::MemoryPropertyFlags preferred) const {
  Buffer b;
  b.size = std::max<vk::DeviceSize>(size, 16);  // Vulkan has no empty buffers
  b.buffer = S2M_VK(device_->createBufferUnique(vk::BufferCreateInfo({}, b.size, usage)));
  const vk::MemoryRequirements req = device_->getBufferMemoryRequirements(*b.buffer);
  b.memory = S2M_VK(device_->allocateMemoryUnique(
      vk::MemoryAllocateInfo(req.size, memory_type(req.memoryTypeBits, required, preferred))));
  S2M_VK(device_->bindBufferMemory(*b.buffer, *b.memory, 0));
  if (required & vk::MemoryPropertyFlagBits::eHostVisible)
    b.mapped = S2M_VK(device_->mapMemory(*b.memory, 0, VK_WHOLE_SIZE));
  return b;
}

// Fills `dst` [0, bytes) through a staging buffer, kStagingBytes at a time:
// fill(first_byte, byte_count, out) writes that piece of the contents to `out`.
void Context::upload(const Buffer& dst, vk::DeviceSize bytes,
                     const std::function<void(size_t, size_t, void*)>& fill) const {
  if (bytes == 0) return;
  const vk::DeviceSize piece = std::min(bytes, kStagingBytes);
  const Buffer staging =
      make_buffer(piece, vk::BufferUsageFlagBits::eTransferSrc,
                  vk::MemoryPropertyFlagBits::eHostVisible | vk::MemoryPropertyFlagBits::eHostCoherent, {});
  for (vk::DeviceSize at = 0; at < bytes; at += piece) {
    const vk::DeviceSize n = std::min(piece, bytes - at);
    fill(static_cast<size_t>(at), static_cast<size_t>(n), staging.mapped);
    S2M_VK(cmd_->reset());
    S2M_VK(cmd_->begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit)));
    cmd_->copyBuffer(*staging.buffer, *dst.buffer, vk::BufferCopy(0, at, n));
    // Queries submitted later read these buffers in their shaders: make the copy
    // visible to them (a barrier reaches commands later in submission order).
    cmd_->pipelineBarrier(vk::PipelineStageFlagBits::eTransfer, vk::PipelineStageFlagBits::eComputeShader, {},
                          vk::MemoryBarrier(vk::AccessFlagBits::eTransferWrite, vk::AccessFlagBits::eShaderRead), {},
                          {});
    S2M_VK(cmd_->end());
    submit_and_wait();  // the staging buffer is refilled next round
  }
}

void Context::submit_and_wait() const {
  S2M_VK(device_->resetFences(*fence_));
  const vk::CommandBuffer cmd = *cmd_;
  S2M_VK(queue_.submit(vk::SubmitInfo({}, {}, cmd), *fence_));
  S2M_VK(device_->waitForFences(*fence_, VK_TRUE, kFenceTimeoutNs));
}

vk::UniquePipeline Context::make_pipeline(const spirv::Code& code, vk::PipelineLayout layout,
                                          const int32_t* spec) const {
  const vk::UniqueShaderModule module =
      S2M_VK(device_->createShaderModuleUnique(vk::ShaderModuleCreateInfo({}, code.bytes, code.words)));
  const vk::SpecializationMapEntry entry(0, 0, sizeof(int32_t));
  const vk::SpecializationInfo specialization(1, &entry, sizeof(int32_t), spec);
  const vk::PipelineShaderStageCreateInfo stage({}, vk::ShaderStageFlagBits::eCompute, *module, "main",
                                                spec ? &specialization : nullptr);
  return S2M_VK(device_->createComputePipelineUnique(nullptr, vk::ComputePipelineCreateInfo({}, stage, layout)));
}

std::shared_ptr<Context> shared_context(const VulkanOptions& options) {
  static std::mutex mutex;
  static std::map<bool, std::weak_ptr<Context>> open;  // by options.validation
  std::lock_guard<std::mutex> lock(mutex);
  std::weak_ptr<Context>& slot = open[options.validation];
  if (std::shared_ptr<Context> c = slot.lock()) return c;
  auto c = std::make_shared<Context>(options);
  slot = c;
  return c;
}

}  // namespace vulkan

size_t vulkan_validation_message_count() { return vulkan::validation_log().count.load(); }

}  // namespace s2m::engine
