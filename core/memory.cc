#include "core/memory.h"

#include <sys/mman.h>

#include <cstdint>
#include <new>

namespace s2m::core {

namespace {

constexpr uintptr_t kHuge = uintptr_t{2} << 20;

size_t whole_huge_pages(size_t bytes) { return (bytes + kHuge - 1) & ~(kHuge - 1); }

class HugePageResource final : public std::pmr::memory_resource {
  void* do_allocate(size_t bytes, size_t alignment) override {
    if (alignment > kHuge || bytes > SIZE_MAX - 2 * kHuge) throw std::bad_alloc();
    const size_t size = whole_huge_pages(bytes == 0 ? 1 : bytes);
    // Mapped with a huge page to spare, then trimmed to the aligned part.
    void* raw = ::mmap(nullptr, size + kHuge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED) throw std::bad_alloc();
    const uintptr_t begin = reinterpret_cast<uintptr_t>(raw);
    const uintptr_t aligned = (begin + kHuge - 1) & ~(kHuge - 1);
    if (aligned > begin) (void)::munmap(raw, aligned - begin);
    if (const uintptr_t tail = begin + size + kHuge - (aligned + size); tail > 0)
      (void)::munmap(reinterpret_cast<void*>(aligned + size), tail);
    advise_huge_pages(reinterpret_cast<void*>(aligned), size);
    return reinterpret_cast<void*>(aligned);
  }
  void do_deallocate(void* p, size_t bytes, size_t) override {
    (void)::munmap(p, whole_huge_pages(bytes == 0 ? 1 : bytes));
  }
  bool do_is_equal(const std::pmr::memory_resource& other) const noexcept override { return this == &other; }
};

}  // namespace

void advise_huge_pages(const void* p, size_t bytes) {
  const uintptr_t begin = (reinterpret_cast<uintptr_t>(p) + kHuge - 1) & ~(kHuge - 1);
  const uintptr_t end = (reinterpret_cast<uintptr_t>(p) + bytes) & ~(kHuge - 1);
  if (p == nullptr || end <= begin) return;
  // Errors (EINVAL without THP) leave the range as it was, which is all a hint can do.
  (void)::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
}

std::pmr::memory_resource* huge_page_resource() {
  static HugePageResource resource;
  return &resource;
}

}  // namespace s2m::core
