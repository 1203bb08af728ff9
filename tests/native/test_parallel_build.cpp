// The builder's parallel paths give what their serial forms give: the root references and the temporal split's
// re-bounded copy the serial loops' references in order; the in-place partition of large sets every reference on
// its side, the serial figures and, at any thread count, the same order. A whole build makes the same tree, byte
// for byte, at one, two and four threads, and its hits equal brute force's bit for bit.

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstring>

#include "random_scene.h"
#include "stbvh/builder/build_accel.h"
#include "stbvh/builder/parallel_partition.h"
#include "stbvh/builder/rebound_copy.h"
#include "stbvh/builder/root_refs.h"
#include "tree_walk.h"

namespace stbvh {
namespace {

/// A random scene large enough for the parallel paths (sets above 8192 references, temporal splits of large sets).
Scene large_scene(uint32_t seed, bool curves) {
    test::RandomSceneOptions opt;
    opt.geometries = 21;
    opt.prims_per_geometry = 1500;
    opt.curves = curves;
    return test::make_random_scene(seed, opt);
}

PrimRefVector root_refs(const Scene& scene) {
    PrimRefVector refs{CountingAllocator<PrimRef>(nullptr)};
    make_root_refs(scene, {0.0f, 1.0f}, true, refs);
    return refs;
}

/// `any_max_geom`: the geometry with the most segments may be any of the tied ones (partitions accumulate the
/// figures in their own visiting order, as partition_with_info does).
void expect_same_info(const SetInfo& a, const SetInfo& b, const Scene* any_max_geom = nullptr) {
    EXPECT_EQ(std::memcmp(&a.lbounds, &b.lbounds, sizeof(LBBox3f)), 0);
    EXPECT_EQ(std::memcmp(&a.centers, &b.centers, sizeof(BBox3f)), 0);
    EXPECT_EQ(a.segments, b.segments);
    EXPECT_EQ(a.min_segment_size, b.min_segment_size);
    EXPECT_EQ(a.max_segments, b.max_segments);
    if (any_max_geom) EXPECT_EQ(std::max(any_max_geom->geometries[a.max_segments_geom].segments(), 1u), b.max_segments);
    else EXPECT_EQ(a.max_segments_geom, b.max_segments_geom);
    EXPECT_EQ(a.static_bounds, b.static_bounds);
    EXPECT_EQ(a.static_triangles, b.static_triangles);
}

bool same_ref(const PrimRef& a, const PrimRef& b) { return std::memcmp(&a, &b, sizeof(PrimRef)) == 0; }

TEST(ParallelBuild, RootReferencesAreTheSerialLoopsInOrder) {
    const Scene scene = large_scene(11, true);
    const PrimRefVector refs = root_refs(scene);
    size_t k = 0;
    PrimRef p;
    for (uint32_t g = 0; g < scene.geometries.size(); ++g)
        for (uint32_t i = 0; i < scene.geometries[g].num_prims; ++i)
            if (make_prim_ref(scene, g, i, {0.0f, 1.0f}, p, true)) {
                ASSERT_LT(k, refs.size());
                ASSERT_TRUE(same_ref(refs[k++], p)) << "geometry " << g << " primitive " << i;
            }
    EXPECT_EQ(k, refs.size());
}

/// References ordered by (geometry, primitive): the multiset a partition must keep.
std::vector<std::pair<uint32_t, uint32_t>> ids(const PrimRef* refs, size_t n) {
    std::vector<std::pair<uint32_t, uint32_t>> v;
    for (size_t i = 0; i < n; ++i) v.emplace_back(refs[i].geom_id, refs[i].prim_id);
    std::sort(v.begin(), v.end());
    return v;
}

/// A static scene of the same size: its root set has static bounds (the partition's kStaticBounds path).
Scene large_static_scene(uint32_t seed) {
    test::RandomSceneOptions opt;
    opt.geometries = 21;
    opt.prims_per_geometry = 1500;
    opt.step_counts = {1};
    opt.partial_lifetimes = false;
    return test::make_random_scene(seed, opt);
}

/// The in-place partition of `scene`'s root references; kStaticBounds only for a static_bounds root set. The
/// figures are checked against compute_set_info, which merges both ends of every reference.
template <bool kStaticBounds>
void partition_keeps_references_and_figures(const Scene& scene) {
    const PrimRefVector refs = root_refs(scene);
    ASSERT_EQ(compute_set_info(scene, refs.data(), refs.size()).static_bounds, kStaticBounds);
    auto left = [](const PrimRef& p) { return (p.prim_id * 2654435761u >> 7) % 3 == 0; };  // scattered sides
    const size_t want_left = size_t(std::count_if(refs.begin(), refs.end(), left));
    for (size_t block : {size_t(7), size_t(4096), size_t(1) << 20}) {
        PrimRefVector got = refs;
        SetInfo li, ri;
        const size_t nl = parallel_partition_with_info<kStaticBounds>(scene, got.data(), got.size(), left, li, ri, block);
        ASSERT_EQ(nl, want_left) << "block " << block;
        for (size_t i = 0; i < got.size(); ++i) ASSERT_EQ(left(got[i]), i < nl) << "block " << block << " ref " << i;
        EXPECT_EQ(ids(got.data(), got.size()), ids(refs.data(), refs.size())) << "block " << block;
        for (const PrimRef& p : got) {  // references move whole
            const auto q = std::find_if(refs.begin(), refs.end(), [&](const PrimRef& r) {
                return r.geom_id == p.geom_id && r.prim_id == p.prim_id;
            });
            ASSERT_TRUE(q != refs.end() && same_ref(*q, p));
            if (&p - got.data() > 500) break;  // a sample: the search is quadratic
        }
        expect_same_info(li, compute_set_info(scene, got.data(), nl), &scene);
        expect_same_info(ri, compute_set_info(scene, got.data() + nl, got.size() - nl), &scene);
        // The same order at one thread and at four.
        PrimRefVector one = refs, four = refs;
        SetInfo a, b;
        tbb::task_arena(1).execute([&] { parallel_partition_with_info<kStaticBounds>(scene, one.data(), one.size(), left, a, b, block); });
        tbb::task_arena(4).execute([&] { parallel_partition_with_info<kStaticBounds>(scene, four.data(), four.size(), left, a, b, block); });
        for (size_t i = 0; i < refs.size(); ++i) ASSERT_TRUE(same_ref(one[i], four[i])) << "block " << block << " ref " << i;
    }
}

TEST(ParallelBuild, PartitionInPlaceKeepsEveryReferenceWithTheSerialFigures) {
    partition_keeps_references_and_figures<false>(large_scene(12, true));
    partition_keeps_references_and_figures<true>(large_static_scene(14));
}

TEST(ParallelBuild, ReboundCopyIsTheSerialCopy) {
    const Scene scene = large_scene(13, true);  // partial lifetimes: some references are dead in the range
    const PrimRefVector refs = root_refs(scene);
    const TimeRange range(0.0f, 0.375f);
    PrimRefVector want{CountingAllocator<PrimRef>(nullptr)};
    const SetInfo wi = rebound_copy(scene, refs.data(), refs.size(), range, true, want, refs.size() + 1);  // serial path
    ASSERT_LT(want.size(), refs.size());
    ASSERT_GT(want.size(), 0u);
    for (size_t block : {size_t(5), size_t(4096)}) {
        PrimRefVector got{CountingAllocator<PrimRef>(nullptr)};
        const SetInfo gi = rebound_copy(scene, refs.data(), refs.size(), range, true, got, block);
        ASSERT_EQ(got.size(), want.size());
        for (size_t i = 0; i < want.size(); ++i) ASSERT_TRUE(same_ref(got[i], want[i])) << "block " << block << " ref " << i;
        expect_same_info(gi, wi);
    }
}

template <int N>
Bvh<N> build_with_threads(const Scene& scene, int threads) {
    BuildConfig cfg;
    cfg.width = N;
    tbb::task_arena arena(threads);
    return arena.execute([&] { return test::build_tree<N>(scene, cfg); });
}

template <int N>
void same_tree_at_any_thread_count(uint32_t seed, bool curves) {
    auto scene = std::make_shared<Scene>(large_scene(seed, curves));
    const Bvh<N> one = build_with_threads<N>(*scene, 1);
    ASSERT_GT(one.counts.temporal_nodes, 0u) << "the scene should make temporal splits";
    for (int threads : {2, 4}) {
        const Bvh<N> many = build_with_threads<N>(*scene, threads);
        EXPECT_EQ(many.root.bits, one.root.bits) << threads << " threads";
        ASSERT_EQ(many.memory.size(), one.memory.size()) << threads << " threads";
        EXPECT_EQ(std::memcmp(many.memory.data(), one.memory.data(), one.memory.size() * sizeof(TreeLine)), 0) << threads << " threads";
    }
    auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});
    const std::vector<Ray> rays = test::make_random_rays(*scene, seed + 100, 3000);
    for (size_t i = 0; i < rays.size(); ++i) {
        Hit a, b;
        test::tree_intersect(*scene, one, rays[i], a);
        brute->intersect(rays[i], b);
        ASSERT_EQ(a.geom_id, b.geom_id) << "ray " << i;
        ASSERT_EQ(a.prim_id, b.prim_id) << "ray " << i;
        if (!a.valid()) continue;
        ASSERT_EQ(a.t, b.t) << "ray " << i;
        ASSERT_EQ(a.u, b.u) << "ray " << i;
        ASSERT_EQ(a.v, b.v) << "ray " << i;
    }
}

TEST(ParallelBuild, SameTreeAtOneTwoFourThreadsWidth8) { same_tree_at_any_thread_count<8>(21, false); }
TEST(ParallelBuild, SameTreeAtOneTwoFourThreadsWidth4Curves) { same_tree_at_any_thread_count<4>(22, true); }

}  // namespace
}  // namespace stbvh
