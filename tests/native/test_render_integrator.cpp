// The path tracer and renderer over a test-only brute-force accel: furnace, light irradiance,
// determinism across thread counts.
#include <gtest/gtest.h>

#include <cmath>

#include "stbvh/render/renderer.h"

using namespace stbvh;
using namespace stbvh::render;

namespace {

/// Every triangle tested (Möller–Trumbore) on the vertices interpolated to the ray time.
class BruteTriangles final : public Accel {
   public:
    explicit BruteTriangles(std::shared_ptr<const Scene> s) : Accel(std::move(s)) {}
    bool intersect(const Ray& ray, Hit& hit) const override {
        bool any = false;
        float best = ray.tfar;
        for (uint32_t g = 0; g < scene_->geometries.size(); ++g) {
            const MotionGeometry& geom = scene_->geometries[g];
            if (!geom.alive(ray.time)) continue;
            const SegmentLookup seg = geom.segment_at(ray.time);
            for (uint32_t p = 0; p < geom.num_prims; ++p) {
                const Vec3f a = geom.position_at(seg, geom.vertex(p, 0)), b = geom.position_at(seg, geom.vertex(p, 1)),
                            c = geom.position_at(seg, geom.vertex(p, 2));
                const Vec3f e1 = b - a, e2 = c - a, pv = cross(ray.dir, e2);
                const float det = dot(e1, pv);
                if (std::fabs(det) < 1e-12f) continue;
                const float inv = 1.0f / det;
                const Vec3f tv = ray.org - a;
                const float u = dot(tv, pv) * inv;
                if (u < 0.0f || u > 1.0f) continue;
                const Vec3f qv = cross(tv, e1);
                const float v = dot(ray.dir, qv) * inv;
                if (v < 0.0f || u + v > 1.0f) continue;
                const float t = dot(e2, qv) * inv;
                if (t > ray.tnear && t < best) {
                    best = t;
                    any = true;
                    hit.t = t; hit.u = u; hit.v = v; hit.geom_id = g; hit.prim_id = p; hit.Ng = cross(e1, e2);
                }
            }
        }
        return any;
    }
    bool occluded(const Ray& ray) const override {
        Hit h;
        return intersect(ray, h);
    }
};

MotionGeometry quad(Vec3f c, Vec3f u, Vec3f v, uint32_t material) {
    MotionGeometry g;
    g.steps = 1; g.num_vertices = 4; g.num_prims = 2;
    g.positions = {c - u - v, c + u - v, c + u + v, c - u + v};
    g.indices = {0, 1, 2, 0, 2, 3};
    g.material_ids = {material, material};
    g.finalize();
    return g;
}

/// Closed cube [-1, 1]^3 seen from inside.
std::shared_ptr<Scene> closed_box() {
    auto s = std::make_shared<Scene>();
    for (int a = 0; a < 3; ++a)
        for (int sign : {-1, 1}) {
            Vec3f c(0.0f), u(0.0f), v(0.0f);
            c[a] = float(sign);
            u[(a + 1) % 3] = 1.0f;
            v[(a + 2) % 3] = 1.0f;
            s->geometries.push_back(quad(c, u, v, 0));
        }
    return s;
}

Camera inside_camera(int w, int h) {
    CameraParams p;
    p.width = w; p.height = h; p.clip_start = 0.01f;
    return Camera(p, {Affine{}});
}

double mean_rgb(const RenderImages& img) {
    double m = 0.0;
    for (size_t i = 0; i < img.combined.size(); i += 4) m += img.combined[i] + img.combined[i + 1] + img.combined[i + 2];
    return m / (3.0 * img.combined.size() / 4);
}

}  // namespace

TEST(RenderIntegrator, ClosedFurnaceFollowsCyclesBounceCounting) {
    // Emission 1, albedo 0.5 everywhere: L = sum_{k=0}^{N+1} 0.5^k for max_bounces N (Cycles:
    // diffuse 0 -> 1.5, 1 -> 1.75, 4 -> 1.96875).
    auto scene = closed_box();
    auto accel = std::make_shared<BruteTriangles>(scene);
    MaterialTable mats;
    mats.materials.push_back({Vec3f(0.5f), Vec3f(1.0f)});
    for (int n : {0, 1, 4}) {
        RenderSettings s;
        s.samples = 64; s.integrator.max_bounces = n; s.integrator.rr_min_bounce = 100;
        Renderer r(accel, inside_camera(16, 16), mats, {}, s);
        r.render_all();
        double expect = 0.0;
        for (int k = 0; k <= n + 1; ++k) expect += std::pow(0.5, k);
        // Neighbouring bounce counts differ by >= 0.5^6 = 0.0156; the noise of the mean is ~0.0015.
        EXPECT_NEAR(mean_rgb(r.resolve(false)), expect, 0.005) << "max_bounces " << n;
    }
}

TEST(RenderIntegrator, ClosedFurnaceWithRussianRoulette) {
    auto accel = std::make_shared<BruteTriangles>(closed_box());
    MaterialTable mats;
    mats.materials.push_back({Vec3f(0.8f), Vec3f(1.0f)});
    RenderSettings s;
    s.samples = 64; s.integrator.max_bounces = 8; s.integrator.rr_min_bounce = 1;
    Renderer r(accel, inside_camera(16, 16), mats, {}, s);
    r.render_all();
    double expect = 0.0;
    for (int k = 0; k <= 9; ++k) expect += std::pow(0.8, k);
    EXPECT_NEAR(mean_rgb(r.resolve(false)), expect, 0.04);  // one bounce less would be 0.13 lower
}

TEST(RenderIntegrator, PointLightOverPlane) {
    auto scene = std::make_shared<Scene>();
    scene->geometries.push_back(quad({0, 0, 0}, {10, 0, 0}, {0, 10, 0}, 0));
    auto accel = std::make_shared<BruteTriangles>(scene);
    MaterialTable mats;
    mats.materials.push_back({Vec3f(1.0f), Vec3f(0.0f)});
    Light l;
    l.type = LightType::Point; l.strength = Vec3f(100.0f); l.radius = 0.25f; l.position = {0, 0, 2};
    CameraParams p;
    p.type = CameraType::Orthographic; p.width = 4; p.height = 4; p.ortho_scale = 0.04f;
    Affine cam;
    cam.m[2][3] = 5.0f;
    RenderSettings s;
    s.samples = 64; s.filter = FilterType::Box;
    Renderer r(accel, Camera(p, {cam}), mats, {l}, s);
    r.render_all();
    const double E = 100.0 / (4 * M_PI * (4.0 + 0.0625));
    EXPECT_NEAR(mean_rgb(r.resolve(false)), E / M_PI, 0.01 * E / M_PI);
}

TEST(RenderRenderer, DeterministicAcrossThreadsAndPasses) {
    auto accel = std::make_shared<BruteTriangles>(closed_box());
    MaterialTable mats;
    mats.materials.push_back({Vec3f(0.6f, 0.5f, 0.4f), Vec3f(0.3f)});
    auto run = [&](int threads, int pass, uint32_t seed, double budget) {
        RenderSettings s;
        s.samples = 8; s.threads = threads; s.seed = seed; s.tile_size = 3;
        Renderer r(accel, inside_camera(10, 7), mats, {}, s);
        int calls = 0;
        while (r.samples_done() < 8) { r.render_pass(pass, budget); ++calls; }
        EXPECT_DOUBLE_EQ(r.progress(), 1.0);
        return std::make_pair(r.resolve(false).combined, calls);
    };
    const auto a = run(1, 8, 1, 1e9), b = run(2, 3, 1, 1e9), c = run(2, 8, 2, 1e9);
    // A zero time budget renders one tile per call (12 tiles x 8 rounds of 1 sample).
    const auto d = run(2, 1, 1, 0.0);
    EXPECT_EQ(a.first, b.first);
    EXPECT_EQ(a.first, d.first);
    EXPECT_GE(d.second, 12 * 8 / 2);
    EXPECT_NE(a.first, c.first);
}

TEST(RenderRenderer, RejectsBadSettings) {
    auto accel = std::make_shared<BruteTriangles>(closed_box());
    RenderSettings s;
    s.samples = 0;
    EXPECT_THROW(Renderer(accel, inside_camera(4, 4), MaterialTable{}, {}, s), std::invalid_argument);
    s.samples = 1; s.filter_width = 0.0f;
    EXPECT_THROW(Renderer(accel, inside_camera(4, 4), MaterialTable{}, {}, s), std::invalid_argument);
}
