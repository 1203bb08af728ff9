// The node test in fused form (fma(plane, rdir, -org * rdir), org * rdir rounded outward) must never cull a
// box the exact ray enters, also where org * rdir cancels badly (origins far from the coordinate origin, boxes
// close to the origin of the ray, grazing rays), in both the fused and the subtract forms and for static and
// the moving code path; next_up / next_down must agree with std::nextafter.

#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <random>

#include "stbvh/traverse/node_intersector.h"

namespace stbvh {
namespace {

/// Exact-enough slab test in long double of the float ray against a box: entry and exit distance.
bool exact_hit(const Ray& r, const BBox3f& b, long double& tn, long double& tf) {
    tn = r.tnear, tf = r.tfar;
    for (int a = 0; a < 3; ++a) {
        const long double o = r.org[a], d = r.dir[a];
        if (d == 0.0L) {
            if (o < b.lower[a] || o > b.upper[a]) return false;
            continue;
        }
        long double t0 = (b.lower[a] - o) / d, t1 = (b.upper[a] - o) / d;
        if (t0 > t1) std::swap(t0, t1);
        tn = std::max(tn, t0), tf = std::min(tf, t1);
    }
    return tn <= tf;
}

TEST(NodeIntersector, NextUpDownMatchNextafter) {
    const float xs[] = {0.0f, -0.0f, 1.0f, -1.0f, FLT_MIN, -FLT_MIN, FLT_TRUE_MIN, -FLT_TRUE_MIN, FLT_MAX, -FLT_MAX,
                        INFINITY, -INFINITY, 3.5e-39f, 1e30f, -7.25e-12f};
    for (float x : xs) {
        EXPECT_EQ(next_up(x), std::nextafter(x, INFINITY)) << x;
        EXPECT_EQ(next_down(x), std::nextafter(x, -INFINITY)) << x;
    }
}

TEST(NodeIntersector, NeverCullsABoxTheExactRayEnters) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    size_t hits = 0;
    for (int trial = 0; trial < 200000; ++trial) {
        const float scale = std::pow(10.0f, -3.0f + 9.0f * u(rng));  // coordinates up to 1e6
        const float size = scale * std::pow(10.0f, -7.0f + 7.0f * u(rng));
        const float reach = scale * std::pow(10.0f, -8.0f + 8.0f * u(rng));  // box to ray origin
        Vec3f centre, org;
        for (int a = 0; a < 3; ++a) centre[a] = scale * (2.0f * u(rng) - 1.0f);
        BBox3f box;
        for (int a = 0; a < 3; ++a) box.lower[a] = centre[a] - size * u(rng), box.upper[a] = centre[a] + size * u(rng);
        // Aim at a point near a corner or an edge (grazing rays) or inside, from an origin `reach` away.
        Vec3f target;
        for (int a = 0; a < 3; ++a) {
            const float w = trial % 3 == 0 ? u(rng) : (u(rng) < 0.5f ? 1e-4f * u(rng) : 1.0f - 1e-4f * u(rng));
            target[a] = box.lower[a] + (box.upper[a] - box.lower[a]) * w;
        }
        for (int a = 0; a < 3; ++a) org[a] = target[a] + reach * (2.0f * u(rng) - 1.0f);
        Ray ray;
        ray.org = org;
        ray.dir = target - org;
        if (trial % 7 == 0) ray.dir[trial % 3] = 0.0f;  // exact-zero component: the subtract form
        ray.time = u(rng);
        long double tn, tf;
        if (!exact_hit(ray, box, tn, tf)) continue;
        ++hits;
        const NodeRay<8> nr(ray);
        alignas(32) SpatialNode<8> node;
        node.clear();
        // Child 0 tested as a static box, child 1 the same box through the moving code path (zero deltas: the
        // moving form's multiply-add is then exact, and the plane values are the static ones).
        node.set(0, NodeRef::empty(), LBBox3f(box));
        node.set(1, NodeRef::empty(), LBBox3f(box));
        alignas(32) float dist[8];
        const float box_far = ray.tfar * kRobustFar;
        const uint32_t s = intersect_node<8, false>(node, nr, box_far, dist);
        ASSERT_TRUE(s & 1u) << "trial " << trial << " culled a box the ray enters at t in [" << double(tn) << ", " << double(tf) << "]";
        const uint32_t m = intersect_node<8, true>(node, nr, box_far, dist);
        ASSERT_TRUE(m & 2u) << "trial " << trial << " (moving form)";
        const uint32_t ref = intersect_node_scalar<8, false>(&node.bounds[0][0], nr, box_far, dist);
        ASSERT_TRUE(ref & 1u) << "trial " << trial << " (scalar reference)";
    }
    EXPECT_GT(hits, 50000u);
}

}  // namespace
}  // namespace stbvh
