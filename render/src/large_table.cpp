// large_table.cpp — the huge-page-advised allocation of large_table.h.
#include "large_table.h"

#include <algorithm>
#include <cstdlib>
#include <new>

#ifdef __linux__
#include <sys/mman.h>
#endif

namespace brdfkit::internal {

void* allocate_large_table(size_t bytes) {
    constexpr size_t kHuge = size_t(2) << 20, kLine = 64;
    // aligned_alloc needs a size that is a multiple of the alignment.
    const size_t align = bytes >= kHuge ? kHuge : kLine;
    const size_t size = std::max<size_t>((bytes + align - 1) / align * align, align);
    void* p = std::aligned_alloc(align, size);
    if (!p) throw std::bad_alloc();
#ifdef __linux__
    // Advice only: without transparent huge pages (or when refused) it is 4 kB pages as before.
    if (align == kHuge) (void)madvise(p, size, MADV_HUGEPAGE);
#endif
    return p;
}

void free_large_table(void* p) noexcept { std::free(p); }

}  // namespace brdfkit::internal
