// The builder writes the tree in its final order (tree_pieces.h): the tree is byte for byte the one built into
// per-kind arrays and moved into depth-first order afterwards (depth_first_layout.h), for moving, static, curve and
// two-step scenes, widths 4 and 8, forced large leaves, many parallel Pieces and any thread count; and the build
// holds less memory at its peak than the old path's two copies of the tree.

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cstring>

#include "random_scene.h"
#include "stbvh/builder/build_accel.h"
#include "tree_walk.h"

namespace stbvh {
namespace {

template <int N>
Bvh<N> build(const Scene& scene, BuildConfig cfg, bool final_order, int threads) {
    cfg.width = N;
    cfg.write_in_final_order = final_order;
    tbb::task_arena arena(threads);
    return arena.execute([&] { return test::build_tree<N>(scene, cfg); });
}

void expect_same_counts(const TreeCounts& a, const TreeCounts& b) {
    EXPECT_EQ(a.static_nodes, b.static_nodes);
    EXPECT_EQ(a.spatial_nodes, b.spatial_nodes);
    EXPECT_EQ(a.temporal_nodes, b.temporal_nodes);
    EXPECT_EQ(a.prims, b.prims);
    EXPECT_EQ(a.triangle_blocks, b.triangle_blocks);
    EXPECT_EQ(a.two_step_blocks, b.two_step_blocks);
}

/// The tree written in final order equals the arrays-then-layout tree, byte for byte, at 1 and 2 threads.
template <int N>
void same_tree(const Scene& scene, const BuildConfig& cfg, const char* what) {
    SCOPED_TRACE(what);
    const Bvh<N> old_tree = build<N>(scene, cfg, false, 1);
    ASSERT_GT(old_tree.memory.size(), 0u);
    for (int threads : {1, 2}) {
        SCOPED_TRACE(threads);
        const Bvh<N> t = build<N>(scene, cfg, true, threads);
        EXPECT_EQ(t.root.bits, old_tree.root.bits);
        expect_same_counts(t.counts, old_tree.counts);
        ASSERT_EQ(t.memory.size(), old_tree.memory.size());
        EXPECT_EQ(std::memcmp(t.memory.data(), old_tree.memory.data(), t.memory.size() * sizeof(TreeLine)), 0);
    }
}

Scene moving_scene(uint32_t seed, bool curves, int geometries = 14, int prims = 300) {
    test::RandomSceneOptions opt;
    opt.geometries = geometries;
    opt.prims_per_geometry = prims;
    opt.curves = curves;
    return test::make_random_scene(seed, opt);
}

Scene static_scene(uint32_t seed, uint32_t steps) {
    test::RandomSceneOptions opt;
    opt.geometries = 12;
    opt.prims_per_geometry = 800;
    opt.step_counts = {steps};
    opt.partial_lifetimes = false;
    return test::make_random_scene(seed, opt);
}

TEST(FinalOrder, MovingScenesAreTheLayoutsTreeByteForByte) {
    BuildConfig cfg;
    cfg.parallel_threshold = 64;  // many parallel Pieces, split nodes at several levels
    for (uint32_t seed : {1u, 2u}) {
        const Scene scene = moving_scene(seed, seed == 2);
        same_tree<8>(scene, cfg, "w8");
        same_tree<4>(scene, cfg, "w4");
    }
    same_tree<8>(moving_scene(3, true), BuildConfig{}, "default threshold");
}

TEST(FinalOrder, StaticAndTwoStepScenesAreTheLayoutsTreeByteForByte) {
    BuildConfig cfg;
    cfg.parallel_threshold = 128;
    cfg.spatial_min_refs = 64;  // spatial splits (duplicated references) in small sets too
    same_tree<8>(static_scene(4, 1), cfg, "static, inline blocks, spatial splits");
    same_tree<4>(static_scene(5, 1), cfg, "static w4");
    same_tree<8>(static_scene(6, 2), cfg, "two-step blocks");
    BuildConfig indexed = cfg;
    indexed.inline_static_triangles = indexed.inline_two_step_triangles = false;
    same_tree<8>(static_scene(7, 1), indexed, "primitive entries");
}

TEST(FinalOrder, LargeLeavesAndRootLeavesAreTheLayoutsTreeByteForByte) {
    BuildConfig cfg;
    cfg.max_depth = 2;         // the depth limit forces large leaves
    cfg.leaf_count_limit = 5;  // ... which become nodes over slices, nested
    cfg.parallel_threshold = 64;
    same_tree<8>(moving_scene(8, true), cfg, "forced large leaves w8");
    same_tree<4>(moving_scene(9, false), cfg, "forced large leaves w4");
    const Scene tiny = moving_scene(10, false, 1, 3);  // the root is a leaf
    same_tree<8>(tiny, BuildConfig{}, "root leaf");
    BuildConfig one = cfg;
    one.max_depth = 1;  // the root a large leaf
    same_tree<8>(moving_scene(11, false), one, "root large leaf");
}

TEST(FinalOrder, HitsEqualBruteForceAndPeakIsBelowTwoTrees) {
    auto scene = std::make_shared<Scene>(moving_scene(12, true, 21, 1500));
    BuildConfig cfg;
    auto accel = build_accel(scene, cfg);
    cfg.write_in_final_order = false;
    auto old_accel = build_accel(scene, cfg);
    const AccelStats& s = accel->stats();
    const AccelStats& o = old_accel->stats();
    EXPECT_EQ(s.bytes, o.bytes);
    EXPECT_EQ(s.nodes, o.nodes);
    EXPECT_EQ(s.sah_cost, o.sah_cost);
    std::printf("peak build bytes: final order %zu, arrays then layout %zu, tree %zu, peak references %zu\n",
                s.peak_build_bytes, o.peak_build_bytes, s.bytes, s.peak_reference_bytes);
    EXPECT_LT(s.peak_build_bytes, o.peak_build_bytes);
    EXPECT_LT(s.peak_build_bytes, 2 * s.bytes);
    EXPECT_GE(s.peak_build_bytes, s.bytes);
    EXPECT_LT(s.peak_reference_bytes, s.peak_build_bytes);  // the tree's buffers are not counted as references

    auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});
    const std::vector<Ray> rays = test::make_random_rays(*scene, 112, 3000);
    for (size_t i = 0; i < rays.size(); ++i) {
        Hit a, b;
        accel->intersect(rays[i], a);
        brute->intersect(rays[i], b);
        ASSERT_EQ(a.geom_id, b.geom_id) << "ray " << i;
        ASSERT_EQ(a.prim_id, b.prim_id) << "ray " << i;
        if (a.valid()) {
            ASSERT_EQ(a.t, b.t) << "ray " << i;
        }
    }
}

}  // namespace
}  // namespace stbvh
