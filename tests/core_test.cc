// Standard skeleton tables, forward kinematics against hand-computed positions, and
// quaternion averaging.

#include <gtest/gtest.h>

#include <algorithm>
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/gtc/quaternion.hpp>
#include <memory_resource>
#include <new>
#include <random>
#include <string>
#include <vector>

#include "core/memory.h"
#include "core/pose.h"
#include "core/skeleton.h"

namespace s2m::core {
namespace {

TEST(SkeletonTest, ParentsComeFirstAndMirrorIsAnInvolution) {
  for (int j = 1; j < kJoints; ++j) EXPECT_LT(kParent[j], j) << kJointName[j];
  EXPECT_EQ(kParent[kPelvis], -1);
  for (int j = 0; j < kJoints; ++j) {
    EXPECT_EQ(kMirror[kMirror[j]], j);
    EXPECT_FLOAT_EQ(kMatchWeight[j], kMatchWeight[kMirror[j]]) << kJointName[j];
    EXPECT_EQ(joint_from_name(kJointName[j]), j);
  }
  EXPECT_EQ(joint_from_name("left_toe"), -1);
  // Table 4.1.
  EXPECT_FLOAT_EQ(kMatchWeight[kLeftFoot], 0.129f);
  EXPECT_FLOAT_EQ(kMatchWeight[kLeftKnee], 0.113f);
  EXPECT_FLOAT_EQ(kMatchWeight[kHead], 0.048f);
  EXPECT_FLOAT_EQ(kMatchWeight[kLeftHandDummy], 0.0f);
}

TEST(ForwardKinematicsTest, HandComputedChain) {
  std::array<glm::vec3, kJoints> rest{};
  std::array<glm::quat, kJoints> local;
  local.fill(glm::quat(1, 0, 0, 0));
  for (int j = 1; j < kJoints; ++j) rest[j] = glm::vec3(0, 0.1f, 0);
  rest[kLeftHip] = glm::vec3(0.1f, 0, 0);
  rest[kLeftKnee] = glm::vec3(0, -0.4f, 0);
  rest[kLeftFoot] = glm::vec3(0, -0.4f, 0);
  // Root turned 90 degrees about y: +x goes to -z.
  local[kPelvis] = glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0));
  // Knee bent 90 degrees about x (relative to the hip bone): -y goes to -z... in the hip frame.
  local[kLeftKnee] = glm::angleAxis(glm::radians(90.0f), glm::vec3(1, 0, 0));
  const glm::vec3 root(1, 2, 3);
  std::array<glm::vec3, kJoints> p;
  forward_kinematics(rest, local, root, p);
  EXPECT_NEAR(glm::distance(p[kPelvis], root), 0, 1e-6);
  // Hip: root + Ry(90) * (0.1,0,0) = root + (0,0,-0.1).
  EXPECT_NEAR(glm::distance(p[kLeftHip], root + glm::vec3(0, 0, -0.1f)), 0, 1e-6);
  // Knee bone: Ry(90) * Rx(90) * (0,-0.4,0). Rx(90): (0,-0.4,0) -> (0,0,-0.4); Ry(90): (0,0,-0.4) -> (-0.4,0,0).
  EXPECT_NEAR(glm::distance(p[kLeftKnee], p[kLeftHip] + glm::vec3(-0.4f, 0, 0)), 0, 1e-6);
  // The foot inherits the knee's rotation.
  EXPECT_NEAR(glm::distance(p[kLeftFoot], p[kLeftKnee] + glm::vec3(-0.4f, 0, 0)), 0, 1e-6);
  // An unrotated spine stays vertical above the root.
  EXPECT_NEAR(glm::distance(p[kCollar], root + glm::vec3(0, 0.3f, 0)), 0, 1e-6);
}

TEST(AverageRotationTest, IsBlindToSignAndFindsTheMean) {
  const glm::vec3 axis = glm::normalize(glm::vec3(1, 2, 3));
  std::vector<glm::quat> qs;
  for (float deg : {20.0f, 30.0f, 40.0f}) qs.push_back(glm::angleAxis(glm::radians(deg), axis));
  qs[1] = -qs[1];  // same rotation, other sign
  const glm::quat m = average_rotation(qs);
  const glm::quat want = glm::angleAxis(glm::radians(30.0f), axis);
  EXPECT_GT(std::abs(glm::dot(m, want)), 1 - 1e-6);
  EXPECT_EQ(average_rotation({}), glm::quat(1, 0, 0, 0));
}

TEST(AverageRotationTest, AgreesWithEulerBlindAverageOnWrappedAngles) {
  // Angles of 170 and -170 degrees about y: the mean is 180, not 0 as an Euler average says.
  std::vector<glm::quat> qs = {glm::angleAxis(glm::radians(170.0f), glm::vec3(0, 1, 0)),
                               glm::angleAxis(glm::radians(-170.0f), glm::vec3(0, 1, 0))};
  const glm::quat m = average_rotation(qs);
  EXPECT_GT(std::abs(glm::dot(m, glm::angleAxis(glm::radians(180.0f), glm::vec3(0, 1, 0)))), 1 - 1e-5);
}

// The VmFlags line of /proc/self/smaps for the mapping that holds `p`, or "" when the
// file cannot be read.
std::string vm_flags_of(const void* p) {
  std::ifstream smaps("/proc/self/smaps");
  const auto at = reinterpret_cast<uintptr_t>(p);
  std::string line;
  bool inside = false;
  while (std::getline(smaps, line)) {
    uintptr_t lo = 0, hi = 0;
    if (std::sscanf(line.c_str(), "%" SCNxPTR "-%" SCNxPTR " ", &lo, &hi) == 2 && line.find(':') > line.find(' ')) {
      inside = lo <= at && at < hi;
    } else if (inside && line.rfind("VmFlags:", 0) == 0) {
      return line;
    }
  }
  return "";
}

TEST(HugePageResourceTest, AllocationsAreWholeAlignedHugePagesAdvisedToThp) {
  std::pmr::memory_resource* r = huge_page_resource();
  constexpr size_t kHuge = size_t{2} << 20;
  for (size_t bytes : {size_t{0}, size_t{1}, kHuge - 1, kHuge, 3 * kHuge + 5}) {
    char* p = static_cast<char*>(r->allocate(bytes, 64));
    ASSERT_NE(p, nullptr);
    EXPECT_EQ(reinterpret_cast<uintptr_t>(p) % kHuge, 0u) << bytes;
    const size_t whole = std::max(kHuge, (bytes + kHuge - 1) / kHuge * kHuge);
    std::memset(p, 0x5a, whole);  // every byte of the rounded size is the caller's
    EXPECT_EQ(p[whole - 1], 0x5a);
    // A kernel built without THP refuses the advice (and has no such folder); the memory
    // is then ordinary memory, which the lines above checked.
    const std::string flags = vm_flags_of(p);
    if (!flags.empty() && std::filesystem::exists("/sys/kernel/mm/transparent_hugepage")) {
      EXPECT_NE(flags.find(" hg"), std::string::npos) << "not advised to huge pages: " << flags;
    }
    r->deallocate(p, bytes, 64);
  }
  EXPECT_THROW((void)r->allocate(16, 2 * kHuge), std::bad_alloc);
  EXPECT_THROW((void)r->allocate(SIZE_MAX - 16, 64), std::bad_alloc);
  EXPECT_TRUE(r->is_equal(*huge_page_resource()));
  EXPECT_FALSE(r->is_equal(*std::pmr::new_delete_resource()));
}

// As the indexer uses it: the upstream of a monotonic arena that outgrows its first block.
TEST(HugePageResourceTest, BacksAMonotonicArenaThatGrows) {
  std::pmr::monotonic_buffer_resource arena(size_t{1} << 20, huge_page_resource());
  std::vector<std::pair<uint32_t*, size_t>> arrays;
  for (size_t i = 0; i < 40; ++i) {
    const size_t n = 50000 + 7919 * i;  // 200 KB to 1.4 MB each, 32 MB in all
    auto* a = static_cast<uint32_t*>(arena.allocate(n * sizeof(uint32_t), alignof(uint32_t)));
    for (size_t k = 0; k < n; ++k) a[k] = static_cast<uint32_t>(i * 1000003 + k);
    arrays.push_back({a, n});
  }
  for (size_t i = 0; i < arrays.size(); ++i)
    for (size_t k = 0; k < arrays[i].second; k += 997)
      ASSERT_EQ(arrays[i].first[k], static_cast<uint32_t>(i * 1000003 + k));
}

}  // namespace
}  // namespace s2m::core
