#pragma once
// What every Vulkan test shares: the validation layer must stay silent through the
// test, destruction included, and a missing device is a skip with its reason, or a
// failure where S2M_REQUIRE_VULKAN is set (CI on lavapipe).

#include <gtest/gtest.h>

#include <cstdlib>

#include "engine/match/vulkan/vulkan_matcher.h"

namespace s2m::testing {

class SilentValidationTest : public ::testing::Test {
 protected:
  void SetUp() override { messages_before_ = engine::vulkan_validation_message_count(); }
  void TearDown() override {
    EXPECT_EQ(engine::vulkan_validation_message_count(), messages_before_)
        << "the validation layer reported problems (printed above on stderr)";
  }
  size_t messages_before_ = 0;
};

}  // namespace s2m::testing

// Skips (or, with S2M_REQUIRE_VULKAN, fails) the test when `ptr` is null, saying `why`.
#define S2M_SKIP_WITHOUT_VULKAN(ptr, why)                    \
  do {                                                       \
    if (!(ptr)) {                                            \
      if (std::getenv("S2M_REQUIRE_VULKAN")) FAIL() << why;  \
      GTEST_SKIP() << why;                                   \
    }                                                        \
  } while (0)
