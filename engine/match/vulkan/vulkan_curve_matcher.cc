// The Vulkan backend of trajectory matching. Per query, one command buffer:
//
//   update query block -> curve_match (one workgroup per window, one invocation per
//   candidate sub-window) -> hits[window] read by the host
//
// The host writes the windows (clip, joint, samples, camera: 48 bytes each) into a
// host-visible buffer; the tracks, every joint of every clip at 30 samples per second,
// are uploaded once at construction through a staging buffer.

#include "engine/match/vulkan/vulkan_curve_matcher.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/match/vulkan/context.h"
#include "engine/match/vulkan/curve_layout.h"
#include "engine/match/vulkan/spirv.h"
#include "engine/match/vulkan/vk_check.h"

namespace s2m::engine {
namespace vulkan {

namespace {

class VulkanCurveMatcher final : public CurveMatcher {
 public:
  VulkanCurveMatcher(const JointTracks& tracks, std::shared_ptr<Context> context)
      : tracks_(tracks), ctx_(std::move(context)) {
    const uint64_t elements = static_cast<uint64_t>(tracks.total) * core::kJoints;
    if (elements > UINT32_MAX)
      throw std::invalid_argument("the Vulkan curve matcher holds at most " +
                                  std::to_string(UINT32_MAX / core::kJoints) + " track samples (the database has " +
                                  std::to_string(tracks.total) + ")");
    const uint64_t bytes = elements * 3 * sizeof(float);
    if (bytes > ctx_->limits().maxStorageBufferRange)
      throw std::runtime_error("the Vulkan curve matcher holds at most " +
                               std::to_string(ctx_->limits().maxStorageBufferRange / (core::kJoints * 12)) +
                               " track samples on " + ctx_->device_name() + " (the database has " +
                               std::to_string(tracks.total) + ")");
    using Usage = vk::BufferUsageFlagBits;
    using Mem = vk::MemoryPropertyFlagBits;
    const auto lock = ctx_->lock();
    tracks_buffer_ = ctx_->make_buffer(bytes, Usage::eStorageBuffer | Usage::eTransferDst, {}, Mem::eDeviceLocal);
    const float* src = tracks.positions.data();
    ctx_->upload(tracks_buffer_, bytes, [&](size_t first, size_t n, void* out) {
      std::memcpy(out, reinterpret_cast<const char*>(src) + first, n);
    });
    query_ =
        ctx_->make_buffer(sizeof(GpuCurveQuery), Usage::eUniformBuffer | Usage::eTransferDst, {}, Mem::eDeviceLocal);
    create_pipeline();
    reserve(std::max<size_t>(tracks.count.size(), 1));
  }

  std::string name() const override { return "vulkan (" + ctx_->device_name() + ")"; }

  std::vector<TrajectoryHit> match(const CurveCode& drawn, std::span<const TrajectoryWindow> windows,
                                   std::span<const int32_t> lengths) const override {
    for (size_t i = 0; i < windows.size(); ++i) check_window(tracks_, windows[i], i);
    if (lengths.size() > static_cast<size_t>(kMaxSubWindowLengths))
      throw std::invalid_argument("the Vulkan curve matcher searches at most " + std::to_string(kMaxSubWindowLengths) +
                                  " sub-window lengths (asked for " + std::to_string(lengths.size()) + ")");
    std::vector<TrajectoryHit> hits(windows.size());
    if (!drawn.valid || windows.empty() || lengths.empty()) return hits;

    GpuCurveQuery query{};
    for (int w = 0; w < kCodeWords; ++w) query.code[w] = drawn.code[w];
    for (int i = 0; i < kCurveSteps; ++i) query.curvature[i / 4][i % 4] = drawn.curvature[i];
    query.axis[0] = drawn.axis.x, query.axis[1] = drawn.axis.y;
    query.limits[0] = kFlat, query.limits[1] = kCurvatureScale, query.limits[2] = kMinPath;
    query.counts[0] = static_cast<int32_t>(windows.size());
    query.counts[1] = static_cast<int32_t>(lengths.size());
    query.counts[2] = kMinAgreeSteps;
    query.counts[3] = kSmoothPasses;
    for (size_t i = 0; i < lengths.size(); ++i) query.lengths[i / 4][i % 4] = lengths[i];

    const auto lock = ctx_->lock();
    reserve(windows.size());
    auto* out = static_cast<GpuCurveWindow*>(windows_.mapped);
    for (size_t i = 0; i < windows.size(); ++i) {
      const TrajectoryWindow& w = windows[i];
      GpuCurveWindow g{};
      g.first = static_cast<uint32_t>(static_cast<int64_t>(w.joint) * tracks_.total +
                                      tracks_.first[static_cast<size_t>(w.clip)] + w.first);
      g.count = static_cast<uint32_t>(w.count);
      g.anchor = w.anchor;
      g.ex[0] = w.camera.ex.x, g.ex[1] = w.camera.ex.y, g.ex[2] = w.camera.ex.z;
      g.ey[0] = w.camera.ey.x, g.ey[1] = w.camera.ey.y, g.ey[2] = w.camera.ey.z;
      out[i] = g;
    }
    record(query, static_cast<uint32_t>(windows.size()));
    ctx_->submit_and_wait();
    const auto* in = static_cast<const GpuCurveHit*>(hits_.mapped);
    for (size_t i = 0; i < windows.size(); ++i) hits[i] = {in[i].score, in[i].start, in[i].length};
    return hits;
  }

 private:
  void create_pipeline() {
    const vk::Device device = ctx_->device();
    std::vector<vk::DescriptorSetLayoutBinding> bindings;
    bindings.emplace_back(0, vk::DescriptorType::eUniformBuffer, 1, vk::ShaderStageFlagBits::eCompute);
    for (uint32_t b = 1; b <= 3; ++b)
      bindings.emplace_back(b, vk::DescriptorType::eStorageBuffer, 1, vk::ShaderStageFlagBits::eCompute);
    set_layout_ = S2M_VK(device.createDescriptorSetLayoutUnique(vk::DescriptorSetLayoutCreateInfo({}, bindings)));
    pipeline_layout_ = S2M_VK(device.createPipelineLayoutUnique(vk::PipelineLayoutCreateInfo({}, *set_layout_)));
    const std::vector<vk::DescriptorPoolSize> sizes = {{vk::DescriptorType::eUniformBuffer, 1},
                                                       {vk::DescriptorType::eStorageBuffer, 3}};
    descriptor_pool_ = S2M_VK(device.createDescriptorPoolUnique(vk::DescriptorPoolCreateInfo({}, 1, sizes)));
    set_ =
        S2M_VK(device.allocateDescriptorSets(vk::DescriptorSetAllocateInfo(*descriptor_pool_, *set_layout_))).front();
    pipeline_ = ctx_->make_pipeline(spirv::kCurveMatchSpirv, *pipeline_layout_, nullptr);
  }

  // Room for `windows` windows and hits; the descriptor set is rewritten when they grow
  // (no submission is in flight: the caller holds the context's lock).
  void reserve(size_t windows) const {
    if (windows <= capacity_) return;
    using Mem = vk::MemoryPropertyFlagBits;
    windows_ = ctx_->make_buffer(windows * sizeof(GpuCurveWindow), vk::BufferUsageFlagBits::eStorageBuffer,
                                 Mem::eHostVisible | Mem::eHostCoherent, {});
    hits_ = ctx_->make_buffer(windows * sizeof(GpuCurveHit), vk::BufferUsageFlagBits::eStorageBuffer,
                              Mem::eHostVisible | Mem::eHostCoherent, Mem::eHostCached);
    capacity_ = windows;
    const Buffer* buffers[4] = {&query_, &tracks_buffer_, &windows_, &hits_};
    std::vector<vk::DescriptorBufferInfo> infos;
    for (const Buffer* b : buffers) infos.emplace_back(*b->buffer, 0, VK_WHOLE_SIZE);
    std::vector<vk::WriteDescriptorSet> writes;
    for (uint32_t b = 0; b < 4; ++b)
      writes.emplace_back(set_, b, 0, 1,
                          b == 0 ? vk::DescriptorType::eUniformBuffer : vk::DescriptorType::eStorageBuffer, nullptr,
                          &infos[b]);
    ctx_->device().updateDescriptorSets(writes, {});
  }

  void record(const GpuCurveQuery& query, uint32_t windows) const {
    const vk::CommandBuffer cmd = ctx_->cmd();
    S2M_VK(cmd.reset());
    S2M_VK(cmd.begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit)));
    // The previous query read the query block and wrote the hits: this one's writes to
    // them come after (a barrier's first scope covers earlier submissions). The host's
    // writes to the windows are made visible by the submission itself.
    cmd.pipelineBarrier(vk::PipelineStageFlagBits::eComputeShader,
                        vk::PipelineStageFlagBits::eTransfer | vk::PipelineStageFlagBits::eComputeShader, {},
                        vk::MemoryBarrier(vk::AccessFlagBits::eShaderWrite,
                                          vk::AccessFlagBits::eTransferWrite | vk::AccessFlagBits::eShaderWrite),
                        {}, {});
    cmd.updateBuffer(*query_.buffer, 0, sizeof(GpuCurveQuery), &query);
    // The shader reads the query block the transfer just wrote.
    cmd.pipelineBarrier(vk::PipelineStageFlagBits::eTransfer, vk::PipelineStageFlagBits::eComputeShader, {},
                        vk::MemoryBarrier(vk::AccessFlagBits::eTransferWrite, vk::AccessFlagBits::eUniformRead), {},
                        {});
    cmd.bindDescriptorSets(vk::PipelineBindPoint::eCompute, *pipeline_layout_, 0, set_, {});
    cmd.bindPipeline(vk::PipelineBindPoint::eCompute, *pipeline_);
    cmd.dispatch(std::min(windows, ctx_->limits().maxComputeWorkGroupCount[0]), 1, 1);
    // The host reads the hits after the fence: make the shader writes visible to it.
    cmd.pipelineBarrier(vk::PipelineStageFlagBits::eComputeShader, vk::PipelineStageFlagBits::eHost, {},
                        vk::MemoryBarrier(vk::AccessFlagBits::eShaderWrite, vk::AccessFlagBits::eHostRead), {}, {});
    S2M_VK(cmd.end());
  }

  const JointTracks& tracks_;
  // Declared first, so the buffers and pipeline below go before the device they live on.
  std::shared_ptr<Context> ctx_;
  Buffer tracks_buffer_, query_;
  mutable Buffer windows_, hits_;  // host-visible, grown by reserve()
  mutable size_t capacity_ = 0;
  vk::UniqueDescriptorSetLayout set_layout_;
  vk::UniquePipelineLayout pipeline_layout_;
  vk::UniqueDescriptorPool descriptor_pool_;
  vk::DescriptorSet set_;  // freed with its pool
  vk::UniquePipeline pipeline_;
};

}  // namespace
}  // namespace vulkan

std::unique_ptr<CurveMatcher> make_vulkan_curve_matcher(const JointTracks& tracks, const VulkanOptions& options) {
  return std::make_unique<vulkan::VulkanCurveMatcher>(tracks, vulkan::shared_context(options));
}

}  // namespace s2m::engine
