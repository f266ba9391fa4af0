// large_table.h (internal) — storage for large tables read at random addresses (the
// environment map's per-pixel records and alias buckets, environment_map.h).
#pragma once
#include <cstddef>

namespace brdfkit::internal {

// 2 MB-aligned and, on Linux, advised for transparent huge pages (MADV_HUGEPAGE), so a random
// lookup misses the cache but not also the TLB — with 4 kB pages every lookup into a 16 MB table
// was a page walk, which not even a prefetch hides. Throws std::bad_alloc like operator new.
void* allocate_large_table(size_t bytes);
void free_large_table(void* p) noexcept;

template <class T>
struct LargeTableAllocator {
    using value_type = T;
    LargeTableAllocator() = default;
    template <class U>
    LargeTableAllocator(const LargeTableAllocator<U>&) noexcept {}
    T* allocate(size_t n) { return static_cast<T*>(allocate_large_table(n * sizeof(T))); }
    void deallocate(T* p, size_t) noexcept { free_large_table(p); }
    template <class U>
    bool operator==(const LargeTableAllocator<U>&) const noexcept { return true; }
};

}  // namespace brdfkit::internal
