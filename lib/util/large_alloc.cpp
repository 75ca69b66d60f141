#include "isoparam/detail/large_alloc.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <cstdint>
#include <algorithm>
#include <cstdlib>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace isoparam::detail {
namespace {

std::size_t round_up(std::size_t bytes) {
  return (bytes + kLargePage - 1) / kLargePage * kLargePage;
}

}  // namespace

void* large_allocate(std::size_t bytes, bool huge_pages) {
  (void)huge_pages;  // (not read where there is no mapping)
  if (bytes == 0) bytes = 1;
#if defined(__linux__)
  if (bytes >= kLargePage) {
    if (bytes > static_cast<std::size_t>(-1) - 2 * kLargePage) throw std::bad_alloc();
    const std::size_t size = round_up(bytes);
    // Map one granule more, then cut the head and tail so the block starts on a 2 MiB
    // boundary (huge pages back only aligned 2 MiB ranges).
    void* raw = ::mmap(nullptr, size + kLargePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED) throw std::bad_alloc();
    const auto base = reinterpret_cast<std::uintptr_t>(raw);
    const std::uintptr_t aligned = (base + kLargePage - 1) / kLargePage * kLargePage;
    if (aligned > base) ::munmap(raw, aligned - base);
    const std::uintptr_t tail = aligned + size;
    const std::uintptr_t end = base + size + kLargePage;
    if (end > tail) ::munmap(reinterpret_cast<void*>(tail), end - tail);
    void* p = reinterpret_cast<void*>(aligned);
#if defined(MADV_HUGEPAGE)
    // Advice only (failure leaves 4 KiB pages), for the whole 2 MiB pages inside `bytes`:
    // the tail stays on small pages, resident only where written. With the tail advised too,
    // every block's last huge page was resident whole, about 1 MiB per block unused: 30 B per
    // vertex of flatten's peak on the 1e6 relief (463 -> 433; page faults of the call 36k ->
    // 49k, its system time not measurably changed: docs/benchmarks.md).
    const std::size_t whole = bytes / kLargePage * kLargePage;
    if (huge_pages && whole > 0) ::madvise(p, whole, MADV_HUGEPAGE);
#endif
    return p;
  }
#endif
  return ::operator new(bytes);
}

void advise_huge_pages(void* p, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  const auto lo = (reinterpret_cast<std::uintptr_t>(p) + kLargePage - 1) / kLargePage * kLargePage;
  const auto hi = (reinterpret_cast<std::uintptr_t>(p) + bytes) / kLargePage * kLargePage;
  if (p != nullptr && hi > lo) ::madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
#else
  (void)p;
  (void)bytes;
#endif
}

void populate_parallel(void* p, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
  constexpr std::uintptr_t kPage = 4096;
  const auto lo = (reinterpret_cast<std::uintptr_t>(p) + kPage - 1) / kPage * kPage;
  const auto hi = (reinterpret_cast<std::uintptr_t>(p) + bytes) / kPage * kPage;
  if (p == nullptr || hi <= lo) return;
  const std::size_t pieces = (hi - lo + kLargePage - 1) / kLargePage;
  std::atomic<bool> refused{false};
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, pieces, 1), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      if (refused.load(std::memory_order_relaxed)) return;
      const std::uintptr_t a = lo + i * kLargePage, b = std::min<std::uintptr_t>(a + kLargePage, hi);
      // EINVAL: a kernel without it; ENOMEM/EFAULT: let the first write fault as usual.
      if (::madvise(reinterpret_cast<void*>(a), b - a, MADV_POPULATE_WRITE) != 0) refused = true;
    }
  });
#else
  (void)p;
  (void)bytes;
#endif
}

void large_free(void* p, std::size_t bytes) noexcept {
  if (p == nullptr) return;
  if (bytes == 0) bytes = 1;
#if defined(__linux__)
  if (bytes >= kLargePage) {
    ::munmap(p, round_up(bytes));
    return;
  }
#endif
  ::operator delete(p);
}

void release_free_memory() noexcept {
#if defined(__GLIBC__)
  ::malloc_trim(0);
#endif
}

}  // namespace isoparam::detail
