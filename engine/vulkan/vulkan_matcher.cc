// The Vulkan compute backend. Per query, one command buffer:
//
//   update query block -> pose_match (one invocation per snapshot: keys, cams)
//     -> [clip_best (one workgroup per clip)] -> topk passes (each keeps the best
//     `keep` of every 2048-key chunk) -> final topk pass (writes k results)
//
// and only the k results come back to the host. The snapshot bone vectors and the clip
// ranges are uploaded once, at construction, through a staging buffer.

#include "engine/vulkan/vulkan_matcher.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <iostream>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/pose_math.h"
#include "engine/vulkan/gpu_layout.h"
#include "engine/vulkan/spirv.h"
#include "engine/vulkan/vk_check.h"

namespace s2m::engine {
namespace vulkan {

std::string vk_failure(const char* call, vk::Result result, const char* file, int line) {
  std::string where = file;
  const size_t cut = where.rfind("engine/vulkan/");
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

uint32_t groups(uint64_t items, uint32_t per_group, uint32_t max_groups) {
  return static_cast<uint32_t>(std::clamp<uint64_t>((items + per_group - 1) / per_group, 1, max_groups));
}

uint32_t next_pow2(uint32_t v) {
  uint32_t p = 1;
  while (p < v) p <<= 1;
  return p;
}

// A buffer with its own allocation. The memory is declared first so the buffer goes first.
struct Buffer {
  vk::UniqueDeviceMemory memory;
  vk::UniqueBuffer buffer;
  vk::DeviceSize size = 0;
  void* mapped = nullptr;  // host-visible buffers stay mapped for their lifetime
};

// The query block for one sketch and search, built the way the CPU kernel's grid_trig()
// builds its tables, so the shader multiplies the very same floats.
GpuQuery make_gpu_query(const PreparedSketch& p, const CameraSearch& s, uint32_t snapshots) {
  GpuQuery q{};
  for (int c = 0; c < 4; ++c) {
    for (int b = 0; b < kBones; ++b) {
      q.bone[c * kBones + b][0] = p.dir[c][b].x;
      q.bone[c * kBones + b][1] = p.dir[c][b].y;
      q.bone[c * kBones + b][2] = p.weight[c][b];
    }
    q.angle_scale[c] = 1.0f / (p.weight_sum[c] * static_cast<float>(M_PI));
  }
  const float lo = s.pitch_min * static_cast<float>(M_PI / 180.0), hi = s.pitch_max * static_cast<float>(M_PI / 180.0);
  for (int i = 0; i < 5; ++i) {
    const float yaw = grid_yaw(s, 0, i, 0), pitch = grid_pitch(s, 0, i, 0);
    q.yaw0[i][0] = yaw, q.yaw0[i][1] = std::cos(yaw), q.yaw0[i][2] = std::sin(yaw);
    q.pitch0[i][0] = pitch, q.pitch0[i][1] = std::cos(pitch), q.pitch0[i][2] = std::sin(pitch);
  }
  for (int it = 1; it < s.iterations; ++it) {
    const GridStep st = grid_step(s, it);
    for (int i = 0; i < 5; ++i) {
      const float dyaw = (i - 2) * st.yaw_step, dpitch = (i - 2) * st.pitch_step;
      float* y = q.dyaw[it * 5 + i];
      float* t = q.dpitch[it * 5 + i];
      y[0] = dyaw, y[1] = std::cos(dyaw), y[2] = std::sin(dyaw);
      t[0] = dpitch, t[1] = std::cos(dpitch), t[2] = std::sin(dpitch);
    }
  }
  q.pitch_range[0] = lo, q.pitch_range[1] = hi;
  q.pitch_trig[0] = std::cos(lo), q.pitch_trig[1] = std::sin(lo), q.pitch_trig[2] = std::cos(hi),
  q.pitch_trig[3] = std::sin(hi);
  q.params[0] = p.cost == Cost::kVector ? kGpuCostVector : kGpuCostAngle;
  q.params[1] = std::max(s.iterations, 0);
  q.params[2] = static_cast<int32_t>(snapshots);
  return q;
}

class VulkanMatcher final : public Matcher {
 public:
  VulkanMatcher(const core::SnapshotDb& db, size_t clip_count, const VulkanOptions& options) : db_(db) {
    const std::vector<GpuClipRange> ranges = clip_ranges(db, clip_count);
    snapshots_ = static_cast<uint32_t>(db.size());
    clip_candidates_ = static_cast<uint32_t>(ranges.size());
    create_instance(options.validation);
    pick_device();
    create_device();
    create_buffers(ranges);
    create_pipelines();
  }

  ~VulkanMatcher() override {
    // Every query waits for its fence, so the device is idle; this only guards a query
    // that threw half way. A destructor cannot throw, so its result is not checked.
    if (device_) (void)device_->waitIdle();
  }

  std::string name() const override { return "vulkan (" + device_name_ + ")"; }

  MatchResults match(const Sketch2D& sketch, int k, const MatchOptions& options) const override {
    if (k > kMaxResults)
      throw std::invalid_argument("the Vulkan matcher returns at most " + std::to_string(kMaxResults) +
                                  " results (asked for " + std::to_string(k) + ")");
    if (options.search.iterations > kMaxSearchIterations)
      throw std::invalid_argument("the Vulkan matcher searches at most " + std::to_string(kMaxSearchIterations) +
                                  " camera iterations (asked for " + std::to_string(options.search.iterations) + ")");
    const PreparedSketch prepared = prepare_sketch(sketch, options.cost);
    MatchResults r;
    r.resize(static_cast<size_t>(std::max(k, 0)));
    const uint32_t candidates = options.per_clip ? clip_candidates_ : snapshots_;
    if (k <= 0 || candidates == 0) return r;
    const GpuQuery query = make_gpu_query(prepared, options.search, snapshots_);

    std::lock_guard<std::mutex> lock(mutex_);
    record_query(query, static_cast<uint32_t>(k), options.per_clip);
    submit_and_wait();
    std::vector<GpuResult> out(static_cast<size_t>(k));
    std::memcpy(out.data(), results_.mapped, out.size() * sizeof(GpuResult));
    for (size_t i = 0; i < out.size(); ++i) {
      const GpuResult& g = out[i];
      if (g.snapshot < 0) break;  // padding from here on
      r.snapshot[i] = g.snapshot;
      r.score[i] = g.score;
      r.yaw[i] = yaw_degrees(g.yaw);
      r.pitch[i] = g.pitch * static_cast<float>(180.0 / M_PI);
      r.swapped[i] = static_cast<uint8_t>(g.combo);
    }
    return r;
  }

 private:
  // The snapshot range of every clip that has snapshots, in clip order. The shaders rely
  // on a clip's snapshots being contiguous, as core::ClipInfo::first_snapshot promises.
  static std::vector<GpuClipRange> clip_ranges(const core::SnapshotDb& db, size_t clip_count) {
    if (db.size() > static_cast<size_t>(INT32_MAX - 1))
      throw std::invalid_argument("the Vulkan matcher holds at most " + std::to_string(INT32_MAX - 1) +
                                  " snapshots (the database has " + std::to_string(db.size()) + ")");
    if (db.positions.size() != db.size() * core::kJoints * 3)
      throw std::invalid_argument("the snapshot database has " + std::to_string(db.positions.size()) +
                                  " position values for " + std::to_string(db.size()) + " snapshots");
    std::vector<int64_t> first(clip_count, -1), count(clip_count, 0);
    for (size_t s = 0; s < db.size(); ++s) {
      const int32_t c = db.clip[s];
      if (c < 0 || static_cast<size_t>(c) >= clip_count)
        throw std::invalid_argument("snapshot " + std::to_string(s) + " belongs to clip " + std::to_string(c) +
                                    ", but the database has " + std::to_string(clip_count) + " clips");
      const size_t ci = static_cast<size_t>(c);
      if (first[ci] < 0)
        first[ci] = static_cast<int64_t>(s);
      else if (static_cast<int64_t>(s) != first[ci] + count[ci])
        throw std::invalid_argument("the snapshots of clip " + std::to_string(c) + " are not contiguous (snapshot " +
                                    std::to_string(s) + ")");
      ++count[ci];
    }
    std::vector<GpuClipRange> ranges;
    for (size_t c = 0; c < clip_count; ++c)
      if (count[c] > 0) ranges.push_back({static_cast<uint32_t>(first[c]), static_cast<uint32_t>(count[c])});
    return ranges;
  }

  void create_instance(bool validation) {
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
  void pick_device() {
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
    limits_ = props.limits;
    memory_ = physical_.getMemoryProperties();

    // Limits in the user's terms. The shared-memory, workgroup-size and push-constant
    // needs are within the minimums Vulkan guarantees; checked anyway, to name a broken driver.
    if (limits_.maxComputeSharedMemorySize < kTopKChunk * sizeof(GpuKey) ||
        limits_.maxComputeWorkGroupInvocations < kTopKGroup || limits_.maxComputeWorkGroupSize[0] < kTopKGroup ||
        limits_.maxPushConstantsSize < sizeof(GpuPass) || limits_.maxUniformBufferRange < sizeof(GpuQuery))
      throw std::runtime_error("the Vulkan device " + device_name_ + " reports limits below the Vulkan minimums");
    const uint64_t bone_bytes = uint64_t{snapshots_} * kBones * 3 * sizeof(float);
    if (bone_bytes > limits_.maxStorageBufferRange) {
      const uint64_t most = limits_.maxStorageBufferRange / (kBones * 3 * sizeof(float));
      throw std::runtime_error("the Vulkan matcher holds at most " + std::to_string(most) + " snapshots on " +
                               device_name_ + " (the database has " + std::to_string(snapshots_) + ")");
    }
  }

  void create_device() {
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

  uint32_t memory_type(uint32_t allowed, vk::MemoryPropertyFlags required, vk::MemoryPropertyFlags preferred) const {
    for (const vk::MemoryPropertyFlags want : {required | preferred, required})
      for (uint32_t i = 0; i < memory_.memoryTypeCount; ++i)
        if ((allowed & (1u << i)) && (memory_.memoryTypes[i].propertyFlags & want) == want) return i;
    throw std::runtime_error("the Vulkan device " + device_name_ + " has no memory type with " +
                             vk::to_string(required) + " for a buffer");
  }

  Buffer make_buffer(vk::DeviceSize size, vk::BufferUsageFlags usage, vk::MemoryPropertyFlags required,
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
  void upload(const Buffer& dst, vk::DeviceSize bytes, const std::function<void(size_t, size_t, void*)>& fill) const {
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

  void create_buffers(const std::vector<GpuClipRange>& ranges) {
    using Usage = vk::BufferUsageFlagBits;
    using Mem = vk::MemoryPropertyFlagBits;
    const uint64_t n = snapshots_;
    // Keys: [0, N) per snapshot, [N, N + clips) per-clip bests, then two ping-pong regions
    // for the top-k passes, each as large as the first pass's output can be.
    const uint64_t scratch = (std::max<uint64_t>(n, clip_candidates_) + kTopKChunk - 1) / kTopKChunk * kMaxResults;
    region_a_ = static_cast<uint32_t>(n + clip_candidates_);
    region_b_ = static_cast<uint32_t>(region_a_ + scratch);
    const uint64_t key_bytes = (region_b_ + scratch) * sizeof(GpuKey);
    if (key_bytes > limits_.maxStorageBufferRange)
      throw std::runtime_error("the Vulkan matcher holds at most " +
                               std::to_string(limits_.maxStorageBufferRange / (4 * sizeof(GpuKey))) + " snapshots on " +
                               device_name_ + " (the database has " + std::to_string(n) + ")");

    const vk::DeviceSize bone_bytes = n * kBones * 3 * sizeof(float);
    bones_ = make_buffer(bone_bytes, Usage::eStorageBuffer | Usage::eTransferDst, {}, Mem::eDeviceLocal);
    clips_ = make_buffer(ranges.size() * sizeof(GpuClipRange), Usage::eStorageBuffer | Usage::eTransferDst, {},
                         Mem::eDeviceLocal);
    keys_ = make_buffer(key_bytes, Usage::eStorageBuffer, {}, Mem::eDeviceLocal);
    cams_ = make_buffer(n * sizeof(GpuCamera), Usage::eStorageBuffer, {}, Mem::eDeviceLocal);
    query_ = make_buffer(sizeof(GpuQuery), Usage::eUniformBuffer | Usage::eTransferDst, {}, Mem::eDeviceLocal);
    results_ = make_buffer(kMaxResults * sizeof(GpuResult), Usage::eStorageBuffer,
                           Mem::eHostVisible | Mem::eHostCoherent, Mem::eHostCached);

    // Bone vectors, [(bone * 3 + axis) * N + snapshot]: neighbouring invocations read
    // neighbouring floats. The same subtraction as the CPU backend's blocks.
    const float* pos = db_.positions.data();
    upload(bones_, bone_bytes, [&](size_t first, size_t bytes, void* out) {
      float* dst = static_cast<float*>(out);
      for (size_t e = first / sizeof(float), end = (first + bytes) / sizeof(float); e < end; ++e) {
        const size_t row = e / n, s = e % n;
        const int b = static_cast<int>(row / 3), axis = static_cast<int>(row % 3);
        const float* p = pos + s * core::kJoints * 3;
        *dst++ = p[kBoneJoint[b] * 3 + axis] - p[kBoneParent[b] * 3 + axis];
      }
    });
    upload(clips_, ranges.size() * sizeof(GpuClipRange), [&](size_t first, size_t bytes, void* out) {
      std::memcpy(out, reinterpret_cast<const char*>(ranges.data()) + first, bytes);
    });
  }

  void create_pipelines() {
    std::vector<vk::DescriptorSetLayoutBinding> bindings;
    bindings.emplace_back(0, vk::DescriptorType::eUniformBuffer, 1, vk::ShaderStageFlagBits::eCompute);
    for (uint32_t b = 1; b <= 5; ++b)
      bindings.emplace_back(b, vk::DescriptorType::eStorageBuffer, 1, vk::ShaderStageFlagBits::eCompute);
    set_layout_ = S2M_VK(device_->createDescriptorSetLayoutUnique(vk::DescriptorSetLayoutCreateInfo({}, bindings)));
    const vk::PushConstantRange push(vk::ShaderStageFlagBits::eCompute, 0, sizeof(GpuPass));
    pipeline_layout_ =
        S2M_VK(device_->createPipelineLayoutUnique(vk::PipelineLayoutCreateInfo({}, *set_layout_, push)));

    const std::vector<vk::DescriptorPoolSize> sizes = {{vk::DescriptorType::eUniformBuffer, 1},
                                                       {vk::DescriptorType::eStorageBuffer, 5}};
    descriptor_pool_ = S2M_VK(device_->createDescriptorPoolUnique(vk::DescriptorPoolCreateInfo({}, 1, sizes)));
    set_ =
        S2M_VK(device_->allocateDescriptorSets(vk::DescriptorSetAllocateInfo(*descriptor_pool_, *set_layout_))).front();
    const Buffer* buffers[6] = {&query_, &bones_, &keys_, &cams_, &clips_, &results_};
    std::vector<vk::DescriptorBufferInfo> infos;
    for (const Buffer* b : buffers) infos.emplace_back(*b->buffer, 0, VK_WHOLE_SIZE);
    std::vector<vk::WriteDescriptorSet> writes;
    for (uint32_t b = 0; b < 6; ++b) writes.emplace_back(set_, b, 0, 1, bindings[b].descriptorType, nullptr, &infos[b]);
    device_->updateDescriptorSets(writes, {});

    // `cost` fills pose_match.comp's specialisation constant kCost (constant_id 0).
    const auto make = [&](const spirv::Code& code, const int32_t* cost) {
      const vk::UniqueShaderModule module =
          S2M_VK(device_->createShaderModuleUnique(vk::ShaderModuleCreateInfo({}, code.bytes, code.words)));
      const vk::SpecializationMapEntry entry(0, 0, sizeof(int32_t));
      const vk::SpecializationInfo specialization(1, &entry, sizeof(int32_t), cost);
      const vk::PipelineShaderStageCreateInfo stage({}, vk::ShaderStageFlagBits::eCompute, *module, "main",
                                                    cost ? &specialization : nullptr);
      return S2M_VK(
          device_->createComputePipelineUnique(nullptr, vk::ComputePipelineCreateInfo({}, stage, *pipeline_layout_)));
    };
    score_vector_pipeline_ = make(spirv::kPoseMatchSpirv, &kGpuCostVector);
    score_angle_pipeline_ = make(spirv::kPoseMatchSpirv, &kGpuCostAngle);
    clip_pipeline_ = make(spirv::kClipBestSpirv, nullptr);
    topk_pipeline_ = make(spirv::kTopkSpirv, nullptr);
  }

  // One memory barrier from compute-shader writes to the next pass's shader reads and
  // writes (writes: the top-k ping-pong reuses a region the pass before last read).
  void compute_barrier() const {
    cmd_->pipelineBarrier(vk::PipelineStageFlagBits::eComputeShader, vk::PipelineStageFlagBits::eComputeShader, {},
                          vk::MemoryBarrier(vk::AccessFlagBits::eShaderWrite,
                                            vk::AccessFlagBits::eShaderRead | vk::AccessFlagBits::eShaderWrite),
                          {}, {});
  }

  void record_query(const GpuQuery& query, uint32_t k, bool per_clip) const {
    const vk::CommandBuffer cmd = *cmd_;
    const uint32_t max_groups = limits_.maxComputeWorkGroupCount[0];
    S2M_VK(cmd.reset());
    S2M_VK(cmd.begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit)));
    // The previous query's passes wrote keys, cams and results and read the query block:
    // this query's writes to them come after (write-after-write and write-after-read
    // across submissions; a barrier's first scope covers earlier submissions).
    cmd.pipelineBarrier(vk::PipelineStageFlagBits::eComputeShader,
                        vk::PipelineStageFlagBits::eTransfer | vk::PipelineStageFlagBits::eComputeShader, {},
                        vk::MemoryBarrier(vk::AccessFlagBits::eShaderWrite, vk::AccessFlagBits::eTransferWrite |
                                                                                vk::AccessFlagBits::eShaderRead |
                                                                                vk::AccessFlagBits::eShaderWrite),
                        {}, {});
    cmd.updateBuffer(*query_.buffer, 0, sizeof(GpuQuery), &query);
    // The scoring pass reads the query block the transfer just wrote.
    cmd.pipelineBarrier(vk::PipelineStageFlagBits::eTransfer, vk::PipelineStageFlagBits::eComputeShader, {},
                        vk::MemoryBarrier(vk::AccessFlagBits::eTransferWrite, vk::AccessFlagBits::eUniformRead), {},
                        {});
    cmd.bindDescriptorSets(vk::PipelineBindPoint::eCompute, *pipeline_layout_, 0, set_, {});
    cmd.bindPipeline(vk::PipelineBindPoint::eCompute,
                     query.params[0] == kGpuCostVector ? *score_vector_pipeline_ : *score_angle_pipeline_);
    cmd.dispatch(groups(snapshots_, kScoreGroup, max_groups), 1, 1);
    // Every snapshot's key and camera are written before the next pass reads them.
    compute_barrier();

    uint32_t in = 0, count = snapshots_;
    if (per_clip) {
      GpuPass pass{};
      pass.in_count = clip_candidates_;
      pass.out_offset = snapshots_;
      cmd.bindPipeline(vk::PipelineBindPoint::eCompute, *clip_pipeline_);
      cmd.pushConstants(*pipeline_layout_, vk::ShaderStageFlagBits::eCompute, 0, sizeof(pass), &pass);
      cmd.dispatch(std::min(clip_candidates_, max_groups), 1, 1);
      // The per-clip bests are written before the top-k reads them.
      compute_barrier();
      in = snapshots_, count = clip_candidates_;
    }

    cmd.bindPipeline(vk::PipelineBindPoint::eCompute, *topk_pipeline_);
    const uint32_t keep = next_pow2(k);
    uint32_t out = region_a_;
    // Each pass keeps `keep` (<= half a chunk) of every chunk, so the count at least
    // halves; whichever chunk is short is the last, so the kept keys stay contiguous.
    while (count > kTopKChunk) {
      GpuPass pass{};
      pass.in_offset = in, pass.in_count = count, pass.out_offset = out, pass.keep = keep, pass.chunk = kTopKChunk;
      cmd.pushConstants(*pipeline_layout_, vk::ShaderStageFlagBits::eCompute, 0, sizeof(pass), &pass);
      const uint32_t chunks = (count + kTopKChunk - 1) / kTopKChunk;
      cmd.dispatch(std::min(chunks, max_groups), 1, 1);
      // This pass's survivors are written before the next pass sorts them, and the next
      // pass writes the region this one read only after reading it.
      compute_barrier();
      count = (chunks - 1) * keep + std::min(keep, count - (chunks - 1) * kTopKChunk);
      in = out;
      out = out == region_a_ ? region_b_ : region_a_;
    }
    GpuPass pass{};
    pass.in_offset = in, pass.in_count = count, pass.keep = keep, pass.chunk = std::max(next_pow2(count), 2u);
    pass.final_k = k, pass.is_final = 1;
    cmd.pushConstants(*pipeline_layout_, vk::ShaderStageFlagBits::eCompute, 0, sizeof(pass), &pass);
    cmd.dispatch(1, 1, 1);
    // The host reads the results after the fence: make the shader writes visible to it.
    cmd.pipelineBarrier(vk::PipelineStageFlagBits::eComputeShader, vk::PipelineStageFlagBits::eHost, {},
                        vk::MemoryBarrier(vk::AccessFlagBits::eShaderWrite, vk::AccessFlagBits::eHostRead), {}, {});
    S2M_VK(cmd.end());
  }

  void submit_and_wait() const {
    S2M_VK(device_->resetFences(*fence_));
    const vk::CommandBuffer cmd = *cmd_;
    S2M_VK(queue_.submit(vk::SubmitInfo({}, {}, cmd), *fence_));
    S2M_VK(device_->waitForFences(*fence_, VK_TRUE, kFenceTimeoutNs));
  }

  const core::SnapshotDb& db_;
  uint32_t snapshots_ = 0;
  uint32_t clip_candidates_ = 0;          // clips with at least one snapshot
  uint32_t region_a_ = 0, region_b_ = 0;  // first key of each top-k ping-pong region

  // Declared in creation order: members are destroyed in reverse, the instance last.
  vk::UniqueInstance instance_;
  vk::DispatchLoaderDynamic ext_;  // VK_EXT_debug_utils entry points, which the loader does not export
  vk::UniqueHandle<vk::DebugUtilsMessengerEXT, vk::DispatchLoaderDynamic> messenger_;
  vk::PhysicalDevice physical_;
  uint32_t queue_family_ = 0;
  std::string device_name_;
  vk::PhysicalDeviceLimits limits_;
  vk::PhysicalDeviceMemoryProperties memory_;
  vk::UniqueDevice device_;
  vk::Queue queue_;
  vk::UniqueCommandPool command_pool_;
  vk::UniqueCommandBuffer cmd_;  // re-recorded by every query and upload
  vk::UniqueFence fence_;
  Buffer bones_, clips_, keys_, cams_, query_, results_;
  vk::UniqueDescriptorSetLayout set_layout_;
  vk::UniquePipelineLayout pipeline_layout_;
  vk::UniqueDescriptorPool descriptor_pool_;
  vk::DescriptorSet set_;                                            // freed with its pool
  vk::UniquePipeline score_vector_pipeline_, score_angle_pipeline_;  // pose_match, one per cost
  vk::UniquePipeline clip_pipeline_, topk_pipeline_;
  mutable std::mutex mutex_;  // one query at a time: they share the command buffer and buffers
};

}  // namespace
}  // namespace vulkan

std::unique_ptr<Matcher> make_vulkan_matcher(const core::SnapshotDb& db, size_t clip_count,
                                             const VulkanOptions& options) {
  return std::make_unique<vulkan::VulkanMatcher>(db, clip_count, options);
}

size_t vulkan_validation_message_count() { return vulkan::validation_log().count.load(); }

}  // namespace s2m::engine
