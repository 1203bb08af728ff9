// Tree invariants of the STBVH on random scenes: every active segment of every primitive lies inside
// every ancestor's interpolated bounds over that ancestor's time range; time ranges nest; the leaves
// holding a primitive cover its whole lifetime (temporal splits partition time, nothing is lost). Static triangles
// may be chopped by spatial splits; their coverage is tested in test_spatial_splits.cpp.

#include <gtest/gtest.h>

#include <map>

#include "random_scene.h"
#include "tree_walk.h"

namespace stbvh {
namespace {

template <int N>
class InvariantChecker {
   public:
    InvariantChecker(const Scene& scene, const Bvh<N>& bvh) : scene_(scene), bvh_(bvh) {}

    void run() {
        ASSERT_FALSE(bvh_.root.is_empty());
        walk(bvh_.root, {0.0f, 1.0f});
        if (::testing::Test::HasFatalFailure()) return;
        // Every primitive is reachable at every time of its lifetime.
        size_t prims = 0;
        for (uint32_t g = 0; g < scene_.geometries.size(); ++g) prims += scene_.geometries[g].num_prims;
        ASSERT_EQ(coverage_.size(), prims) << "some primitive is in no leaf";
        for (auto& [key, ranges] : coverage_) {
            std::sort(ranges.begin(), ranges.end(), [](TimeRange a, TimeRange b) { return a.lower < b.lower; });
            const TimeRange life = intersect(scene_.geometries[key.first].time_range, {0.0f, 1.0f});
            float covered = ranges.front().lower;
            ASSERT_LE(covered, life.lower) << "prim " << key.first << "/" << key.second << " missing at its start";
            for (const TimeRange& r : ranges) {
                ASSERT_LE(r.lower, covered) << "prim " << key.first << "/" << key.second << " has a gap at " << covered;
                covered = std::max(covered, r.upper);
            }
            ASSERT_GE(covered, life.upper) << "prim " << key.first << "/" << key.second << " missing at its end";
        }
    }
    size_t checks = 0, leaves = 0;

   private:
    struct Slot {
        NodeRef node;
        int child;
    };

    void walk(NodeRef ref, TimeRange range) {
        if (ref.is_leaf()) return check_leaf(ref, range);
        ASSERT_TRUE(ref.is_inner());
        const StaticNode<N>& node = bvh_.inner(ref);
        for (int i = 0; i < N; ++i) {
            if (node.child[i].is_empty()) continue;
            const TimeRange r = bvh_.child_range(ref, i, range);
            ASSERT_GE(r.lower, range.lower) << "child time range must nest in its parent's";
            ASSERT_LE(r.upper, range.upper) << "child time range must nest in its parent's";
            ASSERT_LT(r.lower, r.upper);
            path_.push_back({ref, i});
            walk(node.child[i], r);
            path_.pop_back();
            if (::testing::Test::HasFatalFailure()) return;
        }
    }

    void check_leaf(NodeRef ref, TimeRange range) {
        ++leaves;
        for (uint64_t k = 0; k < ref.leaf_count(); ++k) {
            const PrimEntry e = bvh_.leaf_entry(ref, k);
            coverage_[{e.geom_id, e.prim_id}].push_back(range);
            const MotionGeometry& g = scene_.geometries[e.geom_id];
            const TimeRange live = intersect(range, g.time_range);
            ASSERT_FALSE(live.is_empty()) << "leaf holds a primitive that is not alive in its time range";
            // Spatial splits chop static triangles (each leaf bounds only its part): test_spatial_splits.cpp checks
            // that the leaves holding one cover all of it.
            if (g.type == GeometryType::Triangles && g.steps == 1) continue;
            // Sample the live range densely, plus every time step inside it.
            std::vector<float> times;
            for (int i = 0; i <= 24; ++i) times.push_back(live.lower + live.size() * float(i) / 24.0f);
            for (uint32_t s = 0; s < g.steps && g.steps > 1; ++s) {
                const float ts = g.time_range.lower + g.time_range.size() * float(s) / float(g.segments());
                if (ts >= live.lower && ts <= live.upper) times.push_back(ts);
            }
            for (float t : times) {
                const SegmentLookup seg = g.segment_at(t);
                for (uint32_t c = 0; c < g.verts_per_prim(); ++c) {
                    const uint32_t v = g.vertex(e.prim_id, c);
                    const Vec3f p = g.position_at(seg, v);
                    const float r = g.type == GeometryType::Curves ? g.radius_at(seg, v) : 0.0f;
                    for (const Slot& s : path_) {
                        const BBox3f box = bvh_.child_bounds_at(s.node, s.child, t);
                        ASSERT_TRUE(box.contains(BBox3f(p - Vec3f(r), p + Vec3f(r))))
                            << "prim " << e.geom_id << "/" << e.prim_id << " (steps " << g.steps << ") at t " << t
                            << " outside an ancestor at depth " << (&s - path_.data()) << ": p = (" << p.x << ", "
                            << p.y << ", " << p.z << "), box lower (" << box.lower.x << ", " << box.lower.y << ", "
                            << box.lower.z << ") upper (" << box.upper.x << ", " << box.upper.y << ", " << box.upper.z
                            << ")";
                        ++checks;
                    }
                }
            }
        }
    }

    const Scene& scene_;
    const Bvh<N>& bvh_;
    std::vector<Slot> path_;
    std::map<std::pair<uint32_t, uint32_t>, std::vector<TimeRange>> coverage_;
};

template <int N>
void check_scene(uint32_t seed, bool curves, bool temporal_splits) {
    test::RandomSceneOptions opt;
    opt.curves = curves;
    opt.prims_per_geometry = 60;
    const Scene scene = test::make_random_scene(seed, opt);
    BuildConfig cfg;
    cfg.width = N;
    cfg.temporal_splits = temporal_splits;
    cfg.parallel_threshold = 64;  // exercise the parallel path on small scenes
    const Bvh<N> bvh = test::build_tree<N>(scene, cfg);
    if (temporal_splits) {
        EXPECT_GT(bvh.counts.temporal_nodes, 0u) << "curved motion should produce temporal splits";
    }
    InvariantChecker<N> checker(scene, bvh);
    checker.run();
    EXPECT_GT(checker.checks, 10000u);
}

TEST(BvhInvariants, Width8Triangles) { check_scene<8>(1, false, true); }
TEST(BvhInvariants, Width4Triangles) { check_scene<4>(2, false, true); }
TEST(BvhInvariants, Width8Curves) { check_scene<8>(3, true, true); }
TEST(BvhInvariants, Width4CurvesNoTemporalSplits) { check_scene<4>(4, true, false); }

}  // namespace
}  // namespace stbvh
