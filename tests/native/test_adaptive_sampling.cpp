// Cycles' adaptive sampling in the progressive renderer: the schedule (Cycles' auto min samples and
// check counts), the dilation, a flat pixel that converges at the first check while a noisy one
// keeps sampling, independence of thread count and pass sizes, threshold 0 = no adaptive sampling,
// and the time limit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>

#include "stbvh/builder/build_accel.h"
#include "stbvh/render/renderer.h"

using namespace stbvh;
using namespace stbvh::render;

namespace {

MotionGeometry quad(Vec3f c, Vec3f u, Vec3f v, uint32_t material) {
    MotionGeometry g;
    g.steps = 1; g.num_vertices = 4; g.num_prims = 2;
    g.positions = {c - u - v, c + u - v, c + u + v, c - u + v};
    g.indices = {0, 1, 2, 0, 2, 3};
    g.material_ids = {material, material};
    g.finalize();
    return g;
}

/// Seen from above: the left half of the floor emits 1 and reflects nothing (every sample is exactly 1);
/// the right half is diffuse, lit only by an emissive wall standing just outside the frame (noisy).
struct FlatAndNoisy {
    std::shared_ptr<const Accel> accel;
    MaterialTable mats;
    Camera camera;
    static constexpr int W = 32, H = 16;
    FlatAndNoisy() : camera(make_camera()) {
        auto s = std::make_shared<Scene>();
        s->geometries.push_back(quad({-1, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0));     // x in [-2, 0]: flat emitter
        s->geometries.push_back(quad({1, 0, 0}, {1, 0, 0}, {0, 1, 0}, 1));      // x in [0, 2]: diffuse
        s->geometries.push_back(quad({2.2f, 0, 0.5f}, {0, 0, 0.5f}, {0, 1, 0}, 2));  // the wall emitter, x = 2.2
        BuildConfig c;
        c.threads = 1;
        accel = build_accel(s, c);
        mats.materials.push_back({Vec3f(0.0f), Vec3f(1.0f)});
        mats.materials.push_back({Vec3f(0.8f), Vec3f(0.0f)});
        mats.materials.push_back({Vec3f(0.0f), Vec3f(4.0f)});
    }
    static Camera make_camera() {
        CameraParams p;
        p.type = CameraType::Orthographic; p.width = W; p.height = H; p.ortho_scale = 4.0f;  // x in [-2, 2]
        Affine cam;
        cam.m[2][3] = 5.0f;  // looking down -Z
        return Camera(p, {cam});
    }
    RenderSettings settings(float threshold) const {
        RenderSettings s;
        s.samples = 512; s.adaptive_threshold = threshold; s.tile_size = 8; s.filter = FilterType::Box;
        return s;
    }
};

}  // namespace

TEST(AdaptiveSampling, ScheduleFollowsCycles) {
    const AdaptiveSchedule off = AdaptiveSchedule::from_settings(0.0f, 0);
    EXPECT_FALSE(off.use);
    EXPECT_FALSE(off.check_after(16));
    // Cycles' comment: threshold 0.1 -> 32, 0.01 -> 64, 0.001 -> 128 automatic min samples.
    EXPECT_EQ(AdaptiveSchedule::from_settings(0.1f, 0).min_samples, 32);
    EXPECT_EQ(AdaptiveSchedule::from_settings(0.001f, 0).min_samples, 128);
    const AdaptiveSchedule a = AdaptiveSchedule::from_settings(0.01f, 0);
    EXPECT_TRUE(a.use);
    EXPECT_EQ(a.min_samples, 64);
    EXPECT_FLOAT_EQ(a.threshold, 0.05f);
    // need_filter(sample index): index > 64 and index % 16 == 15: after 80, 96, ... samples.
    EXPECT_FALSE(a.check_after(64));
    EXPECT_FALSE(a.check_after(79));
    EXPECT_TRUE(a.check_after(80));
    EXPECT_FALSE(a.check_after(88));
    EXPECT_TRUE(a.check_after(96));
    EXPECT_EQ(a.next_check(0), 80);
    EXPECT_EQ(a.next_check(79), 80);
    EXPECT_EQ(a.next_check(80), 96);
    EXPECT_EQ(a.next_check(81), 96);
    for (int c = 0; c < 300; ++c) {  // next_check is the first count after c that check_after accepts
        int expect = c + 1;
        while (!a.check_after(expect)) ++expect;
        EXPECT_EQ(a.next_check(c), expect) << c;
    }
    // Explicit min samples are raised to 4: the first check is after 16 samples.
    EXPECT_EQ(AdaptiveSchedule::from_settings(0.01f, 2).min_samples, 4);
    EXPECT_EQ(AdaptiveSchedule::from_settings(0.01f, 2).next_check(0), 16);
}

TEST(AdaptiveSampling, DilationWakesTheEightNeighbours) {
    const int W = 7, H = 5;
    std::vector<uint8_t> c(W * H, 1);
    c[2 * W + 3] = 0;
    adaptive_dilate(c, W, H);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            EXPECT_EQ(c[y * W + x], (std::abs(x - 3) <= 1 && std::abs(y - 2) <= 1) ? 0 : 1) << x << "," << y;
    std::vector<uint8_t> edge(W * H, 1);  // at the image corner only the inside neighbours wake
    edge[0] = 0;
    adaptive_dilate(edge, W, H);
    EXPECT_EQ(std::count(edge.begin(), edge.end(), 0), 4);
}

TEST(AdaptiveSampling, ConvergenceTestIsCyclesError) {
    // 100 samples of mean 0.5 per channel; the half buffer (x2) is off by 0.03 per channel in mean.
    const float I[3] = {50.0f, 50.0f, 50.0f}, A[3] = {53.0f, 53.0f, 53.0f};
    // error = 3 * 0.03 / (1e-4 + sqrt(1.5)) = 0.0735
    EXPECT_FALSE(adaptive_pixel_converged(I, A, 100, 0.07f, false));
    EXPECT_TRUE(adaptive_pixel_converged(I, A, 100, 0.074f, false));
    // Bright (R+G+B >= 1): Cycles 4.x divides by the intensity: 0.09 / 1.5 = 0.06.
    EXPECT_TRUE(adaptive_pixel_converged(I, A, 100, 0.061f, true));
    EXPECT_FALSE(adaptive_pixel_converged(I, A, 100, 0.059f, true));
}

TEST(AdaptiveSampling, FlatPixelStopsAtFirstCheckNoisyKeepsSampling) {
    FlatAndNoisy sc;
    Renderer r(sc.accel, sc.camera, sc.mats, {}, sc.settings(0.01f));
    r.render_all();
    EXPECT_TRUE(r.finished());
    EXPECT_DOUBLE_EQ(r.progress(), 1.0);
    const RenderImages img = r.resolve(false);
    const int W = sc.W, H = sc.H;
    double flat = 0.0, noisy = 0.0;
    int flat_n = 0, noisy_n = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const float n = img.sample_count[y * W + x];
            if (x < W / 2 - 2) {  // two columns from the boundary: not woken by the dilation
                EXPECT_EQ(n, 80.0f) << x << "," << y;  // 0.01: auto min samples 64, first check after 80
                EXPECT_EQ(img.combined[(y * W + x) * 4], 1.0f);
                flat += n, ++flat_n;
            } else if (x >= W / 2 + 1) {
                noisy += n, ++noisy_n;
            }
        }
    flat /= flat_n, noisy /= noisy_n;
    EXPECT_GT(noisy, 3.0 * flat) << "the noisy half should need many more samples";
    // Nothing gets more than the target, and the noisy half is still correct (same as without adaptive).
    EXPECT_LE(*std::max_element(img.sample_count.begin(), img.sample_count.end()), 512.0f);
    Renderer ref(sc.accel, sc.camera, sc.mats, {}, sc.settings(0.0f));
    ref.render_all();
    const RenderImages full = ref.resolve(false);
    double m_ad = 0.0, m_full = 0.0;
    for (int y = 0; y < H; ++y)
        for (int x = W / 2 + 1; x < W; ++x) m_ad += img.combined[(y * W + x) * 4], m_full += full.combined[(y * W + x) * 4];
    EXPECT_NEAR(m_ad / m_full, 1.0, 0.03);
}

TEST(AdaptiveSampling, IndependentOfThreadsAndPasses) {
    FlatAndNoisy sc;
    auto run = [&](int threads, int pass, double budget) {
        RenderSettings s = sc.settings(0.02f);
        s.samples = 160; s.threads = threads;
        Renderer r(sc.accel, sc.camera, sc.mats, {}, s);
        while (!r.finished()) r.render_pass(pass, budget);
        const RenderImages img = r.resolve(false);
        return std::make_pair(img.combined, img.sample_count);
    };
    const auto a = run(1, 1000, 1e9), b = run(2, 7, 1e9), c = run(2, 3, 0.0);
    EXPECT_EQ(a.first, b.first);
    EXPECT_EQ(a.second, b.second);
    EXPECT_EQ(a.first, c.first);
    EXPECT_EQ(a.second, c.second);
    EXPECT_NE(std::set<float>(a.second.begin(), a.second.end()).size(), 1u) << "adaptive sampling did not act";
}

TEST(AdaptiveSampling, ThresholdZeroIsTheFixedSampleRender) {
    FlatAndNoisy sc;
    RenderSettings s = sc.settings(0.0f);
    s.samples = 24;
    Renderer plain(sc.accel, sc.camera, sc.mats, {}, s);
    plain.render_all();
    s.adaptive_min_samples = 8; s.adaptive_bright_linear = true;  // ignored while the threshold is 0
    Renderer off(sc.accel, sc.camera, sc.mats, {}, s);
    while (!off.finished()) off.render_pass(5);
    EXPECT_EQ(plain.resolve(false).combined, off.resolve(false).combined);
    const RenderImages img = off.resolve(false);
    for (float n : img.sample_count) EXPECT_EQ(n, 24.0f);
    EXPECT_EQ(off.samples_done(), 24);
}

TEST(AdaptiveSampling, TimeLimitStopsTheRender) {
    FlatAndNoisy sc;
    RenderSettings s = sc.settings(0.0f);
    s.samples = 1 << 20; s.time_limit = 0.2; s.threads = 1;
    Renderer r(sc.accel, sc.camera, sc.mats, {}, s);
    r.render_all();
    EXPECT_TRUE(r.finished());
    EXPECT_LT(r.samples_done(), s.samples);
    EXPECT_GT(r.samples_done(), 0);
    EXPECT_GE(r.seconds(), 0.2);
    EXPECT_LT(r.seconds(), 0.2 + 0.3);  // a pass stops at the limit (between tiles)
    EXPECT_TRUE(r.render_pass(4));      // nothing more is rendered
}

TEST(AdaptiveSampling, RejectsBadSettings) {
    FlatAndNoisy sc;
    for (int k = 0; k < 4; ++k) {
        RenderSettings s = sc.settings(0.01f);
        if (k == 0) s.adaptive_threshold = -0.1f;
        if (k == 1) s.adaptive_threshold = std::nanf("");
        if (k == 2) s.adaptive_min_samples = -1;
        if (k == 3) s.time_limit = -1.0;
        EXPECT_THROW(Renderer(sc.accel, sc.camera, sc.mats, {}, s), std::invalid_argument) << k;
    }
}
