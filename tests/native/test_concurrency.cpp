// Concurrency (issue 10; run under ThreadSanitizer by `make test-tsan`): two renders on two accels from two
// threads, closest-hit and any-hit queries on one accel from four threads, and builds while a render runs.
// Each result equals the same work done alone.

#include <gtest/gtest.h>

#include <thread>

#include "random_scene.h"
#include "stbvh/builder/build_accel.h"
#include "stbvh/render/renderer.h"

namespace stbvh {
namespace {

std::shared_ptr<const Accel> build(uint32_t seed, int threads = 2) {
    test::RandomSceneOptions o;
    o.geometries = 6;
    o.prims_per_geometry = 40;
    BuildConfig c;
    c.threads = threads;
    c.parallel_threshold = 32;  // parallel subtrees even for this small scene
    return build_accel(std::make_shared<Scene>(test::make_random_scene(seed, o)), c);
}

std::vector<float> render(const std::shared_ptr<const Accel>& accel) {
    render::CameraParams p;
    p.width = 12, p.height = 9, p.clip_start = 0.01f;
    render::Affine cam;
    cam.m[2][3] = 30.0f;  // 30 units back along +Z, looking down -Z at the scene
    render::MaterialTable mats;
    mats.materials.push_back({Vec3f(0.7f), Vec3f(0.0f)});
    mats.materials.push_back({Vec3f(0.2f), Vec3f(2.0f)});
    render::Light world;
    world.type = render::LightType::World;
    world.strength = Vec3f(0.5f);
    render::RenderSettings s;
    s.samples = 4, s.threads = 2, s.tile_size = 4;
    render::Renderer r(accel, render::Camera(p, {cam}), mats, {world}, s);
    while (r.samples_done() < s.samples) r.render_pass(1, 1e9);
    return r.resolve(false).combined;
}

TEST(Concurrency, TwoRendersOnTwoAccelsFromTwoThreads) {
    const auto a = build(1), b = build(2);
    const std::vector<float> alone_a = render(a), alone_b = render(b);
    std::vector<float> ta, tb;
    std::thread x([&] { ta = render(a); }), y([&] { tb = render(b); });
    x.join(), y.join();
    EXPECT_EQ(ta, alone_a);
    EXPECT_EQ(tb, alone_b);
}

TEST(Concurrency, QueriesOnOneAccelFromFourThreads) {
    const auto accel = build(3);
    const std::vector<Ray> rays = test::make_random_rays(accel->scene(), 4, 2000);
    std::vector<Hit> alone(rays.size());
    std::vector<char> alone_any(rays.size());
    for (size_t i = 0; i < rays.size(); ++i) accel->intersect(rays[i], alone[i]), alone_any[i] = accel->occluded(rays[i]);
    std::vector<std::vector<Hit>> hits(4, std::vector<Hit>(rays.size()));
    std::vector<std::vector<char>> any(4, std::vector<char>(rays.size()));
    std::vector<std::thread> threads;
    for (int k = 0; k < 4; ++k)
        threads.emplace_back([&, k] {
            for (size_t i = 0; i < rays.size(); ++i) accel->intersect(rays[i], hits[k][i]), any[k][i] = accel->occluded(rays[i]);
        });
    for (auto& t : threads) t.join();
    for (int k = 0; k < 4; ++k)
        for (size_t i = 0; i < rays.size(); ++i) {
            ASSERT_EQ(hits[k][i].geom_id, alone[i].geom_id) << k << " " << i;
            ASSERT_EQ(hits[k][i].prim_id, alone[i].prim_id);
            ASSERT_EQ(hits[k][i].t, alone[i].t);
            ASSERT_EQ(any[k][i], alone_any[i]);
        }
}

TEST(Concurrency, BuildsWhileARenderRuns) {
    const auto accel = build(5);
    const std::vector<float> alone = render(accel);
    const auto ref = build(6);
    std::vector<float> image;
    std::thread r([&] { image = render(accel); });
    for (int k = 0; k < 3; ++k) {
        const auto other = build(6);
        EXPECT_EQ(other->stats().nodes, ref->stats().nodes);
        EXPECT_EQ(other->stats().bytes, ref->stats().bytes);
    }
    r.join();
    EXPECT_EQ(image, alone);
}

}  // namespace
}  // namespace stbvh
