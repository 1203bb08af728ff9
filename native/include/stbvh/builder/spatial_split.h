#pragma once
/// \file Spatial split of a set of static triangles (SBVH: Stich, Friedrich, Dietrich, HPG 2009). Space, not the
/// primitive list, is cut at a plane; a triangle crossing it is referenced on both sides, each reference bounded by
/// the part of the triangle on its side ("chopped" bounds: the triangle clipped at the plane, within the reference's
/// box). Tried only on sets of one-step triangles, where the best object split's halves overlap (the split-overlap
/// test), and only while the set has reference budget left (BuildSet::spare: duplicates it may still make).

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <immintrin.h>

#include <algorithm>
#include <cfloat>
#include <cmath>

#include "stbvh/builder/build_set.h"
#include "stbvh/builder/object_split.h"

namespace stbvh {

/// Spatial bins per axis (as Embree's spatial-split builder).
inline constexpr int kSpatialBins = 16;

/// A chosen spatial split: references on the `axis` side below `pos` go left, above go right, crossing go both.
struct SpatialSplit {
    float cost = std::numeric_limits<float>::infinity();  ///< sum over sides of SA * blocks(|X|_s) (times T by caller)
    int axis = -1;
    float pos = 0.0f;     ///< the plane
    float lower = 0.0f;   ///< bin(x) = clamp(int((x - lower) * scale), 0, kSpatialBins - 1)
    float scale = 0.0f;
    int plane = 0;        ///< bins below this index lie left of `pos`
    bool valid() const { return axis >= 0; }
    int bin_of(float x) const { return std::min(std::max(int((x - lower) * scale), 0), kSpatialBins - 1); }
};

/// Bounds of the parts of a static triangle (vertices `v`, reference box `box`) below and above the plane `axis` =
/// `pos`, each within the reference's box (a side the triangle does not reach is empty). The crossing points of its edges are padded by
/// their rounding error (never beyond the edge's own extent), so each side's box holds that side's part exactly.
inline void split_triangle(const Vec3f v[3], const BBox3f& box, int axis, float pos, BBox3f& left, BBox3f& right) {
    left = right = BBox3f();
    for (int c = 0; c < 3; ++c) {
        const Vec3f a = v[c], b = v[(c + 1) % 3];
        if (a[axis] <= pos) left.extend(a);
        if (a[axis] >= pos) right.extend(a);
        if ((a[axis] < pos && b[axis] > pos) || (a[axis] > pos && b[axis] < pos)) {
            const float t = (pos - a[axis]) / (b[axis] - a[axis]);
            BBox3f cut;
            for (int k = 0; k < 3; ++k) {
                const float x = a[k] + t * (b[k] - a[k]);
                const float pad = 16.0f * FLT_EPSILON * std::max(std::fabs(a[k]), std::fabs(b[k])) + FLT_MIN;
                cut.lower[k] = std::max(x - pad, std::min(a[k], b[k]));
                cut.upper[k] = std::min(x + pad, std::max(a[k], b[k]));
            }
            cut.lower[axis] = cut.upper[axis] = pos;
            left.extend(cut), right.extend(cut);
        }
    }
    // Within the reference's own box (it may have been chopped by earlier splits).
    left = BBox3f(max(left.lower, box.lower), min(left.upper, box.upper));
    right = BBox3f(max(right.lower, box.lower), min(right.upper, box.upper));
    if (left.is_empty()) left = BBox3f();
    if (right.is_empty()) right = BBox3f();
}

/// The vertices of static triangle `p`.
inline void triangle_vertices(const Scene& scene, const PrimRef& p, Vec3f v[3]) {
    const MotionGeometry& g = scene.geometries[p.geom_id];
    for (int c = 0; c < 3; ++c) v[c] = g.position(0, g.vertex(p.prim_id, uint32_t(c)));
}

/// A box in SSE registers (lane 3 unused), for the binning loops.
struct SimdBox {
    __m128 lo = _mm_set1_ps(std::numeric_limits<float>::infinity()), hi = _mm_set1_ps(-std::numeric_limits<float>::infinity());
    SimdBox() = default;
    SimdBox(__m128 l, __m128 h) : lo(l), hi(h) {}
    explicit SimdBox(const BBox3f& b) : lo(load(b.lower)), hi(load(b.upper)) {}
    static __m128 load(const Vec3f& v) { return _mm_setr_ps(v.x, v.y, v.z, 0.0f); }
    void extend(__m128 p) { lo = _mm_min_ps(lo, p), hi = _mm_max_ps(hi, p); }
    void extend(const SimdBox& b) { lo = _mm_min_ps(lo, b.lo), hi = _mm_max_ps(hi, b.hi); }
    bool is_empty() const { return (_mm_movemask_ps(_mm_cmple_ps(lo, hi)) & 7) != 7; }
    SimdBox intersect(const SimdBox& b) const { return {_mm_max_ps(lo, b.lo), _mm_min_ps(hi, b.hi)}; }
    BBox3f get() const {
        alignas(16) float l[4], h[4];
        _mm_store_ps(l, lo), _mm_store_ps(h, hi);
        return {Vec3f(l[0], l[1], l[2]), Vec3f(h[0], h[1], h[2])};
    }
};

/// Extend `bins[first..last]` (bin k spans plane(k) to plane(k + 1) on `axis`) by the bounds of the triangle's part
/// in each, within the reference's `box`: the vertices in the bin and the points where the triangle crosses the bin's
/// planes. Not padded: the bins only estimate the split's cost (perform_spatial_split bounds exactly, split_triangle).
template <class Plane>
inline void bin_triangle(const Vec3f v[3], const SimdBox& box, int axis, int first, int last, Plane plane, SimdBox* bins) {
    int o[3] = {0, 1, 2};  // vertex order along the axis
    if (v[o[1]][axis] < v[o[0]][axis]) std::swap(o[0], o[1]);
    if (v[o[2]][axis] < v[o[1]][axis]) std::swap(o[1], o[2]);
    if (v[o[1]][axis] < v[o[0]][axis]) std::swap(o[0], o[1]);
    const float x[3] = {v[o[0]][axis], v[o[1]][axis], v[o[2]][axis]};
    const __m128 p[3] = {SimdBox::load(v[o[0]]), SimdBox::load(v[o[1]]), SimdBox::load(v[o[2]])};
    const __m128 d02 = _mm_sub_ps(p[2], p[0]), d01 = _mm_sub_ps(p[1], p[0]), d12 = _mm_sub_ps(p[2], p[1]);
    SimdBox part;  // the current bin's part: its lower plane's crossing points so far
    int next_vertex = 0;
    for (int b = first; b <= last; ++b) {
        const float upper = b == last ? std::numeric_limits<float>::infinity() : plane(b + 1);
        for (; next_vertex < 3 && x[next_vertex] <= upper; ++next_vertex) part.extend(p[next_vertex]);
        SimdBox next;
        if (upper > x[0] && upper < x[2]) {  // the plane cuts the long edge and one of the short ones
            const __m128 e = _mm_add_ps(p[0], _mm_mul_ps(d02, _mm_set1_ps((upper - x[0]) / (x[2] - x[0]))));
            const __m128 f = upper < x[1] ? _mm_add_ps(p[0], _mm_mul_ps(d01, _mm_set1_ps((upper - x[0]) / (x[1] - x[0]))))
                                          : _mm_add_ps(p[1], _mm_mul_ps(d12, _mm_set1_ps((upper - x[1]) / (x[2] - x[1]))));
            next.extend(e), next.extend(f);
            part.extend(next);
        }
        const SimdBox in_box = part.intersect(box);
        if (!in_box.is_empty()) bins[b].extend(in_box);
        part = next;
    }
}

/// Per-axis spatial bins: chopped bounds, segments entering (first bin) and leaving (last bin), and the same as
/// reference counts (the budget counts references).
struct SpatialBins {
    SimdBox bounds[3][kSpatialBins];
    size_t enter[3][kSpatialBins] = {}, leave[3][kSpatialBins] = {};
    size_t enter_refs[3][kSpatialBins] = {}, leave_refs[3][kSpatialBins] = {};
    void merge(const SpatialBins& o) {
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < kSpatialBins; ++b) {
                bounds[a][b].extend(o.bounds[a][b]);
                enter[a][b] += o.enter[a][b], leave[a][b] += o.leave[a][b];
                enter_refs[a][b] += o.enter_refs[a][b], leave_refs[a][b] += o.leave_refs[a][b];
            }
    }
};

/// Best spatial split of a set of static triangles, among the planes whose duplicates fit the set's budget
/// (BuildSet::spare). Invalid unless SetInfo::static_triangles, or when the best object split `os` leaves
/// its halves overlapping by no more than `min_overlap` (half area; Stich et al.'s alpha times the root's area) or by
/// no more than `node_overlap` times the set's own half area (Embree's second test, 0.2 there).
inline SpatialSplit find_spatial_split(const Scene& scene, const BuildSet& set, const ObjectSplit& os, float min_overlap,
                                       float node_overlap, int block, size_t grain = 4096) {
    SpatialSplit best;
    const size_t n = set.size();
    if (set.spare == 0 || n < 2 || !set.info.static_triangles) return best;
    const BBox3f sb = set.info.lbounds.bounds0;
    const float overlap = os.valid() ? BBox3f(max(os.left_box.lower, os.right_box.lower), min(os.left_box.upper, os.right_box.upper)).half_area()
                                     : std::numeric_limits<float>::infinity();
    if (!(overlap > min_overlap) || !(overlap >= node_overlap * sb.half_area())) return best;
    float scale[3];
    for (int a = 0; a < 3; ++a) {
        const float extent = sb.upper[a] - sb.lower[a];
        scale[a] = extent > 0.0f && std::isfinite(extent) ? float(kSpatialBins) / extent : 0.0f;
    }
    auto bin = [&](int a, float x) { return std::min(std::max(int((x - sb.lower[a]) * scale[a]), 0), kSpatialBins - 1); };
    auto plane = [&](int a, int k) { return sb.lower[a] + float(k) / scale[a]; };
    const PrimRef* refs = set.data();
    auto body = [&](const tbb::blocked_range<size_t>& r, SpatialBins acc) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
            const PrimRef& p = refs[i];
            const BBox3f& box = p.lbounds.bounds0;
            const SimdBox sbox(box);
            Vec3f v[3];
            bool loaded = false;
            for (int a = 0; a < 3; ++a) {
                if (scale[a] == 0.0f) continue;
                const int first = bin(a, box.lower[a]), last = bin(a, box.upper[a]);
                acc.enter[a][first] += p.active_segments, ++acc.enter_refs[a][first];
                acc.leave[a][last] += p.active_segments, ++acc.leave_refs[a][last];
                if (first == last) {
                    acc.bounds[a][first].extend(sbox);
                    continue;
                }
                if (!loaded) triangle_vertices(scene, p, v), loaded = true;
                bin_triangle(v, sbox, a, first, last, [&](int k) { return plane(a, k); }, acc.bounds[a]);
            }
        }
        return acc;
    };
    const SpatialBins bins = n < grain ? body(tbb::blocked_range<size_t>(0, n), SpatialBins{})
                                       : tbb::parallel_reduce(tbb::blocked_range<size_t>(0, n, grain), SpatialBins{}, body,
                                                              [](SpatialBins a, const SpatialBins& b) { a.merge(b); return a; });
    for (int a = 0; a < 3; ++a) {
        if (scale[a] == 0.0f) continue;
        float right_cost[kSpatialBins] = {};
        size_t right_count[kSpatialBins] = {}, right_refs[kSpatialBins] = {};
        BBox3f acc;
        size_t cnt = 0, refs_right = 0;
        for (int b = kSpatialBins - 1; b > 0; --b) {
            acc.extend(bins.bounds[a][b].get());
            cnt += bins.leave[a][b], refs_right += bins.leave_refs[a][b];
            right_cost[b] = acc.half_area() * sah_blocks(cnt, block);
            right_count[b] = cnt, right_refs[b] = refs_right;
        }
        acc = BBox3f();
        cnt = 0;
        size_t refs_left = 0;
        for (int b = 1; b < kSpatialBins; ++b) {
            acc.extend(bins.bounds[a][b - 1].get());
            cnt += bins.enter[a][b - 1], refs_left += bins.enter_refs[a][b - 1];
            if (cnt == 0 || right_count[b] == 0 || refs_left + right_refs[b] - n > set.spare) continue;
            const float cost = acc.half_area() * sah_blocks(cnt, block) + right_cost[b];
            if (cost < best.cost) best = {cost, a, plane(a, b), sb.lower[a], scale[a], b};
        }
    }
    return best;
}

/// Perform a spatial split: the left side gets a new reference array, the right side is written in place
/// (compacted: it never holds more references than the set). References crossing the plane go to both sides with
/// chopped bounds. The budget left after the duplicates is shared in proportion to the sides' sizes.
inline void perform_spatial_split(const Scene& scene, BuildSet& set, const SpatialSplit& split, MemoryCounter* counter,
                                  BuildSet& left, BuildSet& right) {
    auto lrefs = std::make_shared<PrimRefVector>(CountingAllocator<PrimRef>(counter));
    lrefs->reserve(set.size());
    PrimRef* refs = set.data();
    const int a = split.axis;
    size_t kept = 0;
    for (size_t i = 0; i < set.size(); ++i) {
        PrimRef p = refs[i];
        const BBox3f box = p.lbounds.bounds0;
        const int first = split.bin_of(box.lower[a]), last = split.bin_of(box.upper[a]);
        bool to_left = last < split.plane, to_right = first >= split.plane;
        BBox3f l = box, r = box;
        if (!to_left && !to_right) {
            Vec3f v[3];
            triangle_vertices(scene, p, v);
            split_triangle(v, box, a, split.pos, l, r);
            to_left = !l.is_empty(), to_right = !r.is_empty();
            if (!to_left && !to_right) to_left = true, l = box;  // not reached in exact arithmetic; never lose a reference
        }
        if (to_left) {
            PrimRef q = p;
            q.lbounds = LBBox3f(l, l);
            lrefs->push_back(q);
        }
        if (to_right) {
            p.lbounds = LBBox3f(r, r);
            refs[kept++] = p;
        }
    }
    const size_t nl = lrefs->size(), nr = kept, dup = nl + nr - set.size();
    const size_t spare = set.spare - std::min(set.spare, dup);
    left.refs = std::move(lrefs);
    left.begin = 0, left.end = nl;
    right.refs = set.refs;
    right.begin = set.begin, right.end = set.begin + nr;
    left.range = right.range = set.range;
    left.spare = nl + nr ? size_t(double(spare) * double(nl) / double(nl + nr)) : 0;
    right.spare = spare - left.spare;
    left.info = compute_set_info(scene, left.data(), left.size());
    right.info = compute_set_info(scene, right.data(), right.size());
}

}  // namespace stbvh
