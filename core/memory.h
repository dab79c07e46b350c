#pragma once
// Memory hints.

#include <cstddef>

namespace s2m::core {

// Asks the kernel to back the 2 MiB-aligned interior of [p, p + bytes) with transparent
// huge pages (madvise MADV_HUGEPAGE), for a large array about to be filled: one fault a
// 2 MiB page instead of 512. On this project's 2-core VM a 4 KiB page fault costs about
// 4 us (the profile's fault share over the fault count), so filling the indexer's 80 MB of
// assembled arrays cost more in faults than in copying (README, "Scale: indexing, mapped
// input and huge pages"). Only a hint: a kernel without THP, or with it off, ignores it,
// and nothing else changes.
void advise_huge_pages(const void* p, size_t bytes);

}  // namespace s2m::core
