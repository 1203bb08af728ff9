// Fast multi-turn rotation (issue 12): a closed sphere spinning three turns over the shutter, and the paper's
// section 3.2 case (small triangles on a circle, two turns). With the paper's binary temporal split alone the
// greedy build degenerates (no single split shrinks the bounds); the look-ahead k-way temporal split keeps the
// MBSAH cost near the per-segment baseline's, and hits stay bit-identical to brute force.

#include <gtest/gtest.h>

#include <random>

#include "random_scene.h"
#include "stbvh/builder/build_accel.h"
#include "tree_walk.h"

namespace stbvh {
namespace {

/// UV sphere of radius 2 (nu x nv, closed) spinning `turns` times about a tilted axis, `steps` steps.
std::shared_ptr<Scene> spinning_sphere(float turns, uint32_t steps, int nu = 40, int nv = 26) {
    std::vector<Vec3f> pts;
    std::vector<uint32_t> idx;
    for (int j = 0; j <= nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const float th = 3.14159265f * float(j) / float(nv), ph = 6.2831853f * float(i) / float(nu);
            pts.push_back(Vec3f(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph)) * 2.0f);
        }
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const uint32_t a = uint32_t(j * nu + i), b = uint32_t(j * nu + (i + 1) % nu), c = b + uint32_t(nu), d = a + uint32_t(nu);
            if (j > 0) idx.insert(idx.end(), {a, b, c});
            if (j < nv - 1) idx.insert(idx.end(), {a, c, d});
        }
    MotionGeometry g;
    g.steps = steps;
    g.num_vertices = uint32_t(pts.size());
    g.num_prims = uint32_t(idx.size() / 3);
    g.indices = idx;
    g.positions.resize(size_t(steps) * pts.size());
    const Vec3f axis = normalize(Vec3f(0.2f, 1.0f, 0.1f));
    for (uint32_t k = 0; k < steps; ++k)
        for (size_t v = 0; v < pts.size(); ++v)
            g.positions[k * pts.size() + v] = test::rotate(pts[v], axis, 6.2831853f * turns * float(k) / float(steps - 1));
    g.finalize();
    auto scene = std::make_shared<Scene>();
    scene->geometries.push_back(std::move(g));
    return scene;
}

/// The paper's case: `n` small triangles uniformly on a circle of radius 5, two turns about it, 33 steps.
std::shared_ptr<Scene> circle(uint32_t n = 3000) {
    std::mt19937 rng(5);
    const uint32_t steps = 33;
    MotionGeometry g;
    g.steps = steps;
    g.num_vertices = 3 * n;
    g.num_prims = n;
    std::vector<Vec3f> local(3 * n);
    for (uint32_t i = 0; i < n; ++i) {
        const float a = 6.2831853f * float(i) / float(n);
        const Vec3f c(5.0f * std::cos(a), test::uniform(rng, -0.1f, 0.1f), 5.0f * std::sin(a));
        for (uint32_t k = 0; k < 3; ++k) local[3 * i + k] = c + test::random_unit(rng) * 0.05f, g.indices.push_back(3 * i + k);
    }
    g.positions.resize(size_t(steps) * 3 * n);
    for (uint32_t k = 0; k < steps; ++k)
        for (uint32_t v = 0; v < 3 * n; ++v)
            g.positions[size_t(k) * 3 * n + v] = test::rotate(local[v], Vec3f(0, 1, 0), 2.0f * 6.2831853f * float(k) / float(steps - 1));
    g.finalize();
    auto scene = std::make_shared<Scene>();
    scene->geometries.push_back(std::move(g));
    return scene;
}

/// Rays from outside and from the centre, at random times and at the tree's split times.
std::vector<Ray> rays(const Scene& scene, const std::vector<float>& split_times, uint32_t seed) {
    std::mt19937 rng(seed);
    std::vector<Ray> out;
    for (int i = 0; i < 3000; ++i) {
        Ray r;
        r.time = i % 5 == 0 && !split_times.empty() ? split_times[size_t(i / 5) % split_times.size()] : test::uniform(rng, 0.0f, 1.0f);
        // Odd rays from the centre in random directions, even rays from outside aimed at a random primitive.
        const MotionGeometry& g = scene.geometries[0];
        r.org = i % 2 ? Vec3f(0.0f) : test::random_unit(rng) * 12.0f;
        r.dir = i % 2 ? test::random_unit(rng)
                      : test::random_point_on_prim(rng, g, test::uniform_int(rng, 0, g.num_prims - 1), r.time) - r.org;
        out.push_back(r);
    }
    return out;
}

/// Each ray's hit in the tree equals brute force's bit for bit (geometry, primitive, t, u, v); returns the hits.
template <int N>
size_t hits_equal_to_brute_force(const std::shared_ptr<Scene>& scene, const Bvh<N>& bvh, const std::vector<Ray>& rs) {
    auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});
    size_t hits = 0;
    for (size_t i = 0; i < rs.size(); ++i) {
        Hit a, b;
        test::tree_intersect(*scene, bvh, rs[i], a);
        brute->intersect(rs[i], b);
        EXPECT_EQ(a.geom_id, b.geom_id) << "ray " << i;
        EXPECT_EQ(a.prim_id, b.prim_id) << "ray " << i;
        EXPECT_EQ(a.t, b.t) << "ray " << i;
        EXPECT_EQ(a.u, b.u) << "ray " << i;
        EXPECT_EQ(a.v, b.v) << "ray " << i;
        if (a.geom_id != b.geom_id || a.prim_id != b.prim_id || a.t != b.t || a.u != b.u || a.v != b.v) break;  // one report
        hits += a.valid();
    }
    return hits;
}

template <int N>
void check(const std::shared_ptr<Scene>& scene, double max_cost_ratio) {
    BuildConfig st, ps;
    st.width = ps.width = N;
    st.parallel_threshold = 64;
    ps.method = BuildMethod::PerSegment;
    BuildConfig off = st;
    off.kway_temporal = 0;
    const double cost = build_accel(scene, st)->stats().sah_cost, base = build_accel(scene, ps)->stats().sah_cost;
    const double paper = build_accel(scene, off)->stats().sah_cost;
    std::printf("MBSAH: stbvh %.2f (binary temporal splits only: %.2f), per_segment %.2f\n", cost, paper, base);
    EXPECT_LT(cost, max_cost_ratio * base) << "the build degenerated (binary temporal splits only: " << paper << ")";

    const Bvh<N> bvh = test::build_tree<N>(*scene, st);
    const std::vector<Ray> rs = rays(*scene, test::temporal_split_times(bvh), 9);
    EXPECT_GT(hits_equal_to_brute_force(scene, bvh, rs), rs.size() / 5);
}

/// Sequential temporal splits (every one lazy, one thread): the build holds the root's reference array and one
/// look-ahead scratch array at most, however many temporal splits lie on a path; the eager build holds more.
/// Hits stay bit-identical to brute force and the tree near the eager one's MBSAH.
void check_sequential(const std::shared_ptr<Scene>& scene, double max_cost_ratio) {
    BuildConfig eager, seq;
    eager.threads = seq.threads = 1;
    seq.sequential_temporal = true;
    seq.sequential_min_refs = 1;
    const AccelStats e = build_accel(scene, eager)->stats(), s = build_accel(scene, seq)->stats();
    std::printf("peak reference bytes: eager %zu, sequential %zu; MBSAH eager %.2f, sequential %.2f\n", e.peak_reference_bytes,
                s.peak_reference_bytes, e.sah_cost, s.sah_cost);
    EXPECT_GT(s.temporal_nodes, 0u);
    EXPECT_LE(s.peak_reference_bytes, 2 * scene->num_prims() * sizeof(PrimRef));
    EXPECT_LT(s.peak_reference_bytes, e.peak_reference_bytes);
    EXPECT_LT(s.sah_cost, max_cost_ratio * e.sah_cost);
    const Bvh<8> bvh = test::build_tree<8>(*scene, seq);
    hits_equal_to_brute_force(scene, bvh, rays(*scene, test::temporal_split_times(bvh), 10));
}

TEST(FastRotation, SequentialTemporalSphere) { check_sequential(spinning_sphere(3.0f, 17), 1.5); }
TEST(FastRotation, SequentialTemporalCircle) { check_sequential(circle(), 1.5); }

TEST(FastRotation, ThreeTurnSphereWidth8) { check<8>(spinning_sphere(3.0f, 17), 1.5); }
TEST(FastRotation, ThreeTurnSphereWidth4) { check<4>(spinning_sphere(3.0f, 17), 1.5); }
TEST(FastRotation, PaperCircleCaseWidth8) { check<8>(circle(), 2.0); }

}  // namespace
}  // namespace stbvh
