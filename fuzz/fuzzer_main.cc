// One libFuzzer program per target (fuzz/CMakeLists.txt compiles this file once for
// each, naming it in S2M_FUZZ_TARGET); scripts/fuzz.sh builds and runs them.

#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "fuzz/targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const s2m::fuzz::Target* target = [] {
    const s2m::fuzz::Target* t = s2m::fuzz::find_target(S2M_FUZZ_TARGET);
    if (!t) {
      std::fprintf(stderr, "no fuzz target %s\n", S2M_FUZZ_TARGET);
      std::abort();
    }
    return t;
  }();
  target->run(std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
