// The STBVH (widths 4 and 8) and the per-segment baseline give the same hit as brute force, bit for bit
// (t, u, v, geometry and primitive id), on random rays at random times, times 0 and 1, geometry step
// times and the tree's own temporal-split times; for mixed step counts and partial lifetimes.

#include <gtest/gtest.h>

#include <random>

#include "random_scene.h"
#include "stbvh/builder/build_accel.h"
#include "tree_walk.h"

namespace stbvh {
namespace {

void expect_same_hit(const Hit& a, const Hit& b, size_t i, const Ray& r) {
    ASSERT_EQ(a.geom_id, b.geom_id) << "ray " << i << " time " << r.time << " t " << a.t << " vs " << b.t;
    ASSERT_EQ(a.prim_id, b.prim_id) << "ray " << i << " time " << r.time;
    if (!a.valid()) return;
    ASSERT_EQ(a.t, b.t) << "ray " << i;
    ASSERT_EQ(a.u, b.u) << "ray " << i;
    ASSERT_EQ(a.v, b.v) << "ray " << i;
}

/// Rays aimed at primitives at the given times (e.g. the tree's temporal-split times).
std::vector<Ray> rays_at_times(const Scene& scene, const std::vector<float>& times, uint32_t seed, size_t per_time) {
    std::mt19937 rng(seed);
    std::vector<Ray> rays;
    const BBox3f sb = test::scene_bounds(scene);
    for (float t : times) {
        for (size_t k = 0; k < per_time; ++k) {
            const uint32_t g = test::detail::uniform_int(rng, 0, uint32_t(scene.geometries.size() - 1));
            const MotionGeometry& geom = scene.geometries[g];
            const uint32_t p = test::detail::uniform_int(rng, 0, geom.num_prims - 1);
            const Vec3f target = test::random_point_on_prim(rng, geom, p, t);
            Ray r;
            r.org = sb.center() + test::detail::random_unit(rng) * (length(sb.size()) + 1.0f);
            r.dir = target - r.org;
            r.time = t;
            rays.push_back(r);
        }
    }
    return rays;
}

/// `sequential`: every temporal split lazy (BuildConfig::sequential_temporal, sequential_min_refs 1): the intervals
/// re-bound their parent's slice in place, partial lifetimes leave dead references at its back.
template <int N>
void compare_tree(uint32_t seed, bool curves, bool sequential = false) {
    test::RandomSceneOptions opt;
    opt.curves = curves;
    auto scene = std::make_shared<Scene>(test::make_random_scene(seed, opt));
    BuildConfig cfg;
    cfg.width = N;
    cfg.parallel_threshold = 64;
    cfg.sequential_temporal = sequential;
    cfg.sequential_min_refs = 1;
    const Bvh<N> bvh = test::build_tree<N>(*scene, cfg);
    auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});

    std::vector<Ray> rays = test::make_random_rays(*scene, seed + 100, 6000);
    const std::vector<float> split_times = test::temporal_split_times(bvh);
    ASSERT_FALSE(split_times.empty());
    std::vector<Ray> at_splits = rays_at_times(*scene, split_times, seed + 200, 20);
    rays.insert(rays.end(), at_splits.begin(), at_splits.end());
    size_t hits = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
        Hit a, b;
        test::tree_intersect(*scene, bvh, rays[i], a);
        brute->intersect(rays[i], b);
        expect_same_hit(a, b, i, rays[i]);
        if (::testing::Test::HasFatalFailure()) return;
        hits += a.valid();
    }
    EXPECT_GT(hits, rays.size() / 4) << "the rays should hit often";
}

TEST(BvhVsBrute, Width8MixedSteps) { compare_tree<8>(11, false); }
TEST(BvhVsBrute, Width4MixedSteps) { compare_tree<4>(12, false); }
TEST(BvhVsBrute, Width8Curves) { compare_tree<8>(13, true); }
TEST(BvhVsBrute, Width4Curves) { compare_tree<4>(14, true); }
TEST(BvhVsBrute, Width8SequentialTemporal) { compare_tree<8>(15, true, true); }
TEST(BvhVsBrute, Width4SequentialTemporal) { compare_tree<4>(16, false, true); }

/// Through the public entry point: every method and width, intersect and occluded.
TEST(BvhVsBrute, AllMethodsThroughBuildAccel) {
    test::RandomSceneOptions opt;
    opt.curves = true;
    auto scene = std::make_shared<Scene>(test::make_random_scene(21, opt));
    auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});
    const std::vector<Ray> rays = test::make_random_rays(*scene, 22, 4000);
    for (BuildMethod m : {BuildMethod::Stbvh, BuildMethod::PerSegment}) {
        for (int w : {4, 8}) {
            BuildConfig cfg;
            cfg.method = m;
            cfg.width = w;
            auto accel = build_accel(scene, cfg);
            EXPECT_GT(accel->stats().nodes, 0u);
            EXPECT_GT(accel->stats().sah_cost, 0.0);
            for (size_t i = 0; i < rays.size(); ++i) {
                Hit a, b;
                accel->intersect(rays[i], a);
                brute->intersect(rays[i], b);
                expect_same_hit(a, b, i, rays[i]);
                ASSERT_EQ(accel->occluded(rays[i]), b.valid()) << build_method_name(m) << " ray " << i;
                if (::testing::Test::HasFatalFailure()) return;
            }
        }
    }
}

TEST(BvhVsBrute, SequentialTemporalOnlyAboveItsThreshold) {
    auto scene = std::make_shared<Scene>(test::make_random_scene(31));
    BuildConfig a, b;
    a.parallel_threshold = b.parallel_threshold = 64;
    b.sequential_temporal = true;
    b.sequential_min_refs = int(scene->num_prims()) + 1;  // no set is large enough: the eager build's tree
    auto pa = build_accel(scene, a), pb = build_accel(scene, b);
    EXPECT_GT(pa->stats().temporal_nodes, 0u);
    EXPECT_EQ(pa->stats().nodes, pb->stats().nodes);
    EXPECT_EQ(pa->stats().bytes, pb->stats().bytes);
    EXPECT_DOUBLE_EQ(pa->stats().sah_cost, pb->stats().sah_cost);
}

TEST(BvhVsBrute, StaticOnlyAndSingleStepCountsBuild) {
    test::RandomSceneOptions opt;
    opt.step_counts = {1};
    auto scene = std::make_shared<Scene>(test::make_random_scene(41, opt));
    auto accel = build_accel(scene, BuildConfig{});
    EXPECT_EQ(accel->stats().temporal_nodes, 0u) << "static geometry never needs temporal splits";
    auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});
    for (const Ray& r : test::make_random_rays(*scene, 42, 2000)) {
        Hit a, b;
        accel->intersect(r, a);
        brute->intersect(r, b);
        ASSERT_EQ(a.prim_id, b.prim_id);
        ASSERT_EQ(a.t, b.t);
    }
}

}  // namespace
}  // namespace stbvh

namespace stbvh {
namespace {

/// Trees of widths 4 and 8 over `scene` hold inline blocks (`inline_blocks(bvh)` counts them) and primitive
/// entries both, and their hits and any-hit answers equal brute force's bit for bit on `rays`.
template <class InlineBlocks>
void check_inline_leaves(const std::shared_ptr<Scene>& scene, const std::vector<Ray>& rays, InlineBlocks inline_blocks) {
    auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});
    for (int w : {4, 8}) {
        BuildConfig cfg;
        cfg.width = w;
        cfg.parallel_threshold = 64;
        size_t blocks = 0, entries = 0;
        if (w == 8) {
            const Bvh<8> bvh = test::build_tree<8>(*scene, cfg);
            blocks = inline_blocks(bvh), entries = bvh.counts.prims;
        } else {
            const Bvh<4> bvh = test::build_tree<4>(*scene, cfg);
            blocks = inline_blocks(bvh), entries = bvh.counts.prims;
        }
        EXPECT_GT(blocks, 0u) << "width " << w << ": the triangles should be stored inline";
        EXPECT_GT(entries, 0u) << "width " << w << ": other geometry keeps primitive entries";
        auto accel = build_accel(scene, cfg);
        size_t hits = 0;
        for (size_t i = 0; i < rays.size(); ++i) {
            Hit a, b;
            accel->intersect(rays[i], a);
            brute->intersect(rays[i], b);
            expect_same_hit(a, b, i, rays[i]);
            ASSERT_EQ(accel->occluded(rays[i]), b.valid()) << "ray " << i;
            if (::testing::Test::HasFatalFailure()) return;
            hits += a.valid();
        }
        EXPECT_GT(hits, rays.size() / 4);
    }
}

/// Static triangles living over the whole shutter go into inline leaf blocks (NodeRef::LeafTriangles); the
/// rest (moving, partial lifetimes, curves) stays in primitive-entry leaves. Hits and any-hit answers stay
/// bit-identical to brute force for both leaf kinds, at widths 4 and 8.
TEST(BvhVsBrute, InlineStaticTriangleLeaves) {
    test::RandomSceneOptions opt;
    opt.step_counts = {1, 1, 3, 1, 17};
    opt.curves = true;
    opt.partial_lifetimes = true;
    auto scene = std::make_shared<Scene>(test::make_random_scene(51, opt));
    check_inline_leaves(scene, test::make_random_rays(*scene, 52, 5000), [](const auto& bvh) { return bvh.counts.triangle_blocks; });
}

/// Two-step triangles living over the whole shutter go into inline two-step blocks (NodeRef::LeafTwoStepTriangles),
/// interpolated in registers; two-step geometry with a partial lifetime, more steps, curves and leaves mixing kinds
/// keep primitive entries. Hits and any-hit answers stay bit-identical to brute force at widths 4 and 8, at random
/// times, times 0, -0 and 1.
TEST(BvhVsBrute, InlineTwoStepTriangleLeaves) {
    test::RandomSceneOptions opt;
    opt.step_counts = {2, 2, 1, 3, 2};
    opt.curves = true;
    opt.partial_lifetimes = true;
    auto scene = std::make_shared<Scene>(test::make_random_scene(71, opt));
    std::vector<Ray> rays = test::make_random_rays(*scene, 72, 6000);
    for (size_t i = 0; i < rays.size(); i += 10) rays[i].time = -0.0f;
    check_inline_leaves(scene, rays, [](const auto& bvh) { return bvh.counts.two_step_blocks; });
}

/// Largest leaf count in a tree, and whether any leaf count exceeds `limit`.
template <int N>
uint64_t largest_leaf(const Bvh<N>& bvh, NodeRef ref) {
    if (ref.is_leaf()) return ref.leaf_count();
    if (!ref.is_inner()) return 0;
    uint64_t m = 0;
    for (const NodeRef c : bvh.inner(ref).child) m = std::max(m, largest_leaf(bvh, c));
    return m;
}

/// Sets forced into a leaf at the depth limit with more primitives than a leaf reference counts become nodes
/// over several leaves (Embree's createLargeLeaf); the count field never overflows and hits stay exact. The
/// limit is lowered here (the real one is 2^22 - 1) so the test stays small.
TEST(BvhVsBrute, LargeForcedLeavesSplitIntoSeveralLeaves) {
    auto scene = std::make_shared<Scene>(test::make_random_scene(61));
    BuildConfig cfg;
    cfg.max_depth = 1;
    cfg.leaf_count_limit = 5;
    const Bvh<8> bvh = test::build_tree<8>(*scene, cfg);
    EXPECT_LE(largest_leaf(bvh, bvh.root), 5u);
    BuildConfig loose = cfg;
    loose.leaf_count_limit = NodeRef::kMaxLeafCount;
    const Bvh<8> big = test::build_tree<8>(*scene, loose);
    EXPECT_GT(largest_leaf(big, big.root), 5u) << "the depth limit should force large leaves";
    auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});
    const std::vector<Ray> rays = test::make_random_rays(*scene, 62, 3000);
    for (size_t i = 0; i < rays.size(); ++i) {
        Hit a, b;
        test::tree_intersect(*scene, bvh, rays[i], a);
        brute->intersect(rays[i], b);
        expect_same_hit(a, b, i, rays[i]);
        if (::testing::Test::HasFatalFailure()) return;
    }
}

}  // namespace
}  // namespace stbvh
