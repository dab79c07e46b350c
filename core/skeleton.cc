#include "core/skeleton.h"

namespace s2m::core {

int joint_from_name(std::string_view name) {
  for (int j = 0; j < kJoints; ++j) {
    if (kJointName[j] == name) return j;
  }
  return -1;
}

}  // namespace s2m::core
