#pragma once
// Storage for the solvers' big arrays (matrices, hierarchy, Krylov vectors): blocks of 2 MiB
// and more are mapped on their own and, on Linux, advised as transparent huge pages
// (madvise(MADV_HUGEPAGE); a no-op where THP is off or the kernel lacks it).
//
// Why: the first touch of fresh memory and the TLB misses of the solvers' random column
// accesses cost a large part of a multigrid solve on 4 KiB pages (docs/design.md has the
// figures). A library cannot set its host's malloc tunables, so its own big arrays ask for
// huge pages themselves; the advice is per mapping, no global state. Smaller blocks go to
// operator new.
#include <cstddef>
#include <cstdint>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace isoparam::detail {

/// Threshold and granule of the mapped blocks.
inline constexpr std::size_t kLargePage = std::size_t{2} << 20;

/// At least `bytes` (> 0) bytes, 2 MiB aligned when at least kLargePage; throws
/// std::bad_alloc when the memory is not there. huge_pages false: a mapped block is left on
/// small pages (for arrays sized by an upper bound and written in part: a huge page is
/// resident whole once any byte of it is written, a small page only where written).
void* large_allocate(std::size_t bytes, bool huge_pages = true);
/// Frees a block of large_allocate with the same `bytes`.
void large_free(void* p, std::size_t bytes) noexcept;

/// Advises transparent huge pages for the 2 MiB-aligned part of [p, p + bytes), memory the
/// caller owns (a std::vector's storage from malloc: what glibc.malloc.hugetlb=1 does for
/// every big block, for this block only); a no-op where THP is off or the kernel lacks it.
/// Measured on the project's VMs (docs/mc.md): zero-filling a fresh 70 MB std::vector took
/// 165 ms of CPU on 4 KiB pages and 6 ms on huge pages.
void advise_huge_pages(void* p, std::size_t bytes);

/// Backs the whole pages inside [p, p + bytes) with writable memory now, without changing
/// what they hold, 2 MiB pieces at a time spread over the calling task arena's threads
/// (MADV_POPULATE_WRITE, Linux 5.14; a no-op elsewhere or where the kernel refuses). For an
/// array about to be written by one thread, such as a std::vector's storage before
/// resize() zero-fills it: the page faults, most of the cost of touching fresh memory on
/// the VMs measured (docs/mc.md), are then taken by all threads at once.
void populate_parallel(void* p, std::size_t bytes);

/// Room for n elements in v (a std::vector about to be filled by a serial assign() or
/// resize()), its storage advised huge pages and backed by all threads (advise_huge_pages,
/// then populate_parallel): the serial fill then writes memory that is already there. For
/// the stages' big arrays of public types, whose allocator cannot change.
template <class T, class A>
void reserve_backed(std::vector<T, A>& v, std::size_t n) {
  v.reserve(n);
  advise_huge_pages(v.data(), n * sizeof(T));
  populate_parallel(v.data(), n * sizeof(T));
}

/// A block of large_allocate, owned and move-only; empty (no memory) for 0 bytes. Scratch
/// that is written whole (the mesh writers' buffers) or handed from one setup step to the
/// next (the multigrid's spare blocks, whose pages are resident already).
class LargeBlock {
 public:
  LargeBlock() = default;
  explicit LargeBlock(std::size_t bytes) : p_(bytes ? large_allocate(bytes) : nullptr), bytes_(bytes) {}
  LargeBlock(LargeBlock&& o) noexcept : p_(std::exchange(o.p_, nullptr)), bytes_(std::exchange(o.bytes_, 0)) {}
  LargeBlock& operator=(LargeBlock&& o) noexcept {
    std::swap(p_, o.p_);
    std::swap(bytes_, o.bytes_);
    return *this;
  }
  LargeBlock(const LargeBlock&) = delete;
  LargeBlock& operator=(const LargeBlock&) = delete;
  ~LargeBlock() { large_free(p_, bytes_); }
  template <class T = char>
  T* as() const noexcept {
    return static_cast<T*>(p_);
  }
  std::size_t bytes() const noexcept { return bytes_; }

 private:
  void* p_ = nullptr;
  std::size_t bytes_ = 0;
};

/// std::allocator-like, on large_allocate. kDefaultInit: resize() leaves trivially
/// constructible elements unwritten (arrays filled in parallel are then first touched by
/// the threads that fill them, not by a serial zeroing pass; mapped blocks read as zero).
template <class T, bool kDefaultInit = false, bool kHugePages = true>
struct LargeAllocator {
  using value_type = T;
  template <class U>
  struct rebind {
    using other = LargeAllocator<U, kDefaultInit, kHugePages>;
  };
  LargeAllocator() = default;
  template <class U>
  LargeAllocator(const LargeAllocator<U, kDefaultInit, kHugePages>&) noexcept {}
  T* allocate(std::size_t n) {
    static_assert(alignof(T) <= alignof(std::max_align_t));
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_alloc();
    return static_cast<T*>(large_allocate(n * sizeof(T), kHugePages));
  }
  void deallocate(T* p, std::size_t n) noexcept { large_free(p, n * sizeof(T)); }
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    if constexpr (kDefaultInit)
      ::new (static_cast<void*>(p)) U;
    else
      ::new (static_cast<void*>(p)) U();
  }
  template <class U, class... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
  template <class U>
  bool operator==(const LargeAllocator<U, kDefaultInit, kHugePages>&) const noexcept {
    return true;
  }
};

/// A vector whose big blocks are huge-page backed (value-initialized like std::vector).
template <class T>
using LargeVector = std::vector<T, LargeAllocator<T>>;

/// Hands the heap's free pages back to the system (glibc's malloc_trim; elsewhere a no-op):
/// for a caller that has just freed large arrays malloc kept, before it maps new ones.
void release_free_memory() noexcept;

}  // namespace isoparam::detail
