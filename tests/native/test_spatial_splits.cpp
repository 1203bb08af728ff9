// SBVH spatial splits of static triangles (builder/spatial_split.h): on a soup of small overlapping triangles and on
// long thin triangles, the tree references some triangles more than once (within the duplication budget), stores
// them in inline static leaf blocks, every point of every triangle lies in the bounds of some leaf holding it (the
// chopped bounds cover the triangle), and hits and any-hit answers equal brute force's bit for bit at widths 4 and 8.

#include <gtest/gtest.h>

#include <map>
#include <random>

#include "random_scene.h"
#include "stbvh/builder/build_accel.h"
#include "tree_walk.h"

namespace stbvh {
namespace {

/// The test scenes: a soup, slivers, and slivers beside moving geometry and curves (a random scene).
std::vector<std::shared_ptr<Scene>> test_scenes() {
    auto soup = std::make_shared<Scene>(), slivers = std::make_shared<Scene>();
    soup->geometries.push_back(test::triangle_soup(3000, 1.0f, 0.15f, 1));
    slivers->geometries.push_back(test::triangle_slivers(2000, 1.0f, 0.5f, 2.0f, 0.005f, 0.02f, 2));
    test::RandomSceneOptions opt;
    opt.step_counts = {1, 3, 2};
    opt.curves = true;
    opt.extent = 1.5f;
    auto mixed = std::make_shared<Scene>(test::make_random_scene(3, opt));
    mixed->geometries.push_back(test::triangle_slivers(1500, 1.0f, 0.5f, 2.0f, 0.005f, 0.02f, 4));
    return {soup, slivers, mixed};
}

/// Every leaf occurrence of every static triangle, with the box its path allows (the intersection of the bounds of
/// all its ancestors' slots), and the number of references in leaves.
template <int N>
struct LeafBoxes {
    std::map<std::pair<uint32_t, uint32_t>, std::vector<BBox3f>> boxes;
    size_t references = 0;

    LeafBoxes(const Scene& scene, const Bvh<N>& bvh) {
        walk(scene, bvh, bvh.root, {0.0f, 1.0f}, BBox3f(Vec3f(-INFINITY), Vec3f(INFINITY)));
    }

    /// A static triangle's part in a leaf lies in every ancestor slot's bounds at every time of the slot's range:
    /// each slot's bounds are taken at the centre of its range.
    void walk(const Scene& scene, const Bvh<N>& bvh, NodeRef ref, TimeRange range, BBox3f allowed) {
        if (ref.is_leaf()) {
            references += ref.leaf_count();
            for (uint64_t k = 0; k < ref.leaf_count(); ++k) {
                const PrimEntry e = bvh.leaf_entry(ref, k);
                const MotionGeometry& g = scene.geometries[e.geom_id];
                if (g.type == GeometryType::Triangles && g.steps == 1) boxes[{e.geom_id, e.prim_id}].push_back(allowed);
            }
            return;
        }
        if (!ref.is_inner()) return;
        for (int i = 0; i < N; ++i) {
            if (bvh.inner(ref).child[i].is_empty()) continue;
            const TimeRange r = bvh.child_range(ref, i, range);
            const BBox3f b = bvh.child_bounds_at(ref, i, r.center());
            walk(scene, bvh, bvh.inner(ref).child[i], r, BBox3f(max(allowed.lower, b.lower), min(allowed.upper, b.upper)));
        }
    }
};

size_t static_triangle_count(const Scene& scene) {
    size_t n = 0;
    for (const MotionGeometry& g : scene.geometries) n += g.type == GeometryType::Triangles && g.steps == 1 ? g.num_prims : 0;
    return n;
}

/// Checks a tree's leaves (inline blocks, coverage; without temporal nodes also the budget) and returns the number of
/// references in its leaves.
template <int N>
size_t check_tree(const Scene& scene, const BuildConfig& cfg) {
    const Bvh<N> bvh = test::build_tree<N>(scene, cfg);
    const LeafBoxes<N> leaves(scene, bvh);
    EXPECT_GT(bvh.counts.triangle_blocks, 0u) << "static triangles should stay in inline blocks";
    EXPECT_EQ(leaves.boxes.size(), static_triangle_count(scene)) << "every static triangle is in some leaf";
    EXPECT_GE(leaves.references, scene.num_prims());
    if (bvh.counts.temporal_nodes == 0)  // (temporal splits copy references too)
        EXPECT_LE(double(leaves.references), double(cfg.spatial_budget) * double(scene.num_prims())) << "the budget holds";
    // Coverage: points of every static triangle (vertices, edge points, interior) lie in some leaf's allowed box.
    std::mt19937 rng(9);
    for (const auto& [key, boxes] : leaves.boxes) {
        const MotionGeometry& g = scene.geometries[key.first];
        const Vec3f a = g.position(0, g.vertex(key.second, 0)), b = g.position(0, g.vertex(key.second, 1)),
                    c = g.position(0, g.vertex(key.second, 2));
        BBox3f tri(a);
        tri.extend(b), tri.extend(c);
        for (int s = 0; s < 40; ++s) {
            float u = test::uniform(rng, 0, 1), v = test::uniform(rng, 0, 1);
            if (s < 3) u = s == 1, v = s == 2;                    // the vertices
            else if (s < 9) v = s < 6 ? 0.0f : 1.0f - u;          // points on two edges
            if (u + v > 1.0f) u = 1.0f - u, v = 1.0f - v;
            const Vec3f p = min(max(a + (b - a) * u + (c - a) * v, tri.lower), tri.upper);
            const float tol = 4.0f * FLT_EPSILON * std::max({std::fabs(p.x), std::fabs(p.y), std::fabs(p.z)});
            bool covered = false;
            for (const BBox3f& box : boxes)
                covered |= BBox3f(box.lower - Vec3f(tol), box.upper + Vec3f(tol)).contains(p);
            if (covered) continue;
            ADD_FAILURE() << "triangle " << key.first << "/" << key.second << " point " << s << " (" << p.x << ", " << p.y
                                 << ", " << p.z << ") lies in none of its " << boxes.size() << " leaves";
            return leaves.references;
        }
    }
    return leaves.references;
}

TEST(SpatialSplits, DuplicateWithinBudgetAndCoverEveryTriangle) {
    for (const auto& scene : test_scenes()) {
        BuildConfig cfg;
        cfg.parallel_threshold = 64;
        cfg.spatial_min_refs = 16;  // these scenes are small; and every overlap tried (the soup too)
        cfg.spatial_node_overlap = 0.0f;
        BuildConfig no = cfg, tight = cfg;
        no.spatial_splits = false;
        tight.spatial_budget = 1.05f;
        const size_t none8 = check_tree<8>(*scene, no), none4 = check_tree<4>(*scene, no);
        EXPECT_GT(check_tree<8>(*scene, cfg), none8) << "spatial splits should reference some triangles twice";
        EXPECT_GT(check_tree<4>(*scene, cfg), none4);
        const size_t tight8 = check_tree<8>(*scene, tight);
        if (scene->geometries.size() == 1) {  // static only: no temporal splits, references = primitives + duplicates
            EXPECT_EQ(none8, scene->num_prims()) << "without spatial splits every primitive is referenced once";
            EXPECT_LE(tight8, size_t(1.05 * double(scene->num_prims())));
        }
        if (::testing::Test::HasFatalFailure()) return;
    }
}

TEST(SpatialSplits, HitsEqualBruteForceBitForBit) {
    for (const auto& scene : test_scenes()) {
        auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});
        std::vector<Ray> rays = test::make_random_rays(*scene, 17, 2500);
        // Rays from inside the scene too: the soup's and the slivers' own interior.
        std::mt19937 rng(18);
        for (int i = 0; i < 1000; ++i) {
            Ray r;
            r.org = Vec3f(test::uniform(rng, -1, 1), test::uniform(rng, -1, 1), test::uniform(rng, -1, 1));
            r.dir = test::random_unit(rng);
            r.time = test::uniform(rng, 0, 1);
            rays.push_back(r);
        }
        for (int w : {4, 8}) {
            BuildConfig cfg;
            cfg.width = w;
            cfg.parallel_threshold = 64;
            cfg.spatial_min_refs = 16;
            cfg.spatial_node_overlap = 0.0f;
            auto accel = build_accel(scene, cfg);
            size_t hits = 0;
            for (size_t i = 0; i < rays.size(); ++i) {
                Hit a, b;
                accel->intersect(rays[i], a);
                brute->intersect(rays[i], b);
                ASSERT_EQ(a.geom_id, b.geom_id) << "width " << w << " ray " << i;
                ASSERT_EQ(a.prim_id, b.prim_id) << "width " << w << " ray " << i;
                ASSERT_EQ(accel->occluded(rays[i]), b.valid()) << "width " << w << " ray " << i;
                if (!b.valid()) continue;
                ++hits;
                ASSERT_EQ(a.t, b.t) << "width " << w << " ray " << i;
                ASSERT_EQ(a.u, b.u) << "width " << w << " ray " << i;
                ASSERT_EQ(a.v, b.v) << "width " << w << " ray " << i;
            }
            EXPECT_GT(hits, rays.size() / 3);
        }
    }
}

}  // namespace
}  // namespace stbvh
