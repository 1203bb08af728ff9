#pragma once
/// \file The builder's output in final order (bvh.h's layout: depth first, each node followed by its leaf children's
/// lists, then its inner children's subtrees). A subtree built by one task is written in that order into its own
/// buffer (a Piece), with references relative to the buffer's start; a node whose children are built as parallel
/// tasks is a Piece of its own (the node and its leaf children's lists) with one child Piece per inner child.
/// assemble_pieces places the Pieces in depth-first order, copies each into the tree's memory once, relocating its
/// references, and frees it at once, so the memory held beside the tree is the not yet copied part of it. No
/// byte is zeroed that is then written: buffers and the tree's memory are left uninitialised, and only the
/// alignment gaps and the padding after a leaf list's last entry are cleared (to the zeros the layout always had).

#include <sys/mman.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>
#include <vector>

#include "stbvh/bvh/bvh.h"
#include "stbvh/util/memory.h"

namespace stbvh {

/// A growable byte buffer in units of kTreeUnit, aligned to a cache line: small ones (below kMapBytes) on the heap,
/// larger ones in their own mapping (mremap grows and shrinks it without copying; unmapping returns its pages at
/// once). Its capacity is reported to a MemoryCounter.
class TreeBuffer {
   public:
    TreeBuffer(MemoryCounter* counter, size_t expected_bytes) : counter_(counter) { grow(std::max<size_t>(expected_bytes, 1)); }
    TreeBuffer(const TreeBuffer&) = delete;
    TreeBuffer& operator=(const TreeBuffer&) = delete;
    ~TreeBuffer() { release(); }

    /// Offset (units) of `bytes` more, starting on a multiple of `align` bytes (a multiple of kTreeUnit); the gap
    /// before it and the bytes after it up to the next unit are zeroed, the item itself is left to the caller.
    uint64_t reserve(size_t bytes, size_t align) {
        const uint64_t step = align / kTreeUnit;
        const uint64_t unit = (units_ + step - 1) / step * step;
        const uint64_t end = unit + (bytes + kTreeUnit - 1) / kTreeUnit;
        if (end * kTreeUnit > capacity_) grow(end * kTreeUnit);
        std::memset(data_ + units_ * kTreeUnit, 0, (unit - units_) * kTreeUnit);
        std::memset(data_ + unit * kTreeUnit + bytes, 0, end * kTreeUnit - (unit * kTreeUnit + bytes));
        units_ = end;
        return unit;
    }
    /// The item of type T at unit offset `unit` (valid until the next reserve).
    template <class T>
    T* at(uint64_t unit) { return reinterpret_cast<T*>(data_ + unit * kTreeUnit); }
    const unsigned char* data() const { return data_; }
    /// Units written.
    uint64_t units() const { return units_; }
    /// Bytes mapped.
    size_t capacity() const { return capacity_; }
    /// Give back the capacity beyond what is written (a small buffer is moved into one of its size).
    void shrink_to_fit() {
        const size_t want = round(std::max<size_t>(units_ * kTreeUnit, 1));
        if (want < capacity_) resize(want);
    }
    /// Free the buffer.
    void release() {
        if (!data_) return;
        free_storage(data_, capacity_);
        if (counter_) counter_->sub(capacity_);
        data_ = nullptr, capacity_ = 0, units_ = 0;
    }

    /// Buffers of this many bytes or more have their own mapping.
    static constexpr size_t kMapBytes = size_t(64) << 10;

    TreeCounts counts;  ///< items written (nodes by kind, entries, blocks)

   private:
    /// Capacity for `bytes`: whole lines on the heap, whole pages mapped.
    static size_t round(size_t bytes) {
        const size_t step = bytes < kMapBytes ? sizeof(TreeLine) : 4096;
        return (bytes + step - 1) / step * step;
    }
    void grow(size_t need) { resize(round(std::max(need, capacity_ + capacity_ / 2))); }
    static void free_storage(unsigned char* p, size_t bytes) {
        if (bytes >= kMapBytes) munmap(p, bytes);
        else std::free(p);
    }
    /// Move to a capacity of `bytes` (a result of round), keeping what is written.
    void resize(size_t bytes) {
        void* p;
        if (data_ && capacity_ >= kMapBytes && bytes >= kMapBytes) {
            p = mremap(data_, capacity_, bytes, MREMAP_MAYMOVE);
        } else {
            p = bytes >= kMapBytes ? mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0)
                                   : std::aligned_alloc(sizeof(TreeLine), bytes);
            if (!p) p = MAP_FAILED;
            if (p != MAP_FAILED && data_) {
                std::memcpy(p, data_, units_ * kTreeUnit);
                free_storage(data_, capacity_);
            }
        }
        if (p == MAP_FAILED) throw std::bad_alloc();
        if (counter_) counter_->add(bytes), counter_->sub(capacity_);
        data_ = static_cast<unsigned char*>(p), capacity_ = bytes;
    }

    MemoryCounter* counter_;
    unsigned char* data_ = nullptr;
    size_t capacity_ = 0;
    uint64_t units_ = 0;
};

/// A part of the tree in final order: a whole subtree (`children` empty), or a node whose inner children are the
/// `children` Pieces, in the node's slot order (its leaf children's lists follow it in `buffer`).
struct Piece {
    Piece(MemoryCounter* counter, size_t expected_bytes) : buffer(counter, expected_bytes) {}
    TreeBuffer buffer;
    NodeRef root = NodeRef::empty();  ///< relative to `buffer`
    bool split = false;               ///< true: `root` is a node whose inner children are `children`
    std::vector<std::unique_ptr<Piece>> children;
};

namespace detail {

/// Add `unit` (units) to a reference's offset.
inline NodeRef relocated(NodeRef r, uint64_t unit) {
    if (r.is_leaf()) return {r.bits + (unit << 25)};
    if (r.is_inner()) return {r.bits + (unit << 3)};
    return r;
}

/// Relocate every reference of the subtree at `ref` (already relocated) inside one whole-subtree Piece copied to
/// `base`, `unit` units from the tree's start.
template <int N>
void relocate_subtree(unsigned char* base, NodeRef ref, uint64_t unit) {
    if (!ref.is_inner()) return;
    NodeRef* child = reinterpret_cast<StaticNode<N>*>(base + ref.index() * kTreeUnit)->child;
    for (int i = 0; i < N; ++i) {
        child[i] = relocated(child[i], unit);
        relocate_subtree<N>(base, child[i], unit);
    }
}

struct Placed {
    Piece* piece;
    uint64_t unit;  ///< where it goes
};

/// Depth-first offsets of the Pieces; returns the units used.
inline void place_pieces(Piece& p, uint64_t& cursor, std::vector<Placed>& out) {
    const uint64_t step = sizeof(TreeLine) / kTreeUnit;  // a Piece starts with a node (or is the root)
    const uint64_t unit = (cursor + step - 1) / step * step;
    out.push_back({&p, unit});
    cursor = unit + p.buffer.units();
    for (auto& c : p.children) place_pieces(*c, cursor, out);
}

inline void add_counts(TreeCounts& a, const TreeCounts& b) {
    a.static_nodes += b.static_nodes, a.spatial_nodes += b.spatial_nodes, a.temporal_nodes += b.temporal_nodes;
    a.prims += b.prims, a.triangle_blocks += b.triangle_blocks, a.two_step_blocks += b.two_step_blocks;
}

}  // namespace detail

/// Copy the Pieces under `root` into `out.memory` in depth-first order, freeing each once copied; returns the root
/// reference. `peak_bytes` is set to the most bytes held at once meanwhile: the tree's memory written so far (its
/// pages are touched in order) plus the Pieces not yet copied.
template <int N>
NodeRef assemble_pieces(std::unique_ptr<Piece> root, Bvh<N>& out, size_t& peak_bytes) {
    std::vector<detail::Placed> placed;
    uint64_t units = 0;
    detail::place_pieces(*root, units, placed);
    TreeCounts counts;
    size_t held = 0;
    for (const auto& p : placed) detail::add_counts(counts, p.piece->buffer.counts), held += p.piece->buffer.capacity();
    out.counts = counts;
    const size_t lines = (units * kTreeUnit + sizeof(TreeLine) - 1) / sizeof(TreeLine);
    out.memory.resize(lines);  // uninitialised (TreeMemory's allocator): every byte is written below
    unsigned char* base = out.memory.data()->bytes;
    peak_bytes = held;
    uint64_t end = 0;
    std::vector<std::pair<Piece*, size_t>> parents;  // split Pieces, to link to their children after all are copied
    for (const auto& pl : placed) {
        Piece& p = *pl.piece;
        std::memset(base + end * kTreeUnit, 0, (pl.unit - end) * kTreeUnit);
        std::memcpy(base + pl.unit * kTreeUnit, p.buffer.data(), p.buffer.units() * kTreeUnit);
        end = pl.unit + p.buffer.units();
        p.root = detail::relocated(p.root, pl.unit);
        if (p.split) {
            // Leaf children are in this buffer; inner children's refs are their Pieces' roots (relocated below).
            NodeRef* child = reinterpret_cast<StaticNode<N>*>(base + p.root.index() * kTreeUnit)->child;
            for (int i = 0; i < N; ++i)
                if (child[i].is_leaf()) child[i] = detail::relocated(child[i], pl.unit);
        } else {
            detail::relocate_subtree<N>(base, p.root, pl.unit);
        }
        held -= p.buffer.capacity();
        p.buffer.release();
        peak_bytes = std::max(peak_bytes, held + end * kTreeUnit);
    }
    std::memset(base + end * kTreeUnit, 0, lines * sizeof(TreeLine) - end * kTreeUnit);
    // Inner children of split Pieces: their Pieces' relocated roots, in slot order.
    for (const auto& pl : placed) {
        Piece& p = *pl.piece;
        if (!p.split) continue;
        NodeRef* child = reinterpret_cast<StaticNode<N>*>(base + p.root.index() * kTreeUnit)->child;
        size_t k = 0;
        for (int i = 0; i < N; ++i)
            if (child[i].is_inner()) child[i] = p.children[k++]->root;
    }
    return root->root;
}

}  // namespace stbvh
