// Linear bounds of a primitive over a time range (paper figure 4) must contain the primitive at every
// time inside the range, in floating point, for curved motion; segment counts follow the segment rule.

#include <gtest/gtest.h>

#include <random>

#include "random_scene.h"
#include "stbvh/motion/linear_bounds.h"

namespace stbvh {
namespace {

/// Random prim ranges to check: whole shutter, sub-ranges, tiny ranges, ranges ending on steps.
std::vector<TimeRange> test_ranges(std::mt19937& rng, const MotionGeometry& g) {
    std::vector<TimeRange> r = {{0.0f, 1.0f}, {0.0f, 0.5f}, {0.5f, 1.0f}, g.time_range};
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (int i = 0; i < 6; ++i) {
        float a = u(rng), b = u(rng);
        if (a > b) std::swap(a, b);
        if (b - a < 1e-4f) b = std::min(1.0f, a + 1e-3f);
        r.push_back({a, b});
    }
    if (g.steps > 2) {  // between two interior steps
        const float dt = g.time_range.size() / float(g.segments());
        r.push_back({g.time_range.lower + dt, g.time_range.lower + 2 * dt});
    }
    return r;
}

/// Box of the primitive at time t (interpolated vertices, exactly as the intersector computes them).
BBox3f prim_box_at(const MotionGeometry& g, uint32_t prim, float t) {
    const SegmentLookup s = g.segment_at(t);
    BBox3f b;
    for (uint32_t c = 0; c < g.verts_per_prim(); ++c) {
        const uint32_t v = g.vertex(prim, c);
        const Vec3f p = g.position_at(s, v);
        const float r = g.type == GeometryType::Curves ? g.radius_at(s, v) : 0.0f;
        b.extend(BBox3f(p - Vec3f(r), p + Vec3f(r)));
    }
    return b;
}

TEST(LinearBounds, ConservativeForCurvedMotionAtHundredsOfTimesPerSegment) {
    test::RandomSceneOptions opt;
    opt.curves = true;
    opt.prims_per_geometry = 12;
    const Scene scene = test::make_random_scene(7, opt);
    std::mt19937 rng(3);
    size_t checks = 0;
    for (const MotionGeometry& g : scene.geometries) {
        for (uint32_t prim = 0; prim < g.num_prims; ++prim) {
            for (TimeRange range : test_ranges(rng, g)) {
                const TimeRange live = intersect(range, g.time_range);
                if (live.is_empty()) continue;
                const LBBox3f lb = prim_linear_bounds(g, prim, range);
                const LBBox3f global = lb.global(range);
                const int samples = 300 * int(std::max(1u, active_segment_count(g, range)));
                for (int i = 0; i <= samples; ++i) {
                    const float t = live.lower + live.size() * float(i) / float(samples);
                    const BBox3f box = prim_box_at(g, prim, t);
                    const BBox3f local = lb.interpolate((t - range.lower) / range.size());
                    // The global form, evaluated as traversal does: lower + t * (lower1 - lower0).
                    const Vec3f dl = global.bounds1.lower - global.bounds0.lower;
                    const Vec3f du = global.bounds1.upper - global.bounds0.upper;
                    const BBox3f trav(global.bounds0.lower + dl * t, global.bounds0.upper + du * t);
                    ASSERT_TRUE(local.contains(box)) << "geom steps " << g.steps << " prim " << prim << " t " << t
                                                     << " range [" << range.lower << ", " << range.upper << "]";
                    ASSERT_TRUE(trav.contains(box)) << "global bounds, steps " << g.steps << " t " << t;
                    ++checks;
                }
            }
        }
    }
    EXPECT_GT(checks, 100000u);
}

TEST(LinearBounds, ExactLerpForOneSegmentAndTightAtStepTimes) {
    MotionGeometry g;
    g.steps = 2;
    g.num_vertices = 3;
    g.num_prims = 1;
    g.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {10, 0, 0}, {11, 0, 0}, {10, 1, 0}};
    g.indices = {0, 1, 2};
    g.finalize();
    const LBBox3f lb = prim_linear_bounds(g, 0, {0.0f, 1.0f});
    EXPECT_NEAR(lb.bounds0.lower.x, 0.0f, 1e-4f);
    EXPECT_NEAR(lb.bounds1.lower.x, 10.0f, 1e-4f);
    EXPECT_NEAR(lb.bounds1.upper.x, 11.0f, 1e-4f);
    // Curved 3-step motion: out and back; the middle step pushes the upper bound out.
    g.steps = 3;
    g.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {10, 0, 0}, {11, 0, 0}, {10, 1, 0},
                   {0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    g.finalize();
    const LBBox3f c = prim_linear_bounds(g, 0, {0.0f, 1.0f});
    EXPECT_NEAR(c.bounds0.upper.x, 11.0f, 1e-4f);  // shifted up by the violation at t = 0.5
    EXPECT_NEAR(c.bounds1.upper.x, 11.0f, 1e-4f);
    EXPECT_NEAR(c.bounds0.lower.x, 0.0f, 1e-4f);
}

TEST(LinearBounds, ActiveSegmentsFollowTheSegmentRule) {
    MotionGeometry g;
    g.steps = 5;  // 4 segments over [0.2, 0.6]: boundaries 0.2, 0.3, 0.4, 0.5, 0.6
    g.time_range = {0.2f, 0.6f};
    g.finalize();
    EXPECT_EQ(active_segment_count(g, {0.0f, 1.0f}), 4u);
    EXPECT_EQ(active_segment_count(g, {0.0f, 0.2f}), 0u);
    EXPECT_EQ(active_segment_count(g, {0.6f, 1.0f}), 0u);
    EXPECT_EQ(active_segment_count(g, {0.3f, 0.4f}), 1u);
    EXPECT_EQ(active_segment_count(g, {0.25f, 0.45f}), 3u);
    EXPECT_EQ(active_segment_count(g, {0.4f, 1.0f}), 2u);
    const SegmentLookup at_end = g.segment_at(0.6f);
    EXPECT_EQ(at_end.index, 3u);
    EXPECT_FLOAT_EQ(at_end.fraction, 1.0f);
    EXPECT_FALSE(g.alive(0.6f));  // half-open lifetime
    EXPECT_TRUE(g.alive(0.2f));
    MotionGeometry s;
    s.finalize();
    EXPECT_EQ(active_segment_count(s, {0.3f, 0.4f}), 1u);
    EXPECT_TRUE(s.alive(1.0f));  // an end of 1 includes t = 1
}

}  // namespace
}  // namespace stbvh
