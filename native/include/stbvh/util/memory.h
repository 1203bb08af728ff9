#pragma once
/// \file Memory accounting for builds: a counter of live bytes with its peak, and an allocator that feeds it.

#include <atomic>
#include <cstddef>
#include <memory>

namespace stbvh {

/// Live bytes and their peak, updated from many threads. A counter with a parent reports to it too (the parent's
/// peak is then the joint peak of its children and its own allocations).
class MemoryCounter {
   public:
    explicit MemoryCounter(MemoryCounter* parent = nullptr) : parent_(parent) {}
    /// The counter this one reports to (or null).
    MemoryCounter* parent() const { return parent_; }
    /// Record an allocation of n bytes.
    void add(size_t n) {
        if (parent_) parent_->add(n);
        const size_t now = current_.fetch_add(n, std::memory_order_relaxed) + n;
        size_t p = peak_.load(std::memory_order_relaxed);
        while (now > p && !peak_.compare_exchange_weak(p, now, std::memory_order_relaxed)) {}
    }
    /// Record a release of n bytes.
    void sub(size_t n) {
        if (parent_) parent_->sub(n);
        current_.fetch_sub(n, std::memory_order_relaxed);
    }
    /// Bytes live now.
    size_t current() const { return current_.load(std::memory_order_relaxed); }
    /// Largest number of bytes live at once.
    size_t peak() const { return peak_.load(std::memory_order_relaxed); }

   private:
    MemoryCounter* parent_;
    std::atomic<size_t> current_{0}, peak_{0};
};

/// A std::allocator that reports every allocation to a MemoryCounter (which must outlive the containers).
template <class T>
struct CountingAllocator {
    using value_type = T;
    MemoryCounter* counter = nullptr;

    CountingAllocator() = default;
    explicit CountingAllocator(MemoryCounter* c) : counter(c) {}
    template <class U>
    CountingAllocator(const CountingAllocator<U>& o) : counter(o.counter) {}

    T* allocate(size_t n) {
        if (counter) counter->add(n * sizeof(T));
        return std::allocator<T>().allocate(n);
    }
    void deallocate(T* p, size_t n) {
        if (counter) counter->sub(n * sizeof(T));
        std::allocator<T>().deallocate(p, n);
    }
    template <class U>
    bool operator==(const CountingAllocator<U>& o) const { return counter == o.counter; }
};

}  // namespace stbvh
