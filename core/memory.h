#pragma once
// Memory hints, and memory for batch jobs that fill many large arrays.

#include <cstddef>
#include <memory_resource>

namespace s2m::core {

// Asks the kernel to back the 2 MiB-aligned interior of [p, p + bytes) with transparent
// huge pages (madvise MADV_HUGEPAGE), for a large array about to be filled: one fault a
// 2 MiB page instead of 512. On this project's 2-core VM a 4 KiB page fault costs about
// 4 us (the profile's fault share over the fault count), so filling the indexer's 80 MB of
// assembled arrays cost more in faults than in copying (docs/speed-and-scale.md). Only a hint: a kernel without THP, or
// with it off, ignores it, and nothing else changes.
void advise_huge_pages(const void* p, size_t bytes);

// A memory resource that maps every allocation on its own, rounded up to whole 2 MiB
// pages, 2 MiB-aligned and advised to transparent huge pages, and unmaps it when it is
// deallocated. Meant as the upstream of a std::pmr::monotonic_buffer_resource that holds a
// batch job's arrays until the job ends: `index` keeps each clip's rotations and stored
// positions (72 MB on the CMU sample, every frame) in one per worker, where they took
// 16,000 fresh 4 KiB pages from malloc, two thirds of the process's page faults.
// Thread-safe (each call is an mmap or munmap); throws std::bad_alloc when the mapping
// fails. Without THP the memory is ordinary anonymous memory.
std::pmr::memory_resource* huge_page_resource();

}  // namespace s2m::core
