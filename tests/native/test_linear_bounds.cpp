// Linear bounds of a primitive over a time range (paper figure 4) must contain the primitive at every
// time inside the range, in floating point, for curved motion; segment counts follow the segment rule.

#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <iterator>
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
                    // ... and with one rounding, as the AVX2 node test's fused multiply-add does.
                    BBox3f fused;
                    for (int a = 0; a < 3; ++a) {
                        fused.lower[a] = std::fma(t, dl[a], global.bounds0.lower[a]);
                        fused.upper[a] = std::fma(t, du[a], global.bounds0.upper[a]);
                    }
                    ASSERT_TRUE(local.contains(box)) << "geom steps " << g.steps << " prim " << prim << " t " << t
                                                     << " range [" << range.lower << ", " << range.upper << "]";
                    ASSERT_TRUE(trav.contains(box)) << "global bounds, steps " << g.steps << " t " << t;
                    ASSERT_TRUE(fused.contains(box)) << "global bounds (fused), steps " << g.steps << " t " << t;
                    ++checks;
                }
            }
        }
    }
    EXPECT_GT(checks, 100000u);
}

/// Traversal's evaluation of global bounds at t (lower or upper plane), fused or not.
float eval_plane(float g0, float g1, float t, bool fused) {
    const float d = g1 - g0;
    return fused ? std::fma(t, d, g0) : g0 + t * d;
}

// The global form of local bounds must stay outside the exact local line at every time of the range, in both
// evaluation forms, also for tiny late ranges (large extrapolation factors |s|) and large offsets; and its slack
// must stay within a few ulps of the magnitudes involved (the old (1 + |s|) padding grew 1000x on such ranges).
TEST(LinearBounds, GlobalFormConservativeAndTightForLateTinyRanges) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    size_t checks = 0;
    double worst_slack = 0.0;  // largest padding at the range ends, in units of FLT_EPSILON * magnitude
    for (int trial = 0; trial < 4000; ++trial) {
        const float offset = std::pow(10.0f, -2.0f + 6.0f * u(rng)) * (u(rng) < 0.5f ? -1.0f : 1.0f);
        const float motion = std::pow(10.0f, -4.0f + 5.0f * u(rng));
        const float width = std::pow(10.0f, -5.0f + 5.0f * u(rng));
        const float r0 = std::min(u(rng), 1.0f - width);
        const TimeRange range{r0, trial % 4 == 0 ? 1.0f : std::min(1.0f, r0 + width)};
        if (!(range.size() > 0.0f)) continue;
        BBox3f b0, b1;
        for (int a = 0; a < 3; ++a) {
            const float lo0 = offset + motion * (u(rng) - 0.5f), lo1 = offset + motion * (u(rng) - 0.5f);
            b0.lower[a] = lo0, b0.upper[a] = lo0 + motion * u(rng);
            b1.lower[a] = lo1, b1.upper[a] = lo1 + motion * u(rng);
        }
        const LBBox3f local(b0, b1);
        const LBBox3f global = local.global(range);
        for (int i = 0; i <= 64; ++i) {
            float t = range.lower + range.size() * float(i) / 64.0f;
            t = std::min(std::max(t, range.lower), range.upper);
            const double f = (double(t) - double(range.lower)) / (double(range.upper) - double(range.lower));
            for (int a = 0; a < 3; ++a) {
                const double lo = double(b0.lower[a]) + f * (double(b1.lower[a]) - double(b0.lower[a]));
                const double hi = double(b0.upper[a]) + f * (double(b1.upper[a]) - double(b0.upper[a]));
                for (bool fused : {false, true}) {
                    ASSERT_LE(double(eval_plane(global.bounds0.lower[a], global.bounds1.lower[a], t, fused)), lo)
                        << "trial " << trial << " t " << t << " range [" << range.lower << ", " << range.upper << "]";
                    ASSERT_GE(double(eval_plane(global.bounds0.upper[a], global.bounds1.upper[a], t, fused)), hi)
                        << "trial " << trial << " t " << t << " range [" << range.lower << ", " << range.upper << "]";
                    ++checks;
                }
            }
        }
        // Slack at the range start, against the magnitudes of the local and global bounds.
        for (int a = 0; a < 3; ++a) {
            const double m = std::max({std::fabs(b0.lower[a]), std::fabs(b1.lower[a]), std::fabs(global.bounds0.lower[a]),
                                       std::fabs(global.bounds1.lower[a])});
            const double at = double(eval_plane(global.bounds0.lower[a], global.bounds1.lower[a], range.lower, false));
            worst_slack = std::max(worst_slack, (double(b0.lower[a]) - at) / (double(FLT_EPSILON) * m));
        }
    }
    EXPECT_GT(checks, 1000000u);
    EXPECT_LT(worst_slack, 40.0) << "padding no longer tight";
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

/// prim_linear_bounds as written before it moved into SSE lanes (paper figure 4, one axis at a time): the
/// reference the SSE form must equal bit for bit.
LBBox3f scalar_prim_linear_bounds(const MotionGeometry& geom, uint32_t prim, TimeRange range, bool* linear) {
    if (linear) *linear = true;
    if (geom.steps == 1) return round_outward(LBBox3f(geom.prim_bounds_at_step(prim, 0)));
    const float r0 = range.lower, r1 = range.upper;
    const float l0 = geom.local_time(r0), l1 = geom.local_time(r1);
    BBox3f b0 = geom.prim_bounds_at_local(prim, l0);
    BBox3f b1 = geom.prim_bounds_at_local(prim, l1);
    if (r1 > r0) {
        const float tb = geom.time_range.lower, step_dt = (geom.time_range.upper - tb) / float(geom.segments());
        const uint32_t kmin = uint32_t(std::floor(l0));
        const uint32_t kmax = std::min(uint32_t(std::ceil(l1)), geom.segments());
        Vec3f lo_shift(0.0f), hi_shift(0.0f), deviation(0.0f);  // deviation: largest |step box - line| per axis
        for (uint32_t k = kmin; k <= kmax; ++k) {
            const float tk = tb + float(k) * step_dt;
            if (!(tk > r0 && tk < r1)) continue;
            const BBox3f bk = geom.prim_bounds_at_step(prim, k);
            const BBox3f bt = lerp(b0, b1, (tk - r0) / (r1 - r0));
            lo_shift = min(lo_shift, bk.lower - bt.lower);
            hi_shift = max(hi_shift, bk.upper - bt.upper);
            deviation = max(deviation, max(abs(bk.lower - bt.lower), abs(bk.upper - bt.upper)));
        }
        if (linear)
            for (int a = 0; a < 3; ++a) {
                const float m = std::max({std::fabs(b0.lower[a]), std::fabs(b0.upper[a]), std::fabs(b1.lower[a]),
                                          std::fabs(b1.upper[a])});
                *linear = *linear && deviation[a] <= 16.0f * FLT_EPSILON * m;
            }
        b0 = BBox3f(b0.lower + lo_shift, b0.upper + hi_shift);
        b1 = BBox3f(b1.lower + lo_shift, b1.upper + hi_shift);
    }
    return round_outward({b0, b1});
}

/// Edge-case coordinates for the bitwise comparison: signed zeros, denormals, huge and tiny magnitudes, each on one
/// axis of every fifth vertex at all its steps (so interpolated positions keep them, -0 included).
void plant_edge_values(Scene& scene, std::mt19937& rng) {
    const float values[] = {0.0f, -0.0f, 1e-40f, -1e-40f, FLT_MIN, -FLT_MIN, 1e30f, -1e30f, 3.0f, -3.0f};
    std::uniform_int_distribution<int> pick(0, int(std::size(values)) - 1);
    for (MotionGeometry& g : scene.geometries)
        for (uint32_t v = 0; v < g.num_vertices; v += 5) {
            const float x = values[pick(rng)];
            for (uint32_t k = 0; k < g.steps; ++k) {
                Vec3f& p = g.positions[size_t(k) * g.num_vertices + v];
                (v % 3 == 0 ? p.x : v % 3 == 1 ? p.y : p.z) = x;
            }
        }
}

TEST(LinearBounds, SseFormEqualsTheScalarFormBitForBit) {
    size_t compared = 0;
    for (uint32_t seed : {11u, 12u, 13u}) {
        test::RandomSceneOptions opt;
        opt.curves = true;
        opt.prims_per_geometry = 30;
        Scene scene = test::make_random_scene(seed, opt);
        std::mt19937 rng(seed);
        if (seed == 13u) plant_edge_values(scene, rng);
        for (const MotionGeometry& g : scene.geometries) {
            if (g.steps < 2) continue;
            for (uint32_t prim = 0; prim < g.num_prims; ++prim)
                for (TimeRange range : test_ranges(rng, g)) {
                    bool lin_sse = false, lin_scalar = false;
                    const LBBox3f a = prim_linear_bounds(g, prim, range, &lin_sse);
                    const LBBox3f b = scalar_prim_linear_bounds(g, prim, range, &lin_scalar);
                    ASSERT_EQ(std::memcmp(&a, &b, sizeof(LBBox3f)), 0)
                        << "seed " << seed << " steps " << g.steps << " prim " << prim << " range [" << range.lower << ", "
                        << range.upper << "]";
                    ASSERT_EQ(lin_sse, lin_scalar) << "seed " << seed << " prim " << prim;
                    ++compared;
                }
        }
    }
    EXPECT_GT(compared, 5000u);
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
