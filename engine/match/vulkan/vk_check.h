#pragma once
// The one way engine/match/vulkan includes Vulkan, and the one checker every Vulkan call that
// can fail goes through:
//
//   const vk::Buffer b = S2M_VK(device.createBuffer(info));
//
// On failure it throws std::runtime_error naming the place, the call and the result:
//   "engine/match/vulkan/vulkan_matcher.cc:212: device.createBuffer(info) returned
//    ErrorOutOfDeviceMemory"
// vulkan.hpp is used without exceptions (calls return vk::Result or vk::ResultValue),
// and without its assert on results, so every failure reaches the checker.

#define VULKAN_HPP_NO_EXCEPTIONS
#define VULKAN_HPP_ASSERT_ON_RESULT(condition)
#include <vulkan/vulkan.hpp>

#include <string>
#include <utility>

namespace s2m::engine::vulkan {

// "engine/match/vulkan/x.cc:12: <call> returned <result>"; `file` is cut to the repository.
std::string vk_failure(const char* call, vk::Result result, const char* file, int line);
[[noreturn]] void throw_vk_failure(const char* call, vk::Result result, const char* file, int line);

inline void vk_check(vk::Result result, const char* call, const char* file, int line) {
  if (result != vk::Result::eSuccess) throw_vk_failure(call, result, file, line);
}
template <typename T>
T vk_check(vk::ResultValue<T>&& rv, const char* call, const char* file, int line) {
  if (rv.result != vk::Result::eSuccess) throw_vk_failure(call, rv.result, file, line);
  return std::move(rv.value);
}

}  // namespace s2m::engine::vulkan

#define S2M_VK(call) ::s2m::engine::vulkan::vk_check((call), #call, __FILE__, __LINE__)
