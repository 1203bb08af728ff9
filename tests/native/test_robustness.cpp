// Numerical stability on hard cases: geometry far from the origin, huge motion with tiny primitives,
// axis-aligned (flat) moving geometry hit by axis-parallel rays, degenerate triangles, very short
// lifetimes. In every case the STBVH must agree with brute force bit for bit and must not lose hits.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "random_scene.h"
#include "stbvh/builder/build_accel.h"

namespace stbvh {
namespace {

/// Compare every method/width against brute force; returns how many rays hit.
size_t expect_agreement(std::shared_ptr<Scene> scene, const std::vector<Ray>& rays, const char* what) {
    auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});
    size_t hits = 0;
    for (BuildMethod m : {BuildMethod::Stbvh, BuildMethod::PerSegment}) {
        for (int w : {4, 8}) {
            BuildConfig cfg;
            cfg.method = m;
            cfg.width = w;
            auto accel = build_accel(scene, cfg);
            hits = 0;
            for (size_t i = 0; i < rays.size(); ++i) {
                Hit a, b;
                accel->intersect(rays[i], a);
                brute->intersect(rays[i], b);
                EXPECT_EQ(a.geom_id, b.geom_id) << what << " " << build_method_name(m) << " w" << w << " ray " << i;
                EXPECT_EQ(a.prim_id, b.prim_id) << what << " ray " << i;
                EXPECT_EQ(a.t, b.t) << what << " ray " << i;
                EXPECT_EQ(accel->occluded(rays[i]), b.valid()) << what << " occluded, ray " << i;
                if (::testing::Test::HasFailure()) return hits;
                hits += b.valid();
            }
        }
    }
    return hits;
}

/// Shift every vertex of a scene by `offset`.
void translate(Scene& scene, Vec3f offset) {
    for (auto& g : scene.geometries)
        for (auto& p : g.positions) p = p + offset;
}

TEST(Robustness, FarFromTheOrigin) {
    for (float far : {1.0e4f, 1.0e5f}) {
        auto scene = std::make_shared<Scene>(test::make_random_scene(51));
        translate(*scene, Vec3f(far, -0.5f * far, 0.25f * far));
        const std::vector<Ray> rays = test::make_random_rays(*scene, 52, 3000);
        const size_t hits = expect_agreement(scene, rays, "far");
        EXPECT_GT(hits, rays.size() / 4) << "offset " << far;
    }
}

TEST(Robustness, HugeMotionOfTinyTriangles) {
    // 200 steps; every triangle (size 1e-3) travels along a spiral of radius 1e3 over the shutter.
    auto scene = std::make_shared<Scene>();
    MotionGeometry g;
    g.steps = 200;
    g.num_prims = 64;
    g.num_vertices = 3 * g.num_prims;
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    std::vector<Vec3f> base(g.num_vertices);
    for (uint32_t p = 0; p < g.num_prims; ++p) {
        const Vec3f c(u(rng) * 10, u(rng) * 10, u(rng) * 10);
        for (int k = 0; k < 3; ++k) base[3 * p + k] = c + Vec3f(u(rng), u(rng), u(rng)) * 1e-3f;
    }
    for (uint32_t i = 0; i < g.num_prims * 3; ++i) g.indices.push_back(i);  // was num_vertices * 3: out of range (check_scene)
    g.positions.resize(size_t(g.steps) * g.num_vertices);
    for (uint32_t k = 0; k < g.steps; ++k) {
        const float a = 6.2831853f * 3.0f * float(k) / float(g.steps - 1);
        const Vec3f off(1e3f * std::cos(a), 1e3f * std::sin(a), 50.0f * float(k) / float(g.steps - 1));
        for (uint32_t v = 0; v < g.num_vertices; ++v) g.positions[size_t(k) * g.num_vertices + v] = base[v] + off;
    }
    g.finalize();
    scene->geometries.push_back(std::move(g));
    const std::vector<Ray> rays = test::make_random_rays(*scene, 53, 4000);
    const size_t hits = expect_agreement(scene, rays, "huge motion");
    EXPECT_GT(hits, rays.size() / 4);
}

TEST(Robustness, FlatAxisAlignedMotionAndAxisParallelRays) {
    // Quads in the plane z = 0 sliding along x (zero extent in z: Embree 3.2.1 missed such geometry).
    auto scene = std::make_shared<Scene>();
    MotionGeometry g;
    g.steps = 5;
    const int n = 8;
    g.num_vertices = (n + 1) * (n + 1);
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const uint32_t a = j * (n + 1) + i, b = a + 1, c = a + n + 2, d = a + n + 1;
            g.indices.insert(g.indices.end(), {a, b, c, a, c, d});
        }
    g.num_prims = uint32_t(g.indices.size() / 3);
    for (uint32_t k = 0; k < g.steps; ++k)
        for (int j = 0; j <= n; ++j)
            for (int i = 0; i <= n; ++i) g.positions.push_back(Vec3f(float(i) + 0.5f * float(k * k), float(j), 0.0f));
    g.finalize();
    scene->geometries.push_back(std::move(g));
    std::vector<Ray> rays;
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (int i = 0; i < 3000; ++i) {
        Ray r;
        r.time = i % 10 == 0 ? 0.0f : (i % 10 == 1 ? 1.0f : (i % 10 == 2 ? 0.25f * float(i % 5) : u(rng)));
        r.org = Vec3f(u(rng) * 16.0f, u(rng) * 8.0f, 3.0f);
        r.dir = Vec3f(0.0f, 0.0f, -1.0f);  // exactly axis-parallel: two direction components are zero
        if (i % 3 == 1) r.org.x = std::floor(r.org.x);  // on vertex columns and edges
        rays.push_back(r);
    }
    const size_t hits = expect_agreement(scene, rays, "flat");
    EXPECT_GT(hits, rays.size() / 4);
}

TEST(Robustness, DegenerateTrianglesAndShortLifetimes) {
    test::RandomSceneOptions opt;
    opt.geometries = 6;
    auto scene = std::make_shared<Scene>(test::make_random_scene(61, opt));
    // Collapse some triangles to lines and points, and give geometries very short lifetimes.
    for (size_t gi = 0; gi < scene->geometries.size(); ++gi) {
        MotionGeometry& g = scene->geometries[gi];
        for (uint32_t p = 0; p < g.num_prims; p += 3) {
            g.indices[3 * p + 1] = g.indices[3 * p];                    // a repeated vertex
            if (p + 1 < g.num_prims) g.indices[3 * (p + 1) + 2] = g.indices[3 * (p + 1)];
        }
        if (gi % 2 == 0) g.time_range = TimeRange(0.5f, 0.5f + 1e-6f * float(gi + 1));
        g.finalize();
    }
    std::vector<Ray> rays = test::make_random_rays(*scene, 62, 3000);
    for (size_t i = 0; i < rays.size(); i += 4) rays[i].time = 0.5f;  // inside the short lifetimes
    expect_agreement(scene, rays, "degenerate");
}

TEST(Robustness, HugeCurveSegmentWithANearbyOrigin) {
    // The fuzz finding tests/fuzz/regressions/scene_rays/curve_1e13_nearby_origin: a static curve segment 2.3e13
    // long ending next to the origin. The round-cone solve works in coordinates of size |pb - pa|, which blurs a
    // ray origin 12 units from pb by ~1e6: brute force "hit" the segment at t = 0 where no part of it is (the
    // origin lies 2 units outside its box in x), the STBVH's box test skipped it. Now solutions outside the
    // segment's box are misses for both. Rays aimed at pb's end sphere from around it must agree as well.
    MotionGeometry g;
    g.type = GeometryType::Curves;
    g.steps = 1;
    g.num_vertices = 2;
    g.num_prims = 1;
    g.positions = {Vec3f(-0x1.1p-24f, -0x1.4p+31f, -0x1.494948p+44f), Vec3f(0x1.fd8d7cp-13f, -0x1.ffffd8p-48f, -0x1p-60f)};
    g.radii = {0x1.da6da2p-5f, 0x1.e8b72p-3f};
    g.indices = {0, 1};
    g.finalize();
    MotionGeometry far_triangles;  // more primitives, so that the curve sits below a box test as in the fuzz scene
    far_triangles.steps = 1;
    far_triangles.num_prims = 32;
    far_triangles.num_vertices = 3 * far_triangles.num_prims;
    for (uint32_t i = 0; i < far_triangles.num_vertices; ++i) {
        const float x = 100.0f + float(i / 3) * 2.0f;
        far_triangles.positions.push_back(Vec3f(x + (i % 3 == 1), 100.0f + (i % 3 == 2), 100.0f));
        far_triangles.indices.push_back(i);
    }
    far_triangles.finalize();
    auto scene = std::make_shared<Scene>();
    scene->geometries.push_back(std::move(g));
    scene->geometries.push_back(std::move(far_triangles));

    Ray finding;
    finding.org = Vec3f(0x1.32dba6p+1f, 0x1.0ff2f4p+3f, -0x1.0de86p+3f);
    finding.dir = Vec3f(-0x1.32d3bp-4f, -0x1.0ff2f4p-2f, 0x1.0de86p-2f);
    finding.tfar = 0x1.adadaep+4f;  // stops 4.6 units of |dir| short of the end sphere
    std::vector<Ray> rays{finding};
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (int i = 0; i < 400; ++i) {
        Ray r;
        const Vec3f d(u(rng), u(rng), u(rng));
        r.dir = d;
        r.org = scene->geometries[0].positions[1] - d * (i % 2 ? 32.0f : 4.0f);
        if (i % 3 == 0) r.tfar = i % 2 ? 26.0f : 3.0f;  // short of the end sphere
        rays.push_back(r);
    }
    expect_agreement(scene, rays, "huge curve");
    Hit h;
    EXPECT_FALSE(build_accel(scene, BuildConfig{BuildMethod::Brute})->intersect(finding, h)) << "t " << h.t;
    // Every ray with tfar = inf passes through pb, inside the shape: it must hit (before the fix, which solves
    // relative to the near end, it mostly did not: the solve relative to pa blurred the origin by ~1e6).
    auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});
    size_t unbounded = 0, hits = 0;
    for (const Ray& r : rays)
        if (std::isinf(r.tfar)) ++unbounded, hits += brute->occluded(r);
    EXPECT_EQ(hits, unbounded);
    EXPECT_GT(unbounded, 200u);
}

TEST(Robustness, HugeTriangleWithCancellingDepths) {
    // The fuzz finding tests/fuzz/regressions/scene_rays/triangle_1e10_cancelling_depths: a static triangle 8.6e9 x
    // 1.7e10 with one corner at the origin, and a ray whose origin lies between its corners in depth, 4 units off
    // its plane, with tfar = 1.1e-5. The float distance T / det cancelled to t = -0 (its rounding, ~1e3, far above
    // the true 16.2): brute force "hit" it, the STBVH's box test (the origin is outside the box) did not. Such hits
    // now take t from the plane equation in double: a miss for both here, and the true distance for the rest.
    MotionGeometry g;
    g.steps = 1;
    const Vec3f a(0x1.ff5b18p-48f, 0x1.fc0cp-48f, -0x1.5d823p-48f), b(0x1.18p-48f, 0x1p+33f, -0x1.ebcb2cp-48f),
        c(0x1p+3f, 0x1.4f157cp-48f, 0x1p+34f);
    g.positions = {a, b, c};
    g.indices = {0, 1, 2};
    for (uint32_t i = 0; i < 30; ++i) {  // more primitives, so that the big one sits below a box test
        const float x = 100.0f + float(i) * 2.0f;
        for (int k = 0; k < 3; ++k) g.positions.push_back(Vec3f(x + float(k == 1), 100.0f + float(k == 2), 100.0f));
        for (uint32_t k = 0; k < 3; ++k) g.indices.push_back(3 + 3 * i + k);
    }
    g.num_vertices = uint32_t(g.positions.size());
    g.num_prims = uint32_t(g.indices.size() / 3);
    g.finalize();
    auto scene = std::make_shared<Scene>();
    scene->geometries.push_back(std::move(g));

    Ray finding;
    finding.org = Vec3f(-0x1.f9f9fp-14f, 0x1.18p+29f, 0x1p+33f);
    finding.dir = Vec3f(0x1.f9f9fp-3f, -0x1p+0f, 0x1.1fep-3f);
    finding.tfar = 0x1.80028p-17f;
    std::vector<Ray> rays{finding};
    // Origins 1 to 100 units off the plane, aimed at it at 5 to 22 degrees, so that y (along the triangle) is the
    // depth axis and the origin lies between the corners in depth, as in the finding; every third ray stops halfway.
    // `exact` is the distance to the plane in double. Before the fix 179 of the 200 unbounded rays hit with t off by
    // up to 475 %, 21 missed, and 12 of the 100 halfway rays hit.
    std::vector<double> exact{0.0};
    auto dot3 = [](const double* p, const double* q) { return p[0] * q[0] + p[1] * q[1] + p[2] * q[2]; };
    const double e1[3] = {double(b.x) - a.x, double(b.y) - a.y, double(b.z) - a.z};
    const double e2[3] = {double(c.x) - a.x, double(c.y) - a.y, double(c.z) - a.z};
    const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> U(0.1f, 0.4f), D(1.0f, 100.0f), J(-1.0f, 1.0f);
    for (int i = 0; i < 300; ++i) {
        const float s = U(rng), r = U(rng), side = i % 2 ? 1.0f : -1.0f;
        Ray ray;
        ray.org = a + (b - a) * s + (c - a) * r + Vec3f(side * D(rng), 0.0f, 0.0f);
        ray.dir = Vec3f(-side * U(rng), i % 4 < 2 ? 1.0f : -1.0f, J(rng));
        const double ao[3] = {double(a.x) - ray.org.x, double(a.y) - ray.org.y, double(a.z) - ray.org.z};
        const double d[3] = {ray.dir.x, ray.dir.y, ray.dir.z};
        exact.push_back(dot3(n, ao) / dot3(n, d));
        if (i % 3 == 0) ray.tfar = float(0.5 * exact.back());
        rays.push_back(ray);
    }
    expect_agreement(scene, rays, "huge triangle");
    auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});
    Hit h;
    EXPECT_FALSE(brute->intersect(finding, h)) << "t " << h.t;
    size_t hits = 0;
    for (size_t i = 1; i < rays.size(); ++i) {
        Hit hit;
        const bool expect_hit = std::isinf(rays[i].tfar);
        ASSERT_EQ(brute->intersect(rays[i], hit), expect_hit) << "ray " << i << " t " << hit.t << " exact " << exact[i];
        if (!expect_hit) continue;
        ++hits;
        EXPECT_EQ(hit.prim_id, 0u);
        EXPECT_NEAR(hit.t, exact[i], 1e-6 * exact[i]) << "ray " << i;  // the float T / det was off by ~1e3
    }
    EXPECT_EQ(hits, 200u);
}

TEST(Robustness, HugeSliverPassedBesideIt) {
    // The fuzz finding tests/fuzz/regressions/scene_rays/huge_sliver_1e11_beside_it: a sliver moving over 3 steps from
    // x = -3.4e10 to 5.4e11, within 1e-17 of the plane y = 0 and with z in [-0.5, 0]. The finding's ray crosses that
    // plane at z = 14.3, so it misses the triangle's box, yet the float inside test accepted it (its sheared corners
    // round by ~1e3 here): brute force "hit" it, the STBVH's boxes culled it. Now the plane point must lie in the
    // triangle's box: a miss for both. Of 40 rays aimed at points inside the sliver from 20 units away, along its
    // length as the finding's, 16 hit it at the plane's distance, with or without that check: the float inside test
    // loses the others (the sliver is at most 0.03 wide, its sheared corners round by ~1e3), BVH and brute alike.
    // The same with x and z swapped (the fuzz input decodes so when built by GCC: argument evaluation order).
    const Vec3f steps[3][3] = {
        {{-0x1.fd876cp+34f, -0x1.9190bp-63f, -0x1.61616p-64f}, {0x1.f9fap-62f, -0x1p-57f, -0x1.ff5p-23f}, {0x1.f9fap+38f, 0x1.fcp-61f, -0x1p-1f}},
        {{-0x1.fd876cp+34f, -0x1.e9e908p-63f, -0x1.090908p-63f}, {0x1.cdcdd4p-62f, -0x1.016162p-57f, -0x1.ff5p-23f}, {0x1.f9fap+38f, 0x1.e5e9eap-61f, -0x1p-1f}},
        {{-0x1.fd876cp+34f, -0x1.2120bp-62f, -0x1.61616p-63f}, {0x1.a1a1a8p-62f, -0x1.02c2c2p-57f, -0x1.ff5p-23f}, {0x1.f9fap+38f, 0x1.cfd3d4p-61f, -0x1p-1f}}};
    for (const bool swap_xz : {false, true}) {
        auto P = [&](Vec3f p) { return swap_xz ? Vec3f(p.z, p.y, p.x) : p; };
        MotionGeometry filler;  // so that the sliver sits below a box test
        for (uint32_t i = 0; i < 30; ++i) {
            const float x = 100.0f + float(i) * 2.0f;
            for (int k = 0; k < 3; ++k) filler.positions.push_back(Vec3f(x + float(k == 1), 100.0f + float(k == 2), 100.0f));
            for (uint32_t k = 0; k < 3; ++k) filler.indices.push_back(3 * i + k);
        }
        filler.num_vertices = uint32_t(filler.positions.size());
        filler.num_prims = 30;
        filler.finalize();
        MotionGeometry sliver;
        sliver.steps = 3;
        for (const auto& step : steps)
            for (const Vec3f& p : step) sliver.positions.push_back(P(p));
        sliver.indices = {0, 1, 2};
        sliver.num_vertices = 3;
        sliver.num_prims = 1;
        sliver.finalize();
        auto scene = std::make_shared<Scene>();
        scene->geometries.push_back(std::move(filler));
        scene->geometries.push_back(std::move(sliver));

        const Vec3f dir(-0x1.fbf9fcp-1f, 0x1.f9f9fp-3f, 0x1.2cc5p-2f);
        Ray finding;
        finding.org = P(Vec3f(0x1.fbe5fcp+15f, -0x1.fa49fp+13f, -0x1.2cbb5p+14f));
        finding.dir = P(dir);
        finding.time = 0x1.b3f3ep-13f;
        finding.tfar = 0x1.3f3f3cp+16f;
        std::vector<Ray> rays{finding};
        for (int i = 0; i < 40; ++i) {
            // Step 0's sliver at x: z runs from the edge a-c to the edge b-c; aim at the middle, from 20 units back.
            const float x = float(1e9 * (1 + 12 * i));
            const double za = -0.5 * (x + 0x1.fd876cp+34) / (0x1.f9fap+38 + 0x1.fd876cp+34), zb = -0.5 * x / 0x1.f9fap+38;
            Ray ray;
            ray.dir = P(dir);
            ray.time = float(i) / 40.0f;
            ray.org = P(Vec3f(x, -20.0f * dir.y, float(0.5 * (za + zb)) - 20.0f * dir.z));
            rays.push_back(ray);
        }
        const size_t hits = expect_agreement(scene, rays, swap_xz ? "huge sliver, x and z swapped" : "huge sliver");
        auto brute = build_accel(scene, BuildConfig{BuildMethod::Brute});
        Hit h;
        EXPECT_FALSE(brute->intersect(finding, h)) << "t " << h.t << " u " << h.u << " v " << h.v << " swap " << swap_xz;
        size_t aimed_hits = 0;
        for (size_t i = 1; i < rays.size(); ++i) {
            Hit hit;
            if (!brute->intersect(rays[i], hit)) continue;
            ++aimed_hits;
            EXPECT_EQ(hit.geom_id, 1u);
            EXPECT_NEAR(hit.t, 20.0f, 1e-4f) << "ray " << i;
        }
        EXPECT_EQ(hits, aimed_hits);
        EXPECT_EQ(aimed_hits, 16u);
    }
}

TEST(Robustness, TieAtASharedCornerFarFromTheOtherCorners) {
    // The fuzz finding tests/fuzz/regressions/scene_rays/tiny_triangles_tie, reduced: two triangles share the edge
    // from B, 4.9e-4 in front of the ray origin, to A, 130 away, and the ray passes through B. Both compute the same
    // t = 0x1.fffac6p-12, 1.9e-8 short of the exact 2^-11 (the watertight t is accurate to ulps of the far corners'
    // depth), so brute force keeps the smaller id. With a leaf each (min_leaf_size 1, as before issue 12's default of
    // 4), the STBVH met prim 1 first and pruned prim 0's box, whose exact entry 2^-11 lies beyond that t (tie_margin).
    const Vec3f A(0x1p-47f, -0x1.0941d4p-7f, 0x1.35359p+1f), B(-0x1.395e4p-53f, -0x1.d72166p-61f, -0x1.ffffc2p+6f),
        C(0x1p-47f, 0x1.5b14p-48f, 0x1.4f1718p-48f), D(-0x1.5d823p-48f, 0x1.fc0d8p-57f, 0x1.ffff5cp-48f);
    Ray ray;
    ray.org = Vec3f(-0x1.fc0cp-12f, -0x1.ffff5cp-12f, -0x1.00002p+7f);
    ray.dir = Vec3f(0x1.fc0cp-1f, 0x1.ffff5cp-1f, 1.0f);
    ray.tfar = 0x1.ffff2ep-11f;
    for (bool swap : {false, true}) {
        MotionGeometry g;
        g.steps = 1;
        if (swap) g.positions = {D, B, A, A, B, C};
        else g.positions = {A, B, C, D, B, A};
        g.indices = {0, 1, 2, 3, 4, 5};
        g.num_vertices = 6;
        g.num_prims = 2;
        g.finalize();
        auto scene = std::make_shared<Scene>();
        scene->geometries.push_back(std::move(g));
        std::shared_ptr<const Scene> shared = scene;
        Hit expect;
        ASSERT_TRUE(build_accel(shared, BuildConfig{BuildMethod::Brute})->intersect(ray, expect));
        EXPECT_EQ(expect.prim_id, 0u);
        EXPECT_EQ(expect.t, 0x1.fffac6p-12f);
        for (int min_leaf : {1, 4})
            for (int w : {4, 8}) {
                BuildConfig cfg;
                cfg.width = w;
                cfg.min_leaf_size = min_leaf;
                cfg.max_leaf_size = std::max(min_leaf, 1);
                Hit got;
                ASSERT_TRUE(build_accel(shared, cfg)->intersect(ray, got));
                EXPECT_EQ(got.prim_id, expect.prim_id) << "swap " << swap << " min_leaf " << min_leaf << " w" << w;
                EXPECT_EQ(got.t, expect.t);
                EXPECT_EQ(got.u, expect.u);
                EXPECT_EQ(got.v, expect.v);
            }
    }
}

}  // namespace
}  // namespace stbvh
