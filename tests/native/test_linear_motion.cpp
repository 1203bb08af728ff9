// Straight-line motion sampled at many steps (issue 12, issue 9's translate finding): splitting the time of a
// primitive that moves linearly cannot shrink its bounds, so the MBSAH counts it as one active segment
// (BuildConfig::count_linear_motion_once) and the builder makes no temporal splits for it. With the paper's count
// (one per active segment) it does; rotation keeps counting every segment.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "random_scene.h"
#include "stbvh/builder/build_accel.h"
#include "tree_walk.h"

namespace stbvh {
namespace {

enum class Motion { Translate, Rotate, Breathe };

/// A soup of `n` triangles over 6 steps: translating along a straight line, turning half a turn about y, or
/// breathing (each triangle shrinks to half its size about its centre mid-shutter and grows back: every step's box
/// inside the line between the end boxes, but not on it).
std::shared_ptr<Scene> moving_soup(Motion motion, int n = 4000) {
    std::mt19937 rng(9);
    std::vector<Vec3f> pts;
    std::vector<uint32_t> idx;
    test::make_soup(rng, n, 4.0f, pts, idx);
    const uint32_t steps = 6;
    MotionGeometry g;
    g.steps = steps;
    g.num_vertices = uint32_t(pts.size());
    g.num_prims = uint32_t(idx.size() / 3);
    g.indices = idx;
    g.positions.resize(size_t(steps) * pts.size());
    for (uint32_t k = 0; k < steps; ++k) {
        const float u = float(k) / float(steps - 1);
        for (size_t v = 0; v < pts.size(); ++v) {
            const size_t t = v - v % 3;
            const Vec3f centre = (pts[t] + pts[t + 1] + pts[t + 2]) / 3.0f;
            Vec3f& out = g.positions[k * pts.size() + v];
            if (motion == Motion::Translate) out = pts[v] + Vec3f(6.0f, 1.0f, -3.0f) * u;
            else if (motion == Motion::Rotate) out = test::rotate(pts[v], Vec3f(0, 1, 0), 3.14159265f * u);
            else out = centre + (pts[v] - centre) * (1.0f - 0.5f * std::sin(3.14159265f * u));
        }
    }
    g.finalize();
    auto scene = std::make_shared<Scene>();
    scene->geometries.push_back(std::move(g));
    return scene;
}

TEST(LinearMotion, LinearBoundsReportStraightTranslationOnly) {
    const auto translating = moving_soup(Motion::Translate, 200), turning = moving_soup(Motion::Rotate, 200),
               breathing = moving_soup(Motion::Breathe, 200);
    size_t linear_translating = 0, linear_turning = 0, linear_breathing = 0;
    for (uint32_t p = 0; p < 200; ++p) {
        bool linear = false;
        prim_linear_bounds(translating->geometries[0], p, {0.0f, 1.0f}, &linear);
        linear_translating += linear;
        prim_linear_bounds(turning->geometries[0], p, {0.0f, 1.0f}, &linear);
        linear_turning += linear;
        prim_linear_bounds(breathing->geometries[0], p, {0.0f, 1.0f}, &linear);
        linear_breathing += linear;
    }
    EXPECT_EQ(linear_translating, 200u);
    EXPECT_EQ(linear_turning, 0u);
    EXPECT_EQ(linear_breathing, 0u);
}

TEST(LinearMotion, TranslationBuildsNoTemporalNodesAndHitsAsBruteForce) {
    const auto scene = moving_soup(Motion::Translate);
    BuildConfig cfg;
    cfg.parallel_threshold = 256;
    EXPECT_EQ(test::build_tree<8>(*scene, cfg).counts.temporal_nodes, 0u);
    BuildConfig paper = cfg;
    paper.count_linear_motion_once = false;
    EXPECT_GT(test::build_tree<8>(*scene, paper).counts.temporal_nodes, 0u) << "the paper's count splits linear motion in time";

    auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});
    auto accel = build_accel(scene, cfg);
    const std::vector<Ray> rays = test::make_random_rays(*scene, 10, 3000);
    size_t hits = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
        Hit a, b;
        accel->intersect(rays[i], a);
        brute->intersect(rays[i], b);
        ASSERT_EQ(a.geom_id, b.geom_id) << "ray " << i;
        ASSERT_EQ(a.prim_id, b.prim_id) << "ray " << i;
        ASSERT_EQ(a.t, b.t) << "ray " << i;
        hits += a.valid();
    }
    EXPECT_GT(hits, rays.size() / 4);
}

TEST(LinearMotion, RotationStillSplitsInTime) {
    BuildConfig cfg;
    cfg.parallel_threshold = 256;
    EXPECT_GT(test::build_tree<8>(*moving_soup(Motion::Rotate), cfg).counts.temporal_nodes, 0u);
}

}  // namespace
}  // namespace stbvh
