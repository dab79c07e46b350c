// The Vulkan compute backend. Per query, one command buffer:
//
//   update query block -> pose_match (one invocation per snapshot: keys, cams)
//     -> [clip_best (one workgroup per clip)] -> topk passes (each keeps the best
//     `keep` of every 2048-key chunk) -> final topk pass (writes k results)
//
// and only the k results come back to the host (score_all instead copies every
// snapshot's key and camera back). The snapshot bone vectors and the clip ranges are
// uploaded once, at construction, through a staging buffer. The instance, device and
// command buffer are the process's shared vulkan::Context (context.h).

#include "engine/match/vulkan/vulkan_matcher.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/match/pose_math.h"
#include "engine/match/scored.h"
#include "engine/match/vulkan/context.h"
#include "engine/match/vulkan/gpu_layout.h"
#include "engine/match/vulkan/spirv.h"
#include "engine/match/vulkan/vk_check.h"

namespace s2m::engine {
namespace vulkan {

namespace {

uint32_t next_pow2(uint32_t v) {
  uint32_t p = 1;
  while (p < v) p <<= 1;
  return p;
}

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
  const float lo = s.pitch_min, hi = s.pitch_max;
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
  q.params[0] = p.cost == Cost::kPoints ? kGpuCostPoints : kGpuCostAngle;
  q.params[1] = std::max(s.iterations, 0);
  q.params[2] = static_cast<int32_t>(snapshots);
  return q;
}

class VulkanMatcher final : public Matcher {
 public:
  VulkanMatcher(const core::SnapshotDb& db, size_t clip_count, std::shared_ptr<Context> context)
      : db_(db), clip_count_(clip_count), ctx_(std::move(context)), limits_(ctx_->limits()) {
    const std::vector<GpuClipRange> ranges = clip_ranges(db, clip_count);
    snapshots_ = static_cast<uint32_t>(db.size());
    clip_candidates_ = static_cast<uint32_t>(ranges.size());
    check_limits();
    const auto lock = ctx_->lock();
    create_buffers(ranges);
    create_pipelines();
  }

  std::string name() const override { return "vulkan (" + ctx_->device_name() + ")"; }

  MatchResults match(const Sketch2D& sketch, int k, const MatchOptions& options) const override {
    if (k > kMaxResults)
      throw std::invalid_argument("the Vulkan matcher returns at most " + std::to_string(kMaxResults) +
                                  " results (asked for " + std::to_string(k) + ")");
    if (options.search.iterations > kMaxSearchIterations)
      throw std::invalid_argument("the Vulkan matcher searches at most " + std::to_string(kMaxSearchIterations) +
                                  " camera iterations (asked for " + std::to_string(options.search.iterations) + ")");
    // Clips left out: selected on the CPU from the GPU's whole scoring pass (a mask on the
    // GPU would need the clip table there; the scoring is the same either way).
    if (options.excluded_clips)
      return select_top_k(score_all(sketch, options), db_, clip_count_, k, options.per_clip, options.excluded_clips);
    const PreparedSketch prepared = prepare_sketch(sketch, options.cost);
    MatchResults r;
    r.resize(static_cast<size_t>(std::max(k, 0)));
    const uint32_t candidates = options.per_clip ? clip_candidates_ : snapshots_;
    if (k <= 0 || candidates == 0) return r;
    const GpuQuery query = make_gpu_query(prepared, options.search, snapshots_);

    const auto lock = ctx_->lock();
    record_query(query, static_cast<uint32_t>(k), options.per_clip);
    ctx_->submit_and_wait();
    std::vector<GpuResult> out(static_cast<size_t>(k));
    std::memcpy(out.data(), results_.mapped, out.size() * sizeof(GpuResult));
    for (size_t i = 0; i < out.size(); ++i) {
      const GpuResult& g = out[i];
      if (g.snapshot < 0) break;  // padding from here on
      r.snapshot[i] = g.snapshot;
      r.score[i] = g.score;
      r.yaw[i] = wrap_yaw(g.yaw);
      r.pitch[i] = g.pitch;
      r.labelling[i] = static_cast<uint8_t>(g.labelling);
    }
    return r;
  }

  ScoredSnapshots score_all(const Sketch2D& sketch, const MatchOptions& options) const override {
    if (options.search.iterations > kMaxSearchIterations)
      throw std::invalid_argument("the Vulkan matcher searches at most " + std::to_string(kMaxSearchIterations) +
                                  " camera iterations (asked for " + std::to_string(options.search.iterations) + ")");
    const PreparedSketch prepared = prepare_sketch(sketch, options.cost);
    ScoredSnapshots out;
    out.resize(snapshots_);
    if (snapshots_ == 0) return out;
    const GpuQuery query = make_gpu_query(prepared, options.search, snapshots_);

    const auto lock = ctx_->lock();
    if (!readback_.buffer) {
      // Made on first use: only multi-pose queries read every snapshot back.
      readback_ = ctx_->make_buffer(
          uint64_t{snapshots_} * (sizeof(GpuKey) + sizeof(GpuCamera)), vk::BufferUsageFlagBits::eTransferDst,
          vk::MemoryPropertyFlagBits::eHostVisible | vk::MemoryPropertyFlagBits::eHostCoherent,
          vk::MemoryPropertyFlagBits::eHostCached);
    }
    record_score_all(query);
    ctx_->submit_and_wait();
    const auto* keys = static_cast<const GpuKey*>(readback_.mapped);
    const auto* cams = reinterpret_cast<const GpuCamera*>(static_cast<const char*>(readback_.mapped) +
                                                          uint64_t{snapshots_} * sizeof(GpuKey));
    for (size_t s = 0; s < snapshots_; ++s) {
      out.score[s] = keys[s].score;
      out.yaw[s] = cams[s].yaw;
      out.pitch[s] = cams[s].pitch;
      out.labelling[s] = static_cast<uint8_t>(cams[s].labelling);
    }
    return out;
  }

 private:
  // The snapshot range of every clip that has snapshots, in clip order. The shaders rely
  // on a clip's snapshots being contiguous, as core::ClipInfo::first_snapshot promises.
  static std::vector<GpuClipRange> clip_ranges(const core::SnapshotDb& db, size_t clip_count) {
    if (db.size() > static_cast<size_t>(INT32_MAX - 1))
      throw std::invalid_argument("the Vulkan matcher holds at most " + std::to_string(INT32_MAX - 1) +
                                  " snapshots (the database has " + std::to_string(db.size()) + ")");
    if (db.positions.size() != db.size() * core::kStoredPerSnapshot)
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

  void check_limits() const {
    // Limits in the user's terms. The shared-memory, workgroup-size and push-constant
    // needs are within the minimums Vulkan guarantees; checked anyway, to name a broken driver.
    if (limits_.maxComputeSharedMemorySize < kTopKChunk * sizeof(GpuKey) ||
        limits_.maxComputeWorkGroupInvocations < kTopKGroup || limits_.maxComputeWorkGroupSize[0] < kTopKGroup ||
        limits_.maxPushConstantsSize < sizeof(GpuPass) || limits_.maxUniformBufferRange < sizeof(GpuQuery))
      throw std::runtime_error("the Vulkan device " + ctx_->device_name() +
                               " reports limits below the Vulkan minimums");
    const uint64_t bone_bytes = uint64_t{snapshots_} * kBones * 3 * sizeof(float);
    if (bone_bytes > limits_.maxStorageBufferRange) {
      const uint64_t most = limits_.maxStorageBufferRange / (kBones * 3 * sizeof(float));
      throw std::runtime_error("the Vulkan matcher holds at most " + std::to_string(most) + " snapshots on " +
                               ctx_->device_name() + " (the database has " + std::to_string(snapshots_) + ")");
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
                               ctx_->device_name() + " (the database has " + std::to_string(n) + ")");

    const vk::DeviceSize bone_bytes = n * kBones * 3 * sizeof(float);
    const Context& c = *ctx_;
    bones_ = c.make_buffer(bone_bytes, Usage::eStorageBuffer | Usage::eTransferDst, {}, Mem::eDeviceLocal);
    clips_ = c.make_buffer(ranges.size() * sizeof(GpuClipRange), Usage::eStorageBuffer | Usage::eTransferDst, {},
                           Mem::eDeviceLocal);
    // Transfer sources: score_all copies the per-snapshot keys and cameras back.
    keys_ = c.make_buffer(key_bytes, Usage::eStorageBuffer | Usage::eTransferSrc, {}, Mem::eDeviceLocal);
    cams_ = c.make_buffer(n * sizeof(GpuCamera), Usage::eStorageBuffer | Usage::eTransferSrc, {}, Mem::eDeviceLocal);
    query_ = c.make_buffer(sizeof(GpuQuery), Usage::eUniformBuffer | Usage::eTransferDst, {}, Mem::eDeviceLocal);
    results_ = c.make_buffer(kMaxResults * sizeof(GpuResult), Usage::eStorageBuffer,
                             Mem::eHostVisible | Mem::eHostCoherent, Mem::eHostCached);

    // Bone vectors, [(bone * 3 + axis) * N + snapshot]: neighbouring invocations read
    // neighbouring floats. The same values as the CPU backend's blocks: the difference
    // of two stored coordinates is exact in float either way.
    const int16_t* stored = db_.positions.data();
    auto step = [stored](size_t s, int j, int axis) { return core::SnapshotDb::step(stored, s, j, axis); };
    c.upload(bones_, bone_bytes, [&](size_t first, size_t bytes, void* out) {
      float* dst = static_cast<float*>(out);
      for (size_t e = first / sizeof(float), end = (first + bytes) / sizeof(float); e < end; ++e) {
        const size_t row = e / n, s = e % n;
        const int b = static_cast<int>(row / 3), axis = static_cast<int>(row % 3);
        *dst++ = static_cast<float>(step(s, kBoneJoint[b], axis) - step(s, kBoneParent[b], axis)) * core::kPositionStep;
      }
    });
    c.upload(clips_, ranges.size() * sizeof(GpuClipRange), [&](size_t first, size_t bytes, void* out) {
      std::memcpy(out, reinterpret_cast<const char*>(ranges.data()) + first, bytes);
    });
  }

  void create_pipelines() {
    const vk::Device device = ctx_->device();
    std::vector<vk::DescriptorSetLayoutBinding> bindings;
    bindings.emplace_back(0, vk::DescriptorType::eUniformBuffer, 1, vk::ShaderStageFlagBits::eCompute);
    for (uint32_t b = 1; b <= 5; ++b)
      bindings.emplace_back(b, vk::DescriptorType::eStorageBuffer, 1, vk::ShaderStageFlagBits::eCompute);
    set_layout_ = S2M_VK(device.createDescriptorSetLayoutUnique(vk::DescriptorSetLayoutCreateInfo({}, bindings)));
    const vk::PushConstantRange push(vk::ShaderStageFlagBits::eCompute, 0, sizeof(GpuPass));
    pipeline_layout_ = S2M_VK(device.createPipelineLayoutUnique(vk::PipelineLayoutCreateInfo({}, *set_layout_, push)));

    const std::vector<vk::DescriptorPoolSize> sizes = {{vk::DescriptorType::eUniformBuffer, 1},
                                                       {vk::DescriptorType::eStorageBuffer, 5}};
    descriptor_pool_ = S2M_VK(device.createDescriptorPoolUnique(vk::DescriptorPoolCreateInfo({}, 1, sizes)));
    set_ =
        S2M_VK(device.allocateDescriptorSets(vk::DescriptorSetAllocateInfo(*descriptor_pool_, *set_layout_))).front();
    const Buffer* buffers[6] = {&query_, &bones_, &keys_, &cams_, &clips_, &results_};
    std::vector<vk::DescriptorBufferInfo> infos;
    for (const Buffer* b : buffers) infos.emplace_back(*b->buffer, 0, VK_WHOLE_SIZE);
    std::vector<vk::WriteDescriptorSet> writes;
    for (uint32_t b = 0; b < 6; ++b) writes.emplace_back(set_, b, 0, 1, bindings[b].descriptorType, nullptr, &infos[b]);
    device.updateDescriptorSets(writes, {});

    // The int fills pose_match.comp's specialisation constant kCost (constant_id 0).
    const auto make = [&](const spirv::Code& code, const int32_t* cost) {
      return ctx_->make_pipeline(code, *pipeline_layout_, cost);
    };
    score_points_pipeline_ = make(spirv::kPoseMatchSpirv, &kGpuCostPoints);
    score_angle_pipeline_ = make(spirv::kPoseMatchSpirv, &kGpuCostAngle);
    clip_pipeline_ = make(spirv::kClipBestSpirv, nullptr);
    topk_pipeline_ = make(spirv::kTopkSpirv, nullptr);
  }

  // One memory barrier from compute-shader writes to the next pass's shader reads and
  // writes (writes: the top-k ping-pong reuses a region the pass before last read).
  void compute_barrier() const {
    ctx_->cmd().pipelineBarrier(vk::PipelineStageFlagBits::eComputeShader, vk::PipelineStageFlagBits::eComputeShader,
                                {},
                                vk::MemoryBarrier(vk::AccessFlagBits::eShaderWrite,
                                                  vk::AccessFlagBits::eShaderRead | vk::AccessFlagBits::eShaderWrite),
                                {}, {});
  }

  // Begins the command buffer and records the scoring pass: keys[0, N) and cams[0, N)
  // hold every snapshot's score and best camera when it has run.
  void record_scoring(const GpuQuery& query) const {
    const vk::CommandBuffer cmd = ctx_->cmd();
    const uint32_t max_groups = limits_.maxComputeWorkGroupCount[0];
    S2M_VK(cmd.reset());
    S2M_VK(cmd.begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit)));
    // The previous query's passes wrote keys, cams and results, read the query block and
    // (score_all) copied keys and cams out: this query's writes to them come after
    // (write-after-write and write-after-read across submissions; a barrier's first
    // scope covers earlier submissions).
    cmd.pipelineBarrier(vk::PipelineStageFlagBits::eComputeShader | vk::PipelineStageFlagBits::eTransfer,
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
                     query.params[0] == kGpuCostPoints ? *score_points_pipeline_ : *score_angle_pipeline_);
    cmd.dispatch(groups(snapshots_, kScoreGroup, max_groups), 1, 1);
  }

  // Scoring, then keys[0, N) and cams[0, N) copied into readback_ for the host.
  void record_score_all(const GpuQuery& query) const {
    const vk::CommandBuffer cmd = ctx_->cmd();
    record_scoring(query);
    // The copies read what the scoring pass wrote.
    cmd.pipelineBarrier(vk::PipelineStageFlagBits::eComputeShader, vk::PipelineStageFlagBits::eTransfer, {},
                        vk::MemoryBarrier(vk::AccessFlagBits::eShaderWrite, vk::AccessFlagBits::eTransferRead), {}, {});
    const vk::DeviceSize key_bytes = uint64_t{snapshots_} * sizeof(GpuKey);
    cmd.copyBuffer(*keys_.buffer, *readback_.buffer, vk::BufferCopy(0, 0, key_bytes));
    cmd.copyBuffer(*cams_.buffer, *readback_.buffer,
                   vk::BufferCopy(0, key_bytes, uint64_t{snapshots_} * sizeof(GpuCamera)));
    // The host reads the copies after the fence.
    cmd.pipelineBarrier(vk::PipelineStageFlagBits::eTransfer, vk::PipelineStageFlagBits::eHost, {},
                        vk::MemoryBarrier(vk::AccessFlagBits::eTransferWrite, vk::AccessFlagBits::eHostRead), {}, {});
    S2M_VK(cmd.end());
  }

  void record_query(const GpuQuery& query, uint32_t k, bool per_clip) const {
    const vk::CommandBuffer cmd = ctx_->cmd();
    const uint32_t max_groups = limits_.maxComputeWorkGroupCount[0];
    record_scoring(query);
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

  const core::SnapshotDb& db_;
  size_t clip_count_;
  uint32_t snapshots_ = 0;
  uint32_t clip_candidates_ = 0;          // clips with at least one snapshot
  uint32_t region_a_ = 0, region_b_ = 0;  // first key of each top-k ping-pong region

  // Declared first, so the buffers and pipelines below go before the device they live on.
  std::shared_ptr<Context> ctx_;
  vk::PhysicalDeviceLimits limits_;
  Buffer bones_, clips_, keys_, cams_, query_, results_;
  mutable Buffer readback_;  // score_all: keys then cameras of every snapshot, host-visible, made on first use
  vk::UniqueDescriptorSetLayout set_layout_;
  vk::UniquePipelineLayout pipeline_layout_;
  vk::UniqueDescriptorPool descriptor_pool_;
  vk::DescriptorSet set_;                                            // freed with its pool
  vk::UniquePipeline score_points_pipeline_, score_angle_pipeline_;  // pose_match, one per cost
  vk::UniquePipeline clip_pipeline_, topk_pipeline_;
};

}  // namespace
}  // namespace vulkan

VulkanDevice vulkan_device(const VulkanOptions& options) {
  std::shared_ptr<vulkan::Context> c = vulkan::shared_context(options);
  return {c->device_name(), c->cpu_device(), c};
}

std::unique_ptr<Matcher> make_vulkan_matcher(const core::SnapshotDb& db, size_t clip_count,
                                             const VulkanOptions& options) {
  return std::make_unique<vulkan::VulkanMatcher>(db, clip_count, vulkan::shared_context(options));
}

}  // namespace s2m::engine
