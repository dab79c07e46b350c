// s2m_fuzz_seeds --list: the fuzz targets, one per line with what each reads.
// s2m_fuzz_seeds DIR:    writes each target's seed corpus to DIR/<target>/.

#include <cstdio>
#include <cstring>
#include <exception>

#include "fuzz/targets.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: s2m_fuzz_seeds --list | DIR\n");
    return 2;
  }
  if (std::strcmp(argv[1], "--list") == 0) {
    for (const auto& t : s2m::fuzz::targets()) std::printf("%-9s %s\n", t.name, t.what);
    return 0;
  }
  try {
    s2m::fuzz::write_seeds(argv[1]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
