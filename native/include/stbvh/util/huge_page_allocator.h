#pragma once
/// \file An allocator that backs large arrays with transparent huge pages (madvise), so traversal's random
/// accesses over hundreds of megabytes of nodes and vertices miss the TLB far less often (Embree does the
/// same for its BVH memory).

#include <sys/mman.h>

#include <cstdlib>
#include <new>
#include <utility>
#include <vector>

namespace stbvh {

/// std::allocator replacement: allocations of at least 2 MiB are 2 MiB-aligned and advised as huge pages.
template <class T>
struct HugePageAllocator {
    using value_type = T;
    static constexpr size_t kHugePage = size_t(2) << 20;

    HugePageAllocator() = default;
    template <class U>
    HugePageAllocator(const HugePageAllocator<U>&) {}

    T* allocate(size_t n) {
        const size_t bytes = n * sizeof(T);
        if (bytes < kHugePage) return std::allocator<T>().allocate(n);
        const size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
        void* p = std::aligned_alloc(kHugePage, rounded);
        if (!p) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
        madvise(p, rounded, MADV_HUGEPAGE);  // advice only: failure just means normal pages
#endif
        return static_cast<T*>(p);
    }
    void deallocate(T* p, size_t n) {
        if (n * sizeof(T) < kHugePage) std::allocator<T>().deallocate(p, n);
        else std::free(p);
    }
    template <class U>
    bool operator==(const HugePageAllocator<U>&) const { return true; }
};

/// HugePageAllocator whose value construction (vector::resize) leaves trivial elements uninitialised, for arrays
/// every byte of which is written right after (a tree's memory: tree_pieces.h).
template <class T>
struct UninitHugePageAllocator : HugePageAllocator<T> {
    template <class U>
    struct rebind {
        using other = UninitHugePageAllocator<U>;
    };
    UninitHugePageAllocator() = default;
    template <class U>
    UninitHugePageAllocator(const UninitHugePageAllocator<U>&) {}
    template <class U, class... Args>
    void construct(U* p, Args&&... args) {
        if constexpr (sizeof...(Args) == 0) ::new (static_cast<void*>(p)) U;
        else ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
    }
};

/// A vector whose large buffers live on huge pages.
template <class T>
using HugeVector = std::vector<T, HugePageAllocator<T>>;

}  // namespace stbvh
